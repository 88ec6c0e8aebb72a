// An interrupted run cleans up: SIGINT, SIGTERM or SIGHUP at any stage of
// animate (segmenting, tracking, rendering with ffmpeg writing an MP4 and a
// PNG folder being filled) stops every child, removes every temporary output
// and exits 128 + the signal's number with one line; nothing appears later
// (no orphaned ffmpeg finishing its file).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "sketchanim/io/video_io.h"
#include "test_util.h"

namespace sketchanim {
namespace {
namespace fs = std::filesystem;

/// A synthetic case long enough to interrupt (96 frames at 320x240), made
/// once per test process with the CLI's own synth command.
const fs::path& caseDir() {
  static const fs::path dir = [] {
    fs::path d = fs::path(SKETCHANIM_TEST_TMP) / ("interrupt_case_" + std::to_string(::getpid()));
    fs::remove_all(d);
    testing::CliResult r = testing::runCli({"synth", "--out", d.string(), "--seed", "5", "--kind", "biped",
                                            "--frames", "96", "--width", "320", "--height", "240"});
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return d;
  }();
  return dir;
}

struct Interrupt : ::testing::TestWithParam<std::tuple<std::string, int>> {};

TEST_P(Interrupt, RemovesEveryTemporaryAndStopsFfmpeg) {
  if (findProgram("ffmpeg").empty()) GTEST_SKIP() << "ffmpeg not installed";
  const auto& [stage, sig] = GetParam();
  const fs::path dir = testing::freshTempDir();
  const fs::path out = dir / "out";
  fs::create_directories(out);
  const fs::path progress = dir / "progress.txt";
  const fs::path c = caseDir();
  const testing::InterruptedRun run = testing::runCliAndSignalAt(
      {"--progress-file", progress.string(), "animate", "--sketch", (c / "sketch.png").string(), "--video",
       (c / "video.mp4").string(), "--skeleton", (c / "video_skeleton.json").string(), "--out",
       (out / "a.mp4").string(), "--out", (out / "frames").string(), "--debug", (out / "debug").string()},
      progress, stage, sig);
  ASSERT_TRUE(run.sent) << "the run ended before stage " << stage << " (exit " << run.result.exitCode
                        << "): " << run.result.err;
  EXPECT_FALSE(run.killedBySignal) << "died of the signal without cleaning up";
  EXPECT_EQ(run.result.exitCode, 128 + sig) << run.result.err;
  EXPECT_NE(run.result.err.find("error: interrupted"), std::string::npos) << run.result.err;
  // Give an orphaned encoder the time it would need to finish its file.
  ::usleep(700 * 1000);
  std::vector<std::string> left;
  for (const auto& e : fs::recursive_directory_iterator(out)) left.push_back(e.path().filename().string());
  for (const auto& name : left) EXPECT_EQ(name.find(".tmp-"), std::string::npos) << "left behind: " << name;
  EXPECT_FALSE(fs::exists(out / "a.mp4"));
  EXPECT_FALSE(fs::exists(out / "frames"));
}

INSTANTIATE_TEST_SUITE_P(
    Stages, Interrupt,
    ::testing::Values(std::make_tuple("segment_sketch", SIGINT), std::make_tuple("track", SIGTERM),
                      std::make_tuple("render", SIGTERM), std::make_tuple("render", SIGINT),
                      std::make_tuple("skin", SIGHUP)),
    [](const auto& info) {
      const int sig = std::get<1>(info.param);
      return std::get<0>(info.param) + (sig == SIGINT ? "_SIGINT" : sig == SIGTERM ? "_SIGTERM" : "_SIGHUP");
    });

}  // namespace
}  // namespace sketchanim
