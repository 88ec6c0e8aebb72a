// Skeletons the mesher cannot mesh as drawn, end to end: joints close but not
// joined by a bone (0 to 1e-4 px apart) and a 700-joint spiral chain, through
// `segment --skeleton --debug` (the mesh picture) and `animate` (the whole
// pipeline). Each run must finish: exit 0 (animate then says the repair in a
// "warning: mesh: ..." line), or exit 1 with one line naming the skeleton
// file; and no file may be left behind (no temporary frame folder, no
// output after a refusal).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "sketchanim/core/skeleton.h"
#include "sketchanim/io/json_files.h"
#include "sketchanim/io/video_io.h"
#include "test_util.h"

namespace sketchanim {
namespace {
namespace fs = std::filesystem;
using testing::CliResult;
using testing::runCli;

/// A small synthetic case (sketch, 6-frame video, skeletons), made once.
const fs::path& caseDir() {
  static const fs::path dir = [] {
    fs::path d = fs::path(SKETCHANIM_TEST_TMP) / "mesher_input_case";
    if (!fs::exists(d / "video_skeleton.json")) {
      fs::remove_all(d);
      CliResult r = runCli({"synth", "--out", d.string(), "--seed", "1", "--kind", "biped", "--frames", "6",
                            "--width", "160", "--height", "160"});
      EXPECT_EQ(r.exitCode, 0) << r.err;
    }
    return d;
  }();
  return dir;
}

bool haveFfmpeg() { return !findProgram("ffmpeg").empty(); }

// Joints a (the first joint), b (the second), a moved by (0, d) and the third,
// chained 0-1, 1-2, 2-3: joints 0 and 2 are d apart, joined only through 1.
Skeleton nearCoincident(const Skeleton& drawn, double d) {
  Skeleton s;
  s.joints.resize(4, 2);
  s.joints.row(0) = drawn.joints.row(1);
  s.joints.row(1) = drawn.joints.row(2);
  s.joints.row(2) = drawn.joints.row(1) + Eigen::RowVector2d(0, d);
  s.joints.row(3) = drawn.joints.row(0);
  s.names = {"a", "b", "c", "d"};
  s.bones.resize(3, 2);
  s.bones << 0, 1, 1, 2, 2, 3;
  return s;
}

// A chain of 700 joints on a spiral of 10 turns around the drawn skeleton's
// second joint, out to half the distance to its first joint.
Skeleton spiral(const Skeleton& drawn) {
  const Eigen::RowVector2d centre = drawn.joints.row(2);
  const double radius = 0.5 * (drawn.joints.row(1) - drawn.joints.row(2)).norm();
  const int n = 700;
  Skeleton s;
  s.joints.resize(n, 2);
  s.bones.resize(n - 1, 2);
  for (int i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / (n - 1), angle = 2 * M_PI * 10 * t;
    s.joints.row(i) = centre + (0.5 + radius * t) * Eigen::RowVector2d(std::cos(angle), std::sin(angle));
    s.names.push_back("j" + std::to_string(i));
    if (i > 0) s.bones.row(i - 1) << i - 1, i;
  }
  return s;
}

std::string writeSkeleton(const fs::path& dir, const std::string& name, const Skeleton& s) {
  const std::string path = (dir / name).string();
  testing::writeFile(path, skeletonToJson(s));
  return path;
}

int lineCount(const std::string& text) {
  std::istringstream in(text);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty();
  return n;
}

// Exit 0, or exit 1 with one line naming the skeleton and `out` not made;
// nothing but the inputs, `out` and `kept` in `dir` afterwards.
void expectFinished(const CliResult& r, const fs::path& dir, const std::string& skeleton, const fs::path& out,
                    const std::vector<std::string>& kept) {
  ASSERT_TRUE(r.exitCode == 0 || r.exitCode == 1) << "exit " << r.exitCode << "\n" << r.err;
  if (r.exitCode == 1) {
    EXPECT_EQ(lineCount(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(skeleton), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  } else {
    EXPECT_TRUE(fs::exists(out));
  }
  for (const std::string& name : testing::listDir(dir)) {
    const bool expected = name == fs::path(skeleton).filename().string() || name == out.filename().string() ||
                          std::find(kept.begin(), kept.end(), name) != kept.end();
    EXPECT_TRUE(expected) << "left behind: " << name;
  }
}

class MesherInput : public ::testing::TestWithParam<double> {};

TEST_P(MesherInput, SegmentDebugWithNearCoincidentJointsFinishes) {
  const fs::path dir = testing::freshTempDir();
  const std::string skeleton =
      writeSkeleton(dir, "K.json", nearCoincident(readSkeleton((caseDir() / "sketch_skeleton.json").string()), GetParam()));
  const fs::path out = dir / "m.png", debug = dir / "D";
  CliResult r = runCli({"segment", "--image", (caseDir() / "sketch.png").string(), "--skeleton", skeleton, "--out",
                        out.string(), "--debug", debug.string()});
  expectFinished(r, dir, skeleton, out, {"D"});
  if (r.exitCode == 0) {
    EXPECT_TRUE(fs::exists(debug / "mesh.png")) << r.err;
    EXPECT_NE(r.err.find("warning: " + skeleton + ": mesh: "), std::string::npos) << r.err;
  }
}

TEST_P(MesherInput, AnimateWithNearCoincidentJointsFinishes) {
  if (!haveFfmpeg()) GTEST_SKIP() << "the synthetic video is an MP4 (needs ffmpeg)";
  const fs::path dir = testing::freshTempDir();
  const std::string skeleton =
      writeSkeleton(dir, "K.json", nearCoincident(readSkeleton((caseDir() / "video_skeleton.json").string()), GetParam()));
  const fs::path out = dir / "frames";
  CliResult r = runCli({"animate", "--sketch", (caseDir() / "sketch.png").string(), "--video",
                        (caseDir() / "video.mp4").string(), "--skeleton", skeleton, "--out", out.string() + "/"});
  expectFinished(r, dir, skeleton, out, {});
  if (r.exitCode == 0) {
    EXPECT_NE(r.err.find("warning: mesh: "), std::string::npos) << r.err;
  }
}

INSTANTIATE_TEST_SUITE_P(Distances, MesherInput, ::testing::Values(0.0, 1e-9, 1e-6, 1e-4));

TEST(MesherInputSpiral, SegmentDebugFinishes) {
  const fs::path dir = testing::freshTempDir();
  const std::string skeleton =
      writeSkeleton(dir, "K.json", spiral(readSkeleton((caseDir() / "sketch_skeleton.json").string())));
  const fs::path out = dir / "m.png";
  CliResult r = runCli({"segment", "--image", (caseDir() / "sketch.png").string(), "--skeleton", skeleton, "--out",
                        out.string(), "--debug", (dir / "D").string()});
  expectFinished(r, dir, skeleton, out, {"D"});
}

TEST(MesherInputSpiral, AnimateFinishes) {
  if (!haveFfmpeg()) GTEST_SKIP() << "the synthetic video is an MP4 (needs ffmpeg)";
  const fs::path dir = testing::freshTempDir();
  const std::string skeleton =
      writeSkeleton(dir, "K.json", spiral(readSkeleton((caseDir() / "video_skeleton.json").string())));
  const fs::path out = dir / "frames";
  CliResult r = runCli({"animate", "--sketch", (caseDir() / "sketch.png").string(), "--video",
                        (caseDir() / "video.mp4").string(), "--skeleton", skeleton, "--out", out.string() + "/"});
  expectFinished(r, dir, skeleton, out, {});
}

}  // namespace
}  // namespace sketchanim
