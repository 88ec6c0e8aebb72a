// Resource limits (issue 8 item 2): the documented size limits can be raised
// or lowered from the command line, and a large run stays inside a hard
// memory bound (an address-space limit set with setrlimit, as `ulimit -v`).
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "test_util.h"

using namespace sketchanim::testing;
namespace fs = std::filesystem;

#if defined(__SANITIZE_ADDRESS__)
#define SKETCHANIM_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SKETCHANIM_ASAN 1
#endif
#endif

TEST(Limits, ImageSideLimitNamesTheOptionAndCanBeRaised) {
  const fs::path d = freshTempDir();
  cv::imwrite((d / "big.png").string(), cv::Mat(300, 600, CV_8UC3, cv::Scalar(255, 255, 255)));
  CliResult r = runCli({"--max-image-side", "500", "segment", "--image", (d / "big.png").string(), "--out",
                        (d / "m.png").string()});
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("600x300"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--max-image-side"), std::string::npos) << r.err;
  r = runCli({"--max-image-megapixels", "0.1", "segment", "--image", (d / "big.png").string(), "--out",
              (d / "m.png").string()});
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("--max-image-megapixels"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "m.png"));
}

TEST(Limits, VideoFrameLimitNamesTheOption) {
  const fs::path d = freshTempDir();
  CliResult r = runCli({"synth", "--out", (d / "c").string(), "--seed", "1", "--frames", "12", "--width", "128",
                        "--height", "128"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = runCli({"--max-video-frames", "8", "track", "--video", (d / "c/video.mp4").string(), "--skeleton",
              (d / "c/video_skeleton.json").string(), "--out", (d / "t.json").string()});
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("video.mp4"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--max-video-frames"), std::string::npos) << r.err;
  r = runCli({"--max-video-side", "100", "track", "--video", (d / "c/video.mp4").string(), "--skeleton",
              (d / "c/video_skeleton.json").string(), "--out", (d / "t.json").string()});
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("--max-video-side"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "t.json"));
}

// A 1280x720, 24-frame clip animated in full under a 1 GiB address-space
// limit (`ulimit -v 1048576`): the pipeline streams, so the bound holds for
// any clip length. (Measured: ~190 MB resident for this run; ASan builds
// reserve terabytes of address space, so the check is skipped there.)
TEST(Limits, LargeClipAnimatesUnderOneGibOfAddressSpace) {
#ifdef SKETCHANIM_ASAN
  GTEST_SKIP() << "AddressSanitizer reserves more address space than the bound";
#endif
  const fs::path d = freshTempDir();
  CliResult r = runCli({"synth", "--out", (d / "c").string(), "--seed", "4", "--kind", "quadruped", "--frames",
                        "24", "--width", "1280", "--height", "720"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = runCliWithLimit({"animate", "--sketch", (d / "c/sketch.png").string(), "--video", (d / "c/video.mp4").string(),
                       "--skeleton", (d / "c/video_skeleton.json").string(), "--out", (d / "o.mp4").string(),
                       "--tracker", "fast"},
                      RLIMIT_AS, rlim_t(1) << 30);
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_GT(fs::file_size(d / "o.mp4"), 1000u);
  // And the limit is really applied: with 200 MB (less than the libraries
  // alone map) the run cannot succeed, and it leaves no output. (Where between
  // the two a run starts to fail depends on thread arenas and stacks, so no
  // clean-message check sits at that edge.)
  r = runCliWithLimit({"animate", "--sketch", (d / "c/sketch.png").string(), "--video", (d / "c/video.mp4").string(),
                       "--skeleton", (d / "c/video_skeleton.json").string(), "--out", (d / "small.mp4").string(),
                       "--tracker", "fast"},
                      RLIMIT_AS, rlim_t(200) << 20);
  EXPECT_NE(r.exitCode, 0) << r.err;
  EXPECT_FALSE(fs::exists(d / "small.mp4"));
}
