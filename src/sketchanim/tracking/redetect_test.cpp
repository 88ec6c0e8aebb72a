// Finding frame 0's character again over the whole frame, and the back-off.
#include "sketchanim/tracking/redetect.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sketchanim/tracking/test_scenes.h"

namespace sketchanim::tracking {
namespace {

using sketchanim::testing::noiseTexture;

TEST(RedetectBackoff, FailedSearchesWaitLongerUpToTheLimit) {
  RedetectBackoff b(16);
  std::vector<int> tries;
  for (int frame = 1; frame <= 60; ++frame)
    if (b.due(frame)) tries.push_back(frame), b.searched(frame, false);
  EXPECT_EQ(tries, (std::vector<int>{1, 3, 7, 15, 31, 47}));
  b.found();
  b.searched(47, false);  // after a good frame the wait starts again at 2
  EXPECT_TRUE(b.due(49));
  EXPECT_FALSE(b.due(48));
  RedetectBackoff every;  // maxWait 1: every lost frame
  every.searched(5, false);
  EXPECT_TRUE(every.due(6));
}

TEST(FindCharacter, FindsATurnedAndMovedCharacter) {
  // A textured disc on a plain background in frame 0; later it is 70 px
  // right, 40 px down and turned by 20 degrees.
  const cv::Size size(240, 200);
  const cv::Mat tex = noiseTexture(size, 8, CV_8UC1, 1.5);
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  cv::circle(mask, {70, 70}, 35, 255, cv::FILLED);
  cv::Mat frame0(size, CV_8UC1, cv::Scalar(200));
  tex.copyTo(frame0, mask);
  const double angle = 20 * M_PI / 180;
  const Mat2 R = rotation(angle);
  const Vec2 centre(70, 70), t = Vec2(140, 110) - R * centre;  // q = R p + t
  cv::Mat m = (cv::Mat_<double>(2, 3) << R(0, 0), R(0, 1), t.x(), R(1, 0), R(1, 1), t.y());
  cv::Mat frame(size, CV_8UC1, cv::Scalar(200));
  sketchanim::testing::moved(tex, m).copyTo(frame, sketchanim::testing::moved(mask, m));
  const Skeleton s = sketchanim::testing::chainSkeleton({{50, 70}, {70, 70}, {90, 70}}, size.width, size.height);
  const TrackSkeleton sk = makeTrackSkeleton(s, 1.0);
  TrackOptions::Points po;
  po.maxPoints = 600;
  po.neighbourhoodRadius = 30;
  const TrackPoints pts = samplePoints(sk, frame0, mask, po, 1.0);
  ASSERT_GT(pts.size(), 100u);
  const std::optional<Redetection> r = findCharacter(frame0, frame, pts, 7.5, 1.5f);
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(std::atan2(r->R(1, 0), r->R(0, 0)), angle, 7.5 * M_PI / 180 / 2 + 1e-9);
  EXPECT_LT((r->R * centre + r->t - Vec2(140, 110)).norm(), 6.0);
  EXPECT_GT(r->matches, int(pts.size()) / 2);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!r->matched[i]) continue;
    const Vec2 truth = R * Vec2(pts.p0[i].x, pts.p0[i].y) + t;
    EXPECT_LT((Vec2(r->at[i].x, r->at[i].y) - truth).norm(), 1.0) << i;
  }
  // Too few points to search with.
  TrackPoints few = pts;
  few.p0.resize(10);
  EXPECT_FALSE(findCharacter(frame0, frame, few, 7.5, 1.5f).has_value());
}

}  // namespace
}  // namespace sketchanim::tracking
