// The tracking loop: frames from a callback into Tracks.
#include "sketchanim/tracking/track_loop.h"

#include <gtest/gtest.h>

#include "sketchanim/tracking/test_scenes.h"

namespace sketchanim {
namespace {

struct Clip {
  std::vector<cv::Mat> frames;
  Skeleton skel;
  cv::Mat mask;
};

/// A textured block sliding right by 1.5 px a frame over a plain background.
Clip slidingBlock(int frames) {
  Clip c;
  const cv::Size size(120, 100);
  const cv::Mat tex = testing::noiseTexture(size, 4, CV_8UC3);
  c.mask = cv::Mat::zeros(size, CV_8UC1);
  cv::rectangle(c.mask, cv::Rect(30, 30, 40, 40), 255, cv::FILLED);
  for (int f = 0; f < frames; ++f) {
    cv::Mat frame(size, CV_8UC3, cv::Scalar(230, 230, 230));
    testing::moved(tex, testing::shiftBy(1.5 * f, 0)).copyTo(frame, testing::moved(c.mask, testing::shiftBy(1.5 * f, 0)));
    c.frames.push_back(frame);
  }
  c.skel = testing::chainSkeleton({{35, 50}, {50, 50}, {65, 50}}, size.width, size.height);
  return c;
}

TEST(TrackVideo, FramesFromACallbackGiveTheTracksOfTheClip) {
  const Clip c = slidingBlock(8);
  std::size_t next = 1;
  std::vector<int> indices;
  const Tracks t = trackVideo(
      c.skel, c.frames[0], c.mask, 12.5,
      [&](cv::Mat& frame) {
        if (next >= c.frames.size()) return false;
        frame = c.frames[next++].clone();
        return true;
      },
      TrackOptions::fast(), [&](int index, const TrackStep& st) {
        indices.push_back(index);
        EXPECT_EQ(st.positions.rows(), 3);
      });
  ASSERT_EQ(t.frameCount(), 8);
  EXPECT_EQ(t.width, 120);
  EXPECT_EQ(t.height, 100);
  EXPECT_EQ(t.fps, 12.5);
  EXPECT_EQ(t.joints, c.skel.names);
  EXPECT_TRUE(t.positions[0] == c.skel.joints);
  EXPECT_EQ(indices, (std::vector<int>{1, 2, 3, 4, 5, 6, 7}));
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(t.positions[7](j, 0), c.skel.joints(j, 0) + 10.5, 1.0) << j;
  // The in-memory form is the same loop.
  const Tracks m = trackFrames(c.skel, c.frames, c.mask, 12.5, TrackOptions::fast());
  for (int f = 0; f < 8; ++f) {
    EXPECT_TRUE(m.positions[f] == t.positions[f]) << f;
    EXPECT_EQ(m.visible[f], t.visible[f]) << f;
  }
}

TEST(TrackVideo, ACallbackThatThrowsStopsTheLoop) {
  const Clip c = slidingBlock(4);
  int calls = 0;
  auto failing = [&](cv::Mat& frame) {
    if (++calls == 3) throw std::runtime_error("frame 3 is broken");
    frame = c.frames[calls];
    return true;
  };
  EXPECT_THROW(trackVideo(c.skel, c.frames[0], c.mask, 10, failing, TrackOptions::fast()), std::runtime_error);
  auto none = [](cv::Mat&) { return false; };
  const Tracks one = trackVideo(c.skel, c.frames[0], c.mask, 10, none);
  EXPECT_EQ(one.frameCount(), 1);
  EXPECT_THROW(trackFrames(c.skel, {}, c.mask, 10), std::invalid_argument);
}

}  // namespace
}  // namespace sketchanim
