#include "sketchanim/tracking/track_state.h"

#include <algorithm>
#include <cmath>

namespace sketchanim::tracking {

int TrackSkeleton::childOf(int k) const {
  const int a = boneStart(k), c = boneEnd(k);
  return tree.parent[c] == a ? c : a;
}

TrackSkeleton makeTrackSkeleton(const Skeleton& s, double scale) {
  TrackSkeleton sk;
  sk.skel = s;
  sk.J = s.jointCount();
  sk.tree = bfsOrder(s, chooseRoot(s));
  sk.j0.resize(sk.J);
  for (int j = 0; j < sk.J; ++j) sk.j0[j] = Vec2(s.joints(j, 0), s.joints(j, 1)) * scale;
  sk.len0.assign(sk.J, 0.0);
  for (int j = 0; j < sk.J; ++j)
    if (sk.tree.parent[j] >= 0) sk.len0[j] = (sk.j0[j] - sk.j0[sk.tree.parent[j]]).norm();
  sk.subtreeSize.assign(sk.J, 1);
  for (auto it = sk.tree.order.rbegin(); it != sk.tree.order.rend(); ++it)
    if (sk.tree.parent[*it] >= 0) sk.subtreeSize[sk.tree.parent[*it]] += sk.subtreeSize[*it];
  return sk;
}

JointState jointsAtFrameZero(const TrackSkeleton& sk) {
  JointState js;
  js.A.assign(sk.J, Mat2::Identity());
  js.b = sk.j0;
  js.pos = sk.j0;
  js.vis.assign(sk.J, true);
  return js;
}

Mat2 rotation(double angle) {
  Mat2 r;
  r << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  return r;
}

Mat2 rotationPart(const Mat2& m) {
  const double a = m(0, 0) + m(1, 1), b = m(1, 0) - m(0, 1);
  const double n = std::hypot(a, b);
  if (n < 1e-12) return Mat2::Identity();
  Mat2 r;
  r << a / n, -b / n, b / n, a / n;
  return r;
}

double segmentDistance(const Vec2& p, const Vec2& a, const Vec2& b, double* tOut) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  if (tOut) *tOut = t;
  return (p - (a + t * ab)).norm();
}

}  // namespace sketchanim::tracking
