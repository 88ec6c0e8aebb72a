// Tests of the point-to-segment queries on cases with known answers.
#include <gtest/gtest.h>

#include "sketchanim/geometry/segment_point.h"

namespace sketchanim {
namespace {

TEST(SegmentPoint, InteriorProjectionEndsAndDegenerateSegment) {
  const Eigen::Vector2d a(1, 1), b(5, 1);
  // Above the middle: the foot of the perpendicular.
  SegmentPoint s = nearestOnSegment({2, 4}, a, b);
  EXPECT_DOUBLE_EQ(s.t, 0.25);
  EXPECT_EQ(s.point, Eigen::Vector2d(2, 1));
  EXPECT_DOUBLE_EQ(pointSegmentDistance({2, 4}, a, b), 3.0);
  // Beyond either end: the end, at 3-4-5 distances.
  s = nearestOnSegment({-2, 5}, a, b);
  EXPECT_EQ(s.t, 0.0);
  EXPECT_EQ(s.point, a);
  EXPECT_DOUBLE_EQ(pointSegmentDistance({-2, 5}, a, b), 5.0);
  s = nearestOnSegment({9, -2}, a, b);
  EXPECT_EQ(s.t, 1.0);
  EXPECT_EQ(s.point, b);
  EXPECT_DOUBLE_EQ(pointSegmentDistance({9, -2}, a, b), 5.0);
  // On the segment: distance 0.
  EXPECT_EQ(pointSegmentDistance({4, 1}, a, b), 0.0);
  // A slanted segment: (0,0)-(2,2) seen from (2,0) at sqrt(2), t = 1/2.
  s = nearestOnSegment({2, 0}, {0, 0}, {2, 2});
  EXPECT_DOUBLE_EQ(s.t, 0.5);
  EXPECT_NEAR(pointSegmentDistance({2, 0}, {0, 0}, {2, 2}), std::sqrt(2.0), 1e-15);
  // A point segment: its one point, t = 0.
  s = nearestOnSegment({3, 7}, a, a);
  EXPECT_EQ(s.t, 0.0);
  EXPECT_EQ(s.point, a);
  EXPECT_DOUBLE_EQ(pointSegmentDistance({4, 5}, a, a), 5.0);
}

}  // namespace
}  // namespace sketchanim
