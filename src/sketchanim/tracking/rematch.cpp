#include "sketchanim/tracking/rematch.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sketchanim/tracking/forward_backward_lk.h"

namespace sketchanim::tracking {

namespace {

/// Margin of a bone's match region around its points (work pixels) ...
constexpr float kRegionMargin = 24.f;
/// ... and the smallest region worth matching.
constexpr int kMinRegion = 16;

/// Bone k's similarity q = M p + t from frame 0 to now (from its two joints,
/// scale within [0.5, 2]); false for a bone of no length.
bool boneSimilarity(int k, const TrackSkeleton& sk, const JointState& js, Mat2& M, Vec2& t) {
  const int a = sk.boneStart(k), c = sk.boneEnd(k);
  const Vec2 v0 = sk.j0[c] - sk.j0[a], v = js.pos[c] - js.pos[a];
  const double n0 = v0.norm(), n = v.norm();
  if (n0 < 1e-9 || n < 1e-9) return false;
  const double s = std::clamp(n / n0, 0.5, 2.0);
  const double ang = std::atan2(v.y(), v.x()) - std::atan2(v0.y(), v0.x());
  M = s * rotation(ang);
  const Vec2 mid0 = 0.5 * (sk.j0[a] + sk.j0[c]), mid = 0.5 * (js.pos[a] + js.pos[c]);
  t = mid - M * mid0;
  return true;
}

}  // namespace

void rematchPoints(const cv::Mat& gray0, const cv::Mat& gray, const TrackSkeleton& sk, const JointState& js,
                   float fbThreshold, TrackPoints& pts) {
  const std::vector<std::vector<int>> byBone = pointsByBone(pts, sk.boneCount());
  for (int k = 0; k < sk.boneCount(); ++k) {
    if (byBone[k].empty()) continue;
    Mat2 M;
    Vec2 t;
    if (!boneSimilarity(k, sk, js, M, t)) continue;
    // Each point from frame 0 warped by the bone, looked for where it is now.
    std::vector<int> ids;
    std::vector<cv::Point2f> from, guess;
    std::vector<float> limit;
    PointBox box;
    for (int i : byBone[k]) {
      const Vec2 w = M * Vec2(pts.p0[i].x, pts.p0[i].y) + t;
      const Vec2 q = pts.alive[i] ? Vec2(pts.cur[i].x, pts.cur[i].y) : predictPoint(pts, i, sk, js);
      if (!q.allFinite() || !w.allFinite()) continue;
      ids.push_back(i);
      from.emplace_back(float(w.x()), float(w.y()));
      guess.emplace_back(float(q.x()), float(q.y()));
      limit.push_back(float(pts.alive[i] ? kRematchRadius : 2 * kRematchRadius));
      box.add(from.back());
      box.add(guess.back());
    }
    if (ids.empty()) continue;
    const int ix0 = std::max(0, int(std::floor(box.x0 - kRegionMargin))),
              iy0 = std::max(0, int(std::floor(box.y0 - kRegionMargin)));
    const int ix1 = std::min(gray.cols, int(std::ceil(box.x1 + kRegionMargin))),
              iy1 = std::min(gray.rows, int(std::ceil(box.y1 + kRegionMargin)));
    if (ix1 - ix0 < kMinRegion || iy1 - iy0 < kMinRegion) continue;
    const cv::Rect roi(ix0, iy0, ix1 - ix0, iy1 - iy0);
    const cv::Point2f origin{float(ix0), float(iy0)};
    // Frame 0 warped by the bone over the region, matched into the frame's region.
    cv::Mat aff = (cv::Mat_<double>(2, 3) << M(0, 0), M(0, 1), t.x() - ix0, M(1, 0), M(1, 1), t.y() - iy0);
    cv::Mat warped0;
    cv::warpAffine(gray0, warped0, aff, roi.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    for (auto& z : from) z -= origin;
    for (auto& z : guess) z -= origin;
    const FbLkMatch m = forwardBackwardLk(warped0, gray(roi), from, guess, 1);
    for (std::size_t q = 0; q < ids.size(); ++q) {
      if (!m.accepted(q, fbThreshold, limit[q])) continue;
      const int i = ids[q];
      pts.cur[i] = m.to[q] + origin;
      if (!pts.alive[i]) pts.quality[i] = 0.5f;
      pts.alive[i] = 1;
    }
  }
}

}  // namespace sketchanim::tracking
