// The `check` command: summary on success, exit 1 with a one-line message on bad input.
#include <gtest/gtest.h>

#include "test_util.h"

using namespace sketchanim::testing;

namespace {
const char* kSkeleton = R"({"joints":[{"name":"neck","x":135,"y":108},{"name":"head","x":135,"y":75},
  {"name":"pelvis","x":135,"y":170}], "bones":[[0,1],[0,2]]})";
}

TEST(CheckCommand, PrintsSummary) {
  auto dir = freshTempDir();
  writeFile(dir / "k.json", kSkeleton);
  CliResult r = runCli({"check", (dir / "k.json").string()});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("3 joints, 2 bones, root 0 (neck)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("bfs order: 0 1 2"), std::string::npos) << r.out;
}

TEST(CheckCommand, BadSkeletonExitsOneWithOneLine) {
  auto dir = freshTempDir();
  std::string file = (dir / "bad.json").string();
  writeFile(file, R"({"joints":[{"x":1,"y":2},{"x":3,"y":4},{"x":5,"y":6}], "bones":[[0,1],[1,2],[2,0]]})");
  CliResult r = runCli({"check", file});
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(r.err, "error: " + file + ": bone 2 (2-0) closes a cycle; the bones must form a tree\n");
}

TEST(CheckCommand, TracksSummary) {
  auto dir = freshTempDir();
  writeFile(dir / "t.json", R"({"video": {"width": 512, "height": 512, "fps": 10.0, "frames": 2},
    "joints": ["neck", "head"], "positions": [[[135.0, 108.0], [135.0, 75.0]], [[136.0, 108.0], [135.5, 75.0]]],
    "visible": [[true, true], [true, false]]})");
  CliResult r = runCli({"check", (dir / "t.json").string()});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("tracks, 2 frames, 2 joints, 512x512 at 10 fps, 1 joints hidden"), std::string::npos)
      << r.out;
}

TEST(CheckCommand, UsageErrorsExitTwo) {
  EXPECT_EQ(runCli({"check"}).exitCode, 2);
  EXPECT_EQ(runCli({"check", "a", "--nonsense"}).exitCode, 2);
  EXPECT_EQ(runCli({"frobnicate"}).exitCode, 2);
  EXPECT_EQ(runCli({}).exitCode, 2);
  EXPECT_EQ(runCli({"check", "--help"}).exitCode, 0);
  EXPECT_EQ(runCli({"--help"}).exitCode, 0);
}

TEST(CheckCommand, MissingFile) {
  CliResult r = runCli({"check", "/nonexistent/k.json"});
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(r.err, "error: /nonexistent/k.json: file not found\n");
}
