// The robust affine fit of a joint's points and the placement of the joints.
#include "sketchanim/tracking/joint_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "sketchanim/tracking/test_scenes.h"

namespace sketchanim::tracking {
namespace {

struct Pairs {
  std::vector<Vec2> d, q;
  std::vector<double> w;
};

/// A disc of points about the joint moved by q = A d + b; every fifth one
/// (20%) instead dragged 15-30 px along (1, 0.5) (an occluder, another part).
Pairs movedDisc(const Mat2& A, const Vec2& b, bool outliers) {
  Pairs p;
  cv::RNG rng(3);
  int n = 0;
  for (int y = -20; y <= 20; y += 4)
    for (int x = -20; x <= 20; x += 4) {
      if (x * x + y * y > 400) continue;
      const Vec2 d(x, y);
      Vec2 q = A * d + b;
      if (outliers && n++ % 5 == 0) q += rng.uniform(15.0, 30.0) * Vec2(1.0, 0.5);
      p.d.push_back(d);
      p.q.push_back(q);
      p.w.push_back(1.0);
    }
  return p;
}

TEST(FitAffineCauchy, ExactPairsGiveTheirAffine) {
  const Mat2 A = 1.1 * rotation(0.2);
  const Vec2 b(40, -12);
  const Pairs p = movedDisc(A, b, false);
  const AffineFit fit = fitAffineCauchy(p.d, p.q, p.w, A);
  EXPECT_LT((fit.A - A).norm(), 1e-9);
  EXPECT_LT((fit.b - b).norm(), 1e-9);
}

TEST(FitAffineCauchy, RecoversAKnownAffineDespiteOutliers) {
  // Turned by 10 degrees, scaled by 1.05 and sheared a little; the fit
  // starts from (and is pulled towards) the identity.
  Mat2 A = 1.05 * rotation(10 * M_PI / 180);
  A(0, 1) += 0.03;
  const Vec2 b(7.5, 3.25);
  const Pairs p = movedDisc(A, b, true);
  const AffineFit fit = fitAffineCauchy(p.d, p.q, p.w, Mat2::Identity());
  EXPECT_LT((fit.A - A).cwiseAbs().maxCoeff(), 0.02) << fit.A;
  EXPECT_LT((fit.b - b).norm(), 0.25) << fit.b.transpose();
  // Least squares without the Cauchy weights is dragged by the outliers.
  Eigen::MatrixXd H(p.d.size(), 3), Q(p.d.size(), 2);
  for (std::size_t k = 0; k < p.d.size(); ++k) {
    H.row(k) << p.d[k].x(), p.d[k].y(), 1;
    Q.row(k) = p.q[k].transpose();
  }
  const Eigen::MatrixXd X = H.colPivHouseholderQr().solve(Q);
  EXPECT_GT((X.row(2).transpose() - b).norm(), 1.0);
}

TEST(FitAffineCauchy, ADegenerateFitKeepsTheStartingLinearPart) {
  // Every point lands on one spot: the linear part collapses.
  Pairs p = movedDisc(Mat2::Identity(), Vec2::Zero(), false);
  for (Vec2& q : p.q) q = Vec2(5, 5);
  const Mat2 A0 = rotation(0.1);
  const AffineFit fit = fitAffineCauchy(p.d, p.q, p.w, A0);
  EXPECT_TRUE(fit.A == A0);
  EXPECT_LT((fit.b - Vec2(5, 5)).norm(), 0.5);
}

// A three-joint chain with its points sampled on a band, moved rigidly.
struct Chain {
  TrackSkeleton sk;
  TrackPoints pts;
  JointState start;
};
Chain chain() {
  Chain c;
  const Skeleton s = sketchanim::testing::chainSkeleton({{40, 60}, {80, 60}, {120, 60}}, 160, 120);
  c.sk = makeTrackSkeleton(s, 1.0);
  TrackOptions::Points po;
  po.maxPoints = 400;
  c.pts = samplePoints(c.sk, sketchanim::testing::noiseTexture({160, 120}, 21), cv::Mat(), po, 1.0);
  c.start = jointsAtFrameZero(c.sk);
  return c;
}

TEST(FitAndPlaceJoints, JointsFollowTheirPointsAndAHiddenOneIsCarried) {
  Chain c = chain();
  const Vec2 move(6, -4);
  for (std::size_t i = 0; i < c.pts.size(); ++i) c.pts.cur[i] = c.pts.p0[i] + cv::Point2f(6.f, -4.f);
  JointState js;
  std::vector<double> frac = fitAndPlaceJoints(c.sk, c.pts, c.start, js);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(frac[j], 1.0, 1e-12) << j;
    EXPECT_LT((js.pos[j] - (c.sk.j0[j] + move)).norm(), 1e-6) << j;
    EXPECT_TRUE(js.vis[j]) << j;
  }
  // The end joint's points lost: it is hidden and carried with its parent,
  // its bone's length kept.
  for (std::size_t i = 0; i < c.pts.size(); ++i)
    if (c.pts.homeJoint[i] == 2 || c.pts.bone[i] == 1) c.pts.alive[i] = 0;
  frac = fitAndPlaceJoints(c.sk, c.pts, c.start, js);
  EXPECT_LT(frac[2], kMinLiveFraction);
  EXPECT_FALSE(js.vis[2]);
  EXPECT_NEAR((js.pos[2] - js.pos[1]).norm(), 40.0, 1e-6);
}

TEST(FitAndPlaceJoints, PointsMovingWithSomethingElseAreLost) {
  Chain c = chain();
  int thrown = 0, home0 = 0;
  for (std::size_t i = 0; i < c.pts.size(); ++i) {
    if (c.pts.homeJoint[i] != 0) continue;
    ++home0;
    if (home0 % 4 == 0) c.pts.cur[i] += cv::Point2f(12.f, 9.f), ++thrown;
  }
  ASSERT_GT(thrown, 3);
  JointState js;
  fitAndPlaceJoints(c.sk, c.pts, c.start, js);
  int lost = 0;
  for (std::size_t i = 0; i < c.pts.size(); ++i) lost += !c.pts.alive[i];
  EXPECT_EQ(lost, thrown);
  EXPECT_LT((js.pos[0] - c.sk.j0[0]).norm(), 0.5);
}

}  // namespace
}  // namespace sketchanim::tracking
