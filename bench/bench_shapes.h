// Shapes shared by the benchmarks: a seven-lobed "sketch" outline around
// (500, 500) with a two-segment bone into each lobe (14 bones), so that
// meshing, weights and rendering are measured on the same kind of figure.
#pragma once
#include <Eigen/Core>
#include <cmath>

#include "sketchanim/core/skeleton.h"

namespace sketchanim::bench {

constexpr int kLobes = 7;
constexpr double kCx = 500, kCy = 500, kRadius = 300;

/// n points on the lobed outline (positive shoelace area).
inline Eigen::MatrixX2d lobedBoundary(int n) {
  Eigen::MatrixX2d boundary(n, 2);
  for (int i = 0; i < n; ++i) {
    const double t = 2 * M_PI * i / n, r = kRadius * (0.62 + 0.38 * std::cos(kLobes * t));
    boundary.row(i) << kCx + r * std::cos(t), kCy + r * std::sin(t);
  }
  return boundary;
}

/// Root at the centre, an elbow and a tip along each lobe's axis.
inline Skeleton lobedSkeleton() {
  Skeleton s;
  s.joints.resize(1 + 2 * kLobes, 2);
  s.bones.resize(2 * kLobes, 2);
  s.joints.row(0) << kCx, kCy;
  for (int k = 0; k < kLobes; ++k) {
    const double t = 2 * M_PI * k / kLobes;
    s.joints.row(1 + k) << kCx + 0.45 * kRadius * std::cos(t), kCy + 0.45 * kRadius * std::sin(t);
    s.joints.row(1 + kLobes + k) << kCx + 0.9 * kRadius * std::cos(t), kCy + 0.9 * kRadius * std::sin(t);
    s.bones.row(k) << 0, 1 + k;
    s.bones.row(kLobes + k) << 1 + k, 1 + kLobes + k;
  }
  return s;
}

}  // namespace sketchanim::bench
