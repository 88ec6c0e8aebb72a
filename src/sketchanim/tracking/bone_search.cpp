#include "sketchanim/tracking/bone_search.h"

#include <algorithm>
#include <cmath>

#include "sketchanim/tracking/rematch.h"

namespace sketchanim::tracking {

namespace {

/// Turns over +-kRange degrees in steps of kStep, then a quarter step about the best.
constexpr double kRangeDegrees = 45, kStepDegrees = 3;
/// Adopted when the cost falls below kGain x the flow pose's cost and by at
/// least kMinGain grey levels (mean per point).
constexpr double kGain = 0.8, kMinGain = 3;
/// Only limbs: bones whose child's subtree holds at most this fraction of the joints.
constexpr double kMaxSubtree = 0.34;
/// Only bones whose child joint lost points (live fraction below kMaxLiveFraction)
/// or whose flow pose looks wrong (mean grey difference above kMinCost).
constexpr double kMaxLiveFraction = 0.6, kMinCost = 10;
/// A point's grey difference counts at most this much (occluders, the frame's edge).
constexpr double kMaxGreyDifference = 40;
/// Bones with fewer points are not searched.
constexpr std::size_t kMinPoints = 8;

/// Mean truncated grey difference of bone points `ids` turned by `angle` and
/// scaled by s about joint a (placed at `at`) against their frame-0 values.
double turnCost(const cv::Mat& gray, const TrackPoints& pts, const std::vector<int>& ids, const Vec2& a0,
                const Vec2& at, double angle, double s) {
  const double cs = std::cos(angle) * s, sn = std::sin(angle) * s;
  double sum = 0;
  for (int i : ids) {
    const double dx = pts.p0[i].x - a0.x(), dy = pts.p0[i].y - a0.y();
    const double qx = at.x() + cs * dx - sn * dy, qy = at.y() + sn * dx + cs * dy;
    double e = std::abs(sampleGray(gray, qx, qy) - pts.ref0[i]);
    if (qx < 0 || qy < 0 || qx > gray.cols - 1 || qy > gray.rows - 1) e = kMaxGreyDifference;
    sum += std::min(e, kMaxGreyDifference);
  }
  return sum / ids.size();
}

/// Turns joint c's subtree about its parent a by dA; its points that now
/// disagree with their prediction are lost.
void turnSubtree(int c, int a, double dA, const TrackSkeleton& sk, TrackPoints& pts, JointState& js) {
  const Mat2 R = rotation(dA);
  std::vector<bool> inSub(sk.J, false);
  inSub[c] = true;
  for (int j : sk.tree.order)
    if (sk.tree.parent[j] >= 0 && inSub[sk.tree.parent[j]]) inSub[j] = true;
  for (int j = 0; j < sk.J; ++j) {
    if (!inSub[j]) continue;
    js.pos[j] = js.pos[a] + R * (js.pos[j] - js.pos[a]);
    js.A[j] = R * js.A[j];
    js.b[j] = js.pos[j];
  }
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const int k = pts.bone[i];
    if (!inSub[sk.boneStart(k)] && !inSub[sk.boneEnd(k)]) continue;
    if (!pts.alive[i]) continue;
    const Vec2 q = predictPoint(pts, int(i), sk, js);
    if ((q - Vec2(pts.cur[i].x, pts.cur[i].y)).norm() > 2 * kRematchRadius) pts.alive[i] = 0;
  }
}

}  // namespace

void searchBones(const cv::Mat& gray, const TrackSkeleton& sk, const std::vector<double>& frac, TrackPoints& pts,
                 JointState& js) {
  const std::vector<std::vector<int>> byBone = pointsByBone(pts, sk.boneCount());
  const double step = kStepDegrees * M_PI / 180, range = kRangeDegrees * M_PI / 180;
  for (int c : sk.tree.order) {
    const int a = sk.tree.parent[c];
    if (a < 0) continue;
    const std::vector<int>& ids = byBone[sk.tree.parentBone[c]];
    if (ids.size() < kMinPoints) continue;
    const Vec2 v0 = sk.j0[c] - sk.j0[a], v = js.pos[c] - js.pos[a];
    const double n0 = v0.norm(), n = v.norm();
    if (n0 < 1e-9 || n < 1e-9) continue;
    const double s = n / n0;
    const double base = std::atan2(v.y(), v.x()) - std::atan2(v0.y(), v0.x());
    auto cost = [&](double angle) { return turnCost(gray, pts, ids, sk.j0[a], js.pos[a], angle, s); };
    const double c0 = cost(base);
    if (sk.subtreeSize[c] > kMaxSubtree * sk.J) continue;
    if (frac[c] >= kMaxLiveFraction && c0 < kMinCost) continue;
    double bestC = c0, bestA = base;
    for (double d = -range; d <= range + 1e-9; d += step) {
      const double cc = cost(base + d);
      if (cc < bestC) bestC = cc, bestA = base + d;
    }
    for (double d = -step; d <= step + 1e-9; d += step / 4) {
      const double cc = cost(bestA + d);
      if (cc < bestC) bestC = cc, bestA = bestA + d;
    }
    if (!(bestC < kGain * c0) || c0 - bestC < kMinGain || std::abs(bestA - base) < 0.5 * step) continue;
    turnSubtree(c, a, bestA - base, sk, pts, js);
  }
}

}  // namespace sketchanim::tracking
