// Forward-backward Lucas-Kanade on a textured picture shifted by a known amount.
#include "sketchanim/tracking/forward_backward_lk.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sketchanim/tracking/test_scenes.h"

namespace sketchanim::tracking {
namespace {

using sketchanim::testing::moved;
using sketchanim::testing::noiseTexture;
using sketchanim::testing::shiftBy;

std::vector<cv::Point2f> grid(cv::Size size, int step, int margin) {
  std::vector<cv::Point2f> p;
  for (int y = margin; y < size.height - margin; y += step)
    for (int x = margin; x < size.width - margin; x += step) p.emplace_back(float(x), float(y));
  return p;
}

TEST(ForwardBackwardLk, FollowsAShiftAndRetracesIt) {
  const cv::Mat a = noiseTexture({160, 120}, 5);
  const cv::Point2f shift(3.25f, -1.5f);
  const cv::Mat b = moved(a, shiftBy(shift.x, shift.y));
  const std::vector<cv::Point2f> from = grid(a.size(), 12, 20);
  const FbLkMatch m = forwardBackwardLk(a, b, from, from, kLkLevels);
  ASSERT_EQ(m.to.size(), from.size());
  for (std::size_t i = 0; i < from.size(); ++i) {
    EXPECT_NEAR(m.to[i].x, from[i].x + shift.x, 0.1) << i;
    EXPECT_NEAR(m.to[i].y, from[i].y + shift.y, 0.1) << i;
    EXPECT_LT(m.fbError[i], 0.05f) << i;
    EXPECT_TRUE(m.accepted(i, 1.5f, 4.f)) << i;
    EXPECT_FALSE(m.accepted(i, 1.5f, 3.f)) << i;  // moved 3.6 px from its guess
  }
}

TEST(ForwardBackwardLk, PyramidsGiveTheImagesBits) {
  const cv::Mat a = noiseTexture({128, 128}, 9);
  const cv::Mat b = moved(a, shiftBy(-2.0, 1.75));
  std::vector<cv::Mat> pa, pb;
  buildLkPyramid(a, pa);
  buildLkPyramid(b, pb);
  const std::vector<cv::Point2f> from = grid(a.size(), 16, 16);
  const FbLkMatch fromImages = forwardBackwardLk(a, b, from, from, kLkLevels);
  const FbLkMatch fromPyramids = forwardBackwardLk(pa, pb, from, from, kLkLevels);
  EXPECT_EQ(fromImages.to, fromPyramids.to);
  EXPECT_EQ(fromImages.fbError, fromPyramids.fbError);
}

TEST(ForwardBackwardLk, AChangedPatchAndAPointOutsideFail) {
  const cv::Mat a = noiseTexture({160, 160}, 13);
  cv::Mat b = moved(a, shiftBy(1.0, 1.0));
  // Another texture over the middle: what was there is gone.
  noiseTexture({60, 60}, 77).copyTo(b(cv::Rect(50, 50, 60, 60)));
  const std::vector<cv::Point2f> from = {{80.f, 80.f}, {30.f, 30.f}, {150.f, 150.f}};
  // The third is looked for far outside b.
  const std::vector<cv::Point2f> guess = {{81.f, 81.f}, {31.f, 31.f}, {400.f, 400.f}};
  const FbLkMatch m = forwardBackwardLk(a, b, from, guess, kLkLevels);
  EXPECT_FALSE(m.accepted(0, 1.5f, 4.f));
  EXPECT_TRUE(m.accepted(1, 1.5f, 4.f));
  EXPECT_TRUE(std::isinf(m.fbError[2]));
  EXPECT_FALSE(m.accepted(2, 1.5f, 100.f));
}

}  // namespace
}  // namespace sketchanim::tracking
