// The point of a line segment nearest to a point: the one definition every
// module uses (polygon distances, mesh clearances, the segmentation's bone
// distances, the mapping's medial-path snap).
//
// Coordinates: pixels, origin at the top-left pixel corner, x right, y down,
// points (x, y).
#pragma once
#include <Eigen/Core>
#include <algorithm>

namespace sketchanim {

/// A point on segment [a, b]: point = a + t (b - a), t in [0, 1].
struct SegmentPoint {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  double t = 0;
};

/// The point of segment [a, b] nearest to p (t = 0, point a, when a == b).
inline SegmentPoint nearestOnSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  SegmentPoint s;
  s.t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  s.point = a + s.t * ab;
  return s;
}

/// Euclidean distance from p to segment [a, b] (>= 0).
inline double pointSegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (nearestOnSegment(p, a, b).point - p).norm();
}

}  // namespace sketchanim
