// Mesh-quality measures on hand-made cases with known answers.
#include "sketchanim/rig/mesh_quality.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace sketchanim {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(MeshQuality, BoneAngleErrorOfRotatedSkeleton) {
  Eigen::MatrixX2d a(4, 2);
  a << 0, 0, 10, 0, 10, 5, -3, 8;
  Eigen::MatrixX2i bones(3, 2);
  bones << 0, 1, 1, 2, 0, 3;
  for (double deg : {30.0, -75.0, 170.0}) {
    double r = deg * kPi / 180;
    Eigen::Matrix2d R;
    R << std::cos(r), -std::sin(r), std::sin(r), std::cos(r);
    Eigen::MatrixX2d b = (a * R.transpose()).rowwise() + Eigen::RowVector2d(5, -2);
    b *= 1.7;  // scale does not matter
    EXPECT_NEAR(boneAngleErrorDegrees(a, b, bones), std::abs(deg), 1e-9);
  }
  // One bone turned by 90 degrees, the others kept: mean 30.
  Eigen::MatrixX2d c = a;
  c.row(2) << 5, 0;  // bone 1-2 now points -x instead of +y
  EXPECT_NEAR(boneAngleErrorDegrees(a, c, bones), 30.0, 1e-9);
}

TEST(MeshQuality, BoneAngleErrorOverASequence) {
  Eigen::MatrixX2d a(3, 2), b(3, 2), c(3, 2);
  a << 0, 0, 10, 0, 10, 10;  // bones along +x and +y
  b << 0, 0, 0, 10, -10, 10;  // both turned by 90 degrees
  c = a;
  c.row(2) = c.row(1);        // the second bone of the reference has no length: skipped
  Eigen::MatrixX2i bones(2, 2);
  bones << 0, 1, 1, 2;
  // Frame 0: 90 and 90; frame 1: 0 (its second bone skipped). Mean over the 3 pairs.
  std::vector<Eigen::MatrixX2d> seqA{b, c}, seqB{a, c};
  EXPECT_NEAR(boneAngleErrorDegrees(seqA, seqB, bones), 60.0, 1e-9);
  EXPECT_NEAR(boneAngleErrorDegrees(b, a, bones), 90.0, 1e-9);
  // Wrapping: +179 and -179 degrees are 2 apart.
  Eigen::MatrixX2d p(2, 2), q(2, 2);
  p << 0, 0, std::cos(179 * kPi / 180), std::sin(179 * kPi / 180);
  q << 0, 0, std::cos(-179 * kPi / 180), std::sin(-179 * kPi / 180);
  Eigen::MatrixX2i one(1, 2);
  one << 0, 1;
  EXPECT_NEAR(boneAngleErrorDegrees(p, q, one), 2.0, 1e-9);
  EXPECT_EQ(boneAngleErrorDegrees(std::vector<Eigen::MatrixX2d>{}, {}, one), 0.0);
}

TEST(MeshQuality, FlippedAndAreaRatioFromAreas) {
  Eigen::VectorXd rest(4), now(4);
  rest << 1, 2, 0, -1;
  now << 3, -1, 5, 0;  // kept (ratio 3), flipped, degenerate at rest (skipped), collapsed (flipped)
  EXPECT_EQ(flippedTriangles(rest, now), 2);
  EXPECT_NEAR(maxAreaRatio(rest, now), 3.0, 1e-12);
  EXPECT_THROW(flippedTriangles(rest, Eigen::VectorXd(2)), std::invalid_argument);
}

TEST(MeshQuality, TrianglesFlippedAndAreaRatio) {
  Eigen::MatrixX2d V(4, 2);
  V << 0, 0, 0, 1, 1, 0, 1, 1;
  Eigen::MatrixX3i F(2, 3);
  F << 0, 2, 1, 2, 3, 1;
  Eigen::VectorXd A = triangleSignedAreas(V, F);
  EXPECT_GT(A(0), 0);  // positive orientation on the pixel numbers
  EXPECT_GT(A(1), 0);
  EXPECT_EQ(flippedTriangles(V, V, F), 0);
  Eigen::MatrixX2d W = V;
  W.row(3) << -1, -1;  // folds triangle 1 over
  EXPECT_EQ(flippedTriangles(V, W, F), 1);
  Eigen::MatrixX2d S = 2.0 * V;  // every area times 4
  EXPECT_NEAR(areaDistortionPercentile(V, S, F), 4.0, 1e-12);
  EXPECT_NEAR(areaRatioPercentile(V, S, F), 4.0, 1e-12);
  EXPECT_NEAR(areaDistortionPercentile(V, 0.5 * V, F), 4.0, 1e-12);  // quartered counts like quadrupled
  EXPECT_NEAR(areaDistortionPercentile(V, V, F), 1.0, 1e-12);
}

TEST(MeshQuality, PercentileInterpolates) {
  EXPECT_NEAR(percentile({1, 2, 3, 4, 5}, 0.5), 3.0, 1e-12);
  EXPECT_NEAR(percentile({1, 2, 3, 4, 5}, 0.95), 4.8, 1e-12);
  EXPECT_EQ(percentile({}, 0.5), 0.0);
}

TEST(MeshQuality, TemporalJitter) {
  std::vector<Eigen::MatrixX2d> linear, zigzag;
  for (int t = 0; t < 6; ++t) {
    Eigen::MatrixX2d p(2, 2);
    p << 1.0 * t, 2.0 * t, 5, 5;
    linear.push_back(p);
    Eigen::MatrixX2d q(1, 2);
    q << (t % 2 == 0 ? 0.0 : 1.0), 0;
    zigzag.push_back(q);
  }
  EXPECT_NEAR(temporalJitter(linear), 0.0, 1e-12);
  EXPECT_NEAR(temporalJitter(zigzag), 2.0, 1e-12);
  EXPECT_EQ(temporalJitter({linear[0], linear[1]}), 0.0);
}

}  // namespace
}  // namespace sketchanim
