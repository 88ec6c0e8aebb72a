// The points sampled on the character in frame 0.
#include "sketchanim/tracking/point_set.h"

#include <gtest/gtest.h>

#include "sketchanim/tracking/test_scenes.h"

namespace sketchanim::tracking {
namespace {

TEST(SamplePoints, AGridInsideTheMaskNearItsBonesWithNeighbourhoods) {
  const cv::Size size(200, 160);
  const cv::Mat gray0 = sketchanim::testing::noiseTexture(size, 2);
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  cv::rectangle(mask, cv::Rect(30, 60, 140, 40), 255, cv::FILLED);
  const Skeleton s = sketchanim::testing::chainSkeleton({{40, 80}, {100, 80}, {160, 80}}, size.width, size.height);
  const TrackSkeleton sk = makeTrackSkeleton(s, 1.0);
  TrackOptions::Points opt;
  opt.maxPoints = 500;
  const TrackPoints pts = samplePoints(sk, gray0, mask, opt, 1.0);
  EXPECT_GT(pts.size(), 300u);
  EXPECT_LT(pts.size(), 700u);
  EXPECT_GT(pts.spacing, 1.0);
  const JointState js = jointsAtFrameZero(sk);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const cv::Point2f& p = pts.p0[i];
    EXPECT_GT(mask.at<unsigned char>(int(p.y), int(p.x)), 127) << i;
    // Its bone is the nearest one; at frame 0 the prediction is the point.
    const Vec2 q(p.x, p.y);
    const int other = 1 - pts.bone[i];
    EXPECT_LE(segmentDistance(q, sk.j0[sk.boneStart(pts.bone[i])], sk.j0[sk.boneEnd(pts.bone[i])]),
              segmentDistance(q, sk.j0[sk.boneStart(other)], sk.j0[sk.boneEnd(other)]) + 1e-9);
    EXPECT_LT((predictPoint(pts, int(i), sk, js) - q).norm(), 1e-9) << i;
    EXPECT_TRUE(pts.alive[i]);
    EXPECT_EQ(pts.visBone[i], pts.bone[i]);
    EXPECT_GE(pts.texture[i], 0.25f);
    EXPECT_LE(pts.texture[i], 1.f);
  }
  for (int j = 0; j < sk.J; ++j) {
    const Neighbourhood& n = pts.nbr[j];
    ASSERT_GE(n.idx.size(), 10u) << j;
    double total = 0;
    for (std::size_t k = 0; k < n.idx.size(); ++k) {
      EXPECT_TRUE(sk.touches(pts.bone[n.idx[k]], j));
      total += n.w[k];
    }
    EXPECT_NEAR(total, n.total, 1e-9);
  }
  EXPECT_EQ(agreeingPoints(pts, gray0), int(pts.size()));
  // Without a mask, a band about the bones.
  const TrackPoints band = samplePoints(sk, gray0, cv::Mat(), opt, 1.0);
  for (const cv::Point2f& p : band.p0) EXPECT_LE(std::abs(p.y - 80.f), 0.3 * 60 + 1) << p;
}

}  // namespace
}  // namespace sketchanim::tracking
