// What the tracker knows about the skeleton: frame 0's joints and the tree
// (fixed for the clip) and each joint's motion since frame 0 (one value per
// frame, copied to start a fit again from the same pose).
//
// Coordinates: work pixels (the frame scaled by the tracker's work scale),
// origin at the top-left pixel corner, x right, y down; points are (x, y).
#pragma once
#include <Eigen/Core>
#include <vector>

#include "sketchanim/core/skeleton.h"

namespace sketchanim::tracking {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

/// The video skeleton as the tracker holds it.
struct TrackSkeleton {
  Skeleton skel;                 ///< as given (joints in input pixels); bones index joints
  TreeOrder tree;                ///< BFS from the root (chooseRoot)
  int J = 0;                     ///< joints
  std::vector<Vec2> j0;          ///< #J frame-0 joints, work pixels
  std::vector<double> len0;      ///< #J frame-0 length of the bone to the parent (0 at the root)
  std::vector<int> subtreeSize;  ///< #J joints in each joint's subtree, itself included

  int boneCount() const { return skel.boneCount(); }
  int boneStart(int k) const { return skel.bones(k, 0); }
  int boneEnd(int k) const { return skel.bones(k, 1); }
  /// The joint of bone k farther from the root.
  int childOf(int k) const;
  /// Bone k joins joint j.
  bool touches(int k, int j) const { return boneStart(k) == j || boneEnd(k) == j; }
};

/// s valid (skeletonProblem empty); scale: work pixels per input pixel.
TrackSkeleton makeTrackSkeleton(const Skeleton& s, double scale);

/// Per joint j, its motion since frame 0: a frame-0 point p near the joint
/// is at A[j] (p - j0[j]) + b[j] now; pos[j] is where the joint is placed
/// (b[j] == pos[j] once placed) and vis[j] whether it is seen.
struct JointState {
  std::vector<Mat2> A;
  std::vector<Vec2> b;
  std::vector<Vec2> pos;
  std::vector<bool> vis;
};

/// Frame 0: every joint where it was drawn, unmoved, visible.
JointState jointsAtFrameZero(const TrackSkeleton& sk);

/// The rotation by `angle` radians (y down: a positive angle turns x
/// towards y, clockwise on screen).
Mat2 rotation(double angle);
/// The closest rotation to a 2x2 matrix (polar decomposition).
Mat2 rotationPart(const Mat2& m);
/// Distance from p to the segment a-b; *t (if given) the parameter of the
/// closest point, 0 at a, 1 at b.
double segmentDistance(const Vec2& p, const Vec2& a, const Vec2& b, double* t = nullptr);

}  // namespace sketchanim::tracking
