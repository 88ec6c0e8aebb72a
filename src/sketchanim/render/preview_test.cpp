// The studio's CLI contracts (docs/studio-api.md): `animate --preview` data
// reproduces the rendered frames by the documented formula; `--start`,
// repeated `--out`, `--progress-file`; and the `frames` command.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "sketchanim/core/stage.h"
#include "sketchanim/io/image_io.h"
#include "sketchanim/render/render.h"
#include "test_util.h"

using namespace sketchanim;
using namespace sketchanim::testing;
namespace fs = std::filesystem;

namespace {

// One small synthetic case per test process (12 frames, 256x256), removed at exit.
struct CaseFolder {
  fs::path dir;
  ~CaseFolder() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

const fs::path& caseDir() {
  static const CaseFolder folder{[] {
    fs::path d = fs::path(SKETCHANIM_TEST_TMP) / ("preview_case_" + std::to_string(::getpid()));
    fs::remove_all(d);
    CliResult r = runCli({"synth", "--out", d.string(), "--seed", "3", "--kind", "biped", "--frames", "12",
                          "--width", "256", "--height", "256"});
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return d;
  }()};
  return folder.dir;
}

std::vector<std::string> animateArgs(const fs::path& out) {
  return {"animate", "--sketch", (caseDir() / "sketch.png").string(), "--video", (caseDir() / "video.mp4").string(),
          "--skeleton", (caseDir() / "video_skeleton.json").string(), "--tracker", "fast", "--size", "128",
          "--out", (out / "a.gif").string(), "--out", (out / "pngs").string(), "--preview", (out / "prev").string()};
}

Eigen::Matrix<double, 2, 3> affine(const nlohmann::json& a) {
  Eigen::Matrix<double, 2, 3> m;
  m << a[0], a[1], a[2], a[3], a[4], a[5];
  return m;
}

}  // namespace

TEST(Preview, DocumentedFormulaReproducesTheRenderedFrames) {
  const fs::path out = freshTempDir();
  CliResult r = runCli(animateArgs(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* f : {"a.gif", "prev/preview.json", "prev/texture.png", "prev/tracks.json",
                        "prev/sketch_skeleton.json", "prev/video_skeleton.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const nlohmann::json j = nlohmann::json::parse(readFile(out / "prev/preview.json"));
  const int nv = static_cast<int>(j["vertices"].size()), nb = static_cast<int>(j["bones"].size());
  const int frames = j["output"]["frames"];
  ASSERT_GT(nv, 50);
  ASSERT_EQ(frames, 12);
  ASSERT_EQ(static_cast<int>(j["boneTransforms"].size()), frames);
  ASSERT_EQ(static_cast<int>(j["poses"].size()), frames);
  ASSERT_EQ(static_cast<int>(j["tracks"]["positions"].size()), 12);
  ASSERT_EQ(static_cast<int>(j["boneLimbJoints"].size()), nb);

  Eigen::MatrixX2d rest(nv, 2);
  Eigen::MatrixXd W(nv, nb);
  for (int v = 0; v < nv; ++v) {
    rest.row(v) << j["vertices"][v][0], j["vertices"][v][1];
    double sum = 0;
    for (int b = 0; b < nb; ++b) sum += W(v, b) = j["weights"][v][b];
    EXPECT_NEAR(sum, 1.0, 2e-3);
  }
  Eigen::MatrixX3i F(j["faces"].size(), 3);
  for (int f = 0; f < F.rows(); ++f) F.row(f) << j["faces"][f][0], j["faces"][f][1], j["faces"][f][2];
  // Depth by the documented rule.
  Eigen::VectorXd boneZ(nb);
  for (int b = 0; b < nb; ++b) {
    const int child = j["bones"][b][1];
    bool negative = false;
    for (int jj : j["boneLimbJoints"][b]) negative = negative || j["jointDepth"][jj].get<double>() < 0;
    boneZ(b) = (negative ? -1 : 1) * std::abs(j["jointDepth"][child].get<double>());
  }
  const Eigen::VectorXd z = W * boneZ;
  LoadedImage tex = loadImage((out / "prev/texture.png").string());
  ASSERT_EQ(tex.bgra.cols, j["texture"]["width"].get<int>());
  RenderTexture texture = prepareTexture(tex.bgra);
  RenderOptions ro;
  ro.width = j["output"]["width"];
  ro.height = j["output"]["height"];
  ro.view = affine(j["view"]);
  for (int k : {0, frames / 2, frames - 1}) {
    Eigen::MatrixX2d V = Eigen::MatrixX2d::Zero(nv, 2);
    for (int b = 0; b < nb; ++b) {
      const Eigen::Matrix<double, 2, 3> T = affine(j["boneTransforms"][k][b]);
      for (int v = 0; v < nv; ++v) V.row(v) += W(v, b) * (T.leftCols<2>() * rest.row(v).transpose() + T.col(2)).transpose();
    }
    cv::Mat mine = renderMesh(V, F, rest, z, texture, ro);
    char name[32];
    std::snprintf(name, sizeof name, "pngs/frame_%05d.png", k);
    cv::Mat server = cv::imread((out / name).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(server.size(), mine.size());
    cv::Mat diff;
    cv::absdiff(server, mine, diff);
    diff = diff.reshape(1);
    const double bad = cv::countNonZero(diff > 24) / static_cast<double>(diff.total());
    EXPECT_LT(bad, 0.003) << "frame " << k;  // only edge pixels may differ (4-decimal rounding)
    EXPECT_GT(cv::countNonZero(server.reshape(1) > 0), 100) << "frame " << k << " is blank";
  }
}

TEST(Preview, StartFrameShortensTheClipAndProgressFileNamesEveryStage) {
  const fs::path out = freshTempDir();
  std::vector<std::string> args = animateArgs(out);
  args.insert(args.begin(), {"--progress-file", (out / "progress.txt").string()});
  args.insert(args.end(), {"--start", "4"});
  CliResult r = runCli(args);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(listDir(out / "pngs").size(), 8u);  // 12 frames, from frame 4 on
  const nlohmann::json j = nlohmann::json::parse(readFile(out / "prev/preview.json"));
  EXPECT_EQ(j["output"]["frames"].get<int>(), 8);
  EXPECT_EQ(j["startFrame"].get<int>(), 4);
  ASSERT_EQ(j["videoFrames"].size(), 8u);
  EXPECT_DOUBLE_EQ(j["videoFrames"][0].get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(j["videoFrames"][7].get<double>(), 11.0);
  std::istringstream lines(readFile(out / "progress.txt"));
  std::string stage, line;
  std::vector<std::string> done;
  double fraction = 0;
  while (std::getline(lines, line)) {
    auto tab = line.find('\t');
    ASSERT_NE(tab, std::string::npos) << line;
    stage = line.substr(0, tab);
    fraction = std::stod(line.substr(tab + 1));
    EXPECT_GE(fraction, 0.0);
    EXPECT_LE(fraction, 1.0);
    if (fraction == 1.0) done.push_back(stage);
  }
  for (Stage s : kStages)
    EXPECT_NE(std::find(done.begin(), done.end(), std::string(stageName(s))), done.end())
        << stageName(s) << " never reached 1";
}

TEST(Preview, StartPastTheEndIsRefused) {
  const fs::path out = freshTempDir();
  std::vector<std::string> args = animateArgs(out);
  args.insert(args.end(), {"--start", "12"});
  CliResult r = runCli(args);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("video.mp4"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("start at frame 12"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "a.gif"));
}

TEST(Preview, SameOutputTwiceIsRefused) {
  const fs::path out = freshTempDir();
  std::vector<std::string> args = animateArgs(out);
  args.insert(args.end(), {"--out", (out / "a.gif").string()});
  CliResult r = runCli(args);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("twice"), std::string::npos) << r.err;
}

TEST(Frames, WritesEveryFrameAndInfo) {
  const fs::path out = freshTempDir();
  CliResult r = runCli({"frames", "--video", (caseDir() / "video.mp4").string(), "--out", (out / "f").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const nlohmann::json info = nlohmann::json::parse(readFile(out / "f/info.json"));
  EXPECT_EQ(info["width"].get<int>(), 256);
  EXPECT_EQ(info["frames"].get<int>(), 12);
  EXPECT_EQ(info["written"].get<int>(), 12);
  EXPECT_EQ(listDir(out / "f").size(), 13u);
  cv::Mat f0 = cv::imread((out / "f/000000.jpg").string());
  EXPECT_EQ(f0.cols, 256);
  EXPECT_FALSE(fs::exists(out / "f.part"));
  // --max-frames caps the count; an existing non-empty folder is refused.
  r = runCli({"frames", "--video", (caseDir() / "video.mp4").string(), "--out", (out / "g").string(),
              "--max-frames", "3"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(listDir(out / "g").size(), 4u);
  r = runCli({"frames", "--video", (caseDir() / "video.mp4").string(), "--out", (out / "g").string()});
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("not an empty folder"), std::string::npos) << r.err;
}

TEST(Frames, BadVideoIsOneLineAndLeavesNothing) {
  const fs::path out = freshTempDir();
  writeFile(out / "bad.mp4", std::string("\0\0\0\x18" "ftypmp42 this is not a video", 32));
  CliResult r = runCli({"frames", "--video", (out / "bad.mp4").string(), "--out", (out / "f").string()});
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("bad.mp4"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(out / "f"));
  EXPECT_FALSE(fs::exists(out / "f.part"));
}
