#include "sketchanim/tracking/visibility.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sketchanim/tracking/joint_fit.h"

namespace sketchanim::tracking {

namespace {

/// Canny's high threshold for the region edges (the low one is half).
constexpr double kRegionEdge = 60;
/// A point whose bone has less than this fraction of the main bone's length
/// in its region shows the main bone; a second bone above it competes.
constexpr double kRegionShortRatio = 0.5;
/// A point on an edge takes the nearest region within this many pixels.
constexpr int kEdgeReach = 3;
/// What covers a joint is looked for within this fraction of its
/// neighbourhood radius (at least kCoverSpacings grid spacings) ...
constexpr double kCoverRadius = 0.5, kCoverSpacings = 2.5;
/// ... and hides it when its own points weigh less than this fraction of the others'.
constexpr double kVisibleOwnRatio = 0.5;

/// Frame 0's regions: labels (CV_32S, > 0 inside a region) of the pixels
/// between colour edges inside the mask; the label count.
int regionLabels(const cv::Mat& frame0Bgr, const cv::Mat& mask, cv::Mat& labels) {
  cv::Mat edges, flat;
  cv::Canny(frame0Bgr, edges, kRegionEdge * 0.5, kRegionEdge, 3, true);
  cv::dilate(edges, edges, cv::Mat());
  cv::bitwise_not(edges, flat);
  if (!mask.empty()) flat &= mask > 127;
  return cv::connectedComponents(flat, labels, 4, CV_32S);
}

/// Length (work pixels) of each bone inside each region, sampled every half
/// pixel: per bone, sparse (label, length) pairs.
using RegionLengths = std::vector<std::vector<std::pair<int, double>>>;
RegionLengths boneLengthsInRegions(const TrackSkeleton& sk, const cv::Mat& labels) {
  RegionLengths inside(sk.boneCount());
  for (int k = 0; k < sk.boneCount(); ++k) {
    const Vec2 a = sk.j0[sk.boneStart(k)], c = sk.j0[sk.boneEnd(k)];
    const double L = (c - a).norm();
    const int steps = std::max(1, int(std::ceil(2 * L)));
    for (int s = 0; s <= steps; ++s) {
      const Vec2 q = a + (c - a) * (double(s) / steps);
      const int x = int(std::floor(q.x())), y = int(std::floor(q.y()));
      if (x < 0 || y < 0 || x >= labels.cols || y >= labels.rows) continue;
      const int l = labels.at<int>(y, x);
      if (l <= 0) continue;
      const double w = L / (steps + 1);
      bool found = false;
      for (auto& [ll, len] : inside[k])
        if (ll == l) len += w, found = true;
      if (!found) inside[k].emplace_back(l, w);
    }
  }
  return inside;
}

double lengthIn(const RegionLengths& inside, int k, int l) {
  for (auto& [ll, len] : inside[k])
    if (ll == l) return len;
  return 0.0;
}

/// The region of the point at (x, y): its pixel's, or on an edge the nearest
/// within kEdgeReach; <= 0 for none.
int regionAt(const cv::Mat& labels, int x, int y) {
  int l = labels.at<int>(y, x);
  if (l > 0) return l;
  int bestD = 1 << 30;
  for (int yy = std::max(0, y - kEdgeReach); yy <= std::min(labels.rows - 1, y + kEdgeReach); ++yy)
    for (int xx = std::max(0, x - kEdgeReach); xx <= std::min(labels.cols - 1, x + kEdgeReach); ++xx) {
      const int ll = labels.at<int>(yy, xx), d = (xx - x) * (xx - x) + (yy - y) * (yy - y);
      if (ll > 0 && d < bestD) bestD = d, l = ll;
    }
  return l;
}

/// The bones' family relations the regions rule needs.
struct BoneFamily {
  const TrackSkeleton& sk;
  std::vector<int> longestChild;  ///< per joint, its longest child bone (-1: none)

  explicit BoneFamily(const TrackSkeleton& s) : sk(s), longestChild(s.J, -1) {
    std::vector<double> longestLen(sk.J, -1.0);
    for (int k = 0; k < sk.boneCount(); ++k) {
      const int p = parentJoint(k);
      const double L = (sk.j0[sk.boneStart(k)] - sk.j0[sk.boneEnd(k)]).norm();
      if (p >= 0 && L > longestLen[p]) longestLen[p] = L, longestChild[p] = k;
    }
  }
  /// The joint bone k hangs off.
  int parentJoint(int k) const { return sk.tree.parent[sk.childOf(k)]; }
  /// Bone m is on the path from bone k to the root.
  bool ancestor(int m, int k) const {
    const int cm = sk.childOf(m);
    for (int j = parentJoint(k); j >= 0; j = sk.tree.parent[j])
      if (j == cm) return true;
    return false;
  }
};

}  // namespace

void assignPointsToRegions(const cv::Mat& frame0Bgr, const cv::Mat& mask, const TrackSkeleton& sk,
                           const TrackOptions::Visibility& opt, TrackPoints& pts) {
  pts.visBone = pts.bone;
  cv::Mat labels;
  const int n = regionLabels(frame0Bgr, mask, labels);
  if (n <= 1) return;
  const RegionLengths inside = boneLengthsInRegions(sk, labels);
  std::vector<int> mainBone(n, -1);
  std::vector<double> mainLen(n, 0.0), secondLen(n, 0.0);
  for (int k = 0; k < sk.boneCount(); ++k)
    for (auto& [l, len] : inside[k]) {
      if (len > mainLen[l]) secondLen[l] = mainLen[l], mainLen[l] = len, mainBone[l] = k;
      else secondLen[l] = std::max(secondLen[l], len);
    }
  const BoneFamily family(sk);
  Vec2 lo = sk.j0[0], hi = sk.j0[0];
  for (int j = 1; j < sk.J; ++j) lo = lo.cwiseMin(sk.j0[j]), hi = hi.cwiseMax(sk.j0[j]);
  const double skelDiag = (hi - lo).norm();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const int x = std::min(labels.cols - 1, int(pts.p0[i].x)), y = std::min(labels.rows - 1, int(pts.p0[i].y));
    const int l = regionAt(labels, x, y);
    const int own = pts.bone[i];
    if (l <= 0 || mainBone[l] < 0 || mainBone[l] == own) continue;
    const int m = mainBone[l];
    // A parent part's region keeps the short bones hanging off it (the
    // torso owns the shoulders): no transfer to an ancestor or a sibling.
    const int pm = family.parentJoint(m);
    const bool sibling = pm == family.parentJoint(own);
    if (family.ancestor(m, own) || (sibling && (!opt.regionSiblingLongestOnly || family.longestChild[pm] == m))) continue;
    if (secondLen[l] > kRegionShortRatio * mainLen[l]) continue;  // competing bones: no clear part
    // A bone of its own size lying mostly in the region is part of it (weak
    // edges merged parts), not a short bone under a limb.
    const double ownLen = (sk.j0[sk.boneStart(own)] - sk.j0[sk.boneEnd(own)]).norm();
    if (opt.regionWholeBoneRatio > 0 && ownLen >= opt.regionWholeBoneRatio * mainLen[l] &&
        lengthIn(inside, own, l) >= 0.5 * ownLen)
      continue;
    // No part is thicker than regionMaxReach x the character's size.
    const double dm = segmentDistance(Vec2(pts.p0[i].x, pts.p0[i].y), sk.j0[sk.boneStart(m)], sk.j0[sk.boneEnd(m)]);
    if (opt.regionMaxReach > 0 && dm > opt.regionMaxReach * skelDiag) continue;
    if (lengthIn(inside, own, l) < kRegionShortRatio * mainLen[l]) pts.visBone[i] = m;
  }
}

namespace {

double coverRadius(const TrackPoints& pts, int j) {
  return std::max(kCoverSpacings * pts.spacing, kCoverRadius * pts.jointRadius[j]);
}

/// Whether joint j, whose neighbourhood points all died, still shows its
/// frame-0 look: of the frame-0 points within its cover radius, placed where
/// the pose puts them, enough keep their grey values.
bool looksAsOnFrameZero(int j, const cv::Mat& gray, const TrackSkeleton& sk, const TrackPoints& pts,
                        const JointState& js, const TrackOptions::Visibility& opt) {
  const double r = coverRadius(pts, j);
  int n = 0, agree = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double dx = pts.p0[i].x - sk.j0[j].x(), dy = pts.p0[i].y - sk.j0[j].y();
    if (dx * dx + dy * dy > r * r) continue;
    const Vec2 q = predictPoint(pts, int(i), sk, js);
    if (!q.allFinite()) continue;
    ++n;
    if (std::abs(sampleGray(gray, q.x(), q.y()) - pts.ref0[i]) < opt.lostAgreeGrey) ++agree;
  }
  return n > 0 && agree >= opt.lostAgreeFraction * n;
}

}  // namespace

void decideVisibility(const cv::Mat& gray, const TrackSkeleton& sk, const TrackPoints& pts,
                      const std::vector<double>& frac, const TrackOptions::Visibility& opt, JointState& js) {
  std::vector<double> own(sk.J, 0.0), foreign(sk.J, 0.0);
  for (int j = 0; j < sk.J; ++j) {
    const double r = coverRadius(pts, j);
    const double r2 = r * r, s2 = 2 * (0.6 * r) * (0.6 * r);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (!pts.alive[i]) continue;
      const double dx = pts.cur[i].x - js.pos[j].x(), dy = pts.cur[i].y - js.pos[j].y();
      const double d2 = dx * dx + dy * dy;
      if (d2 > r2) continue;
      const double w = std::exp(-d2 / s2) * pts.quality[i];
      if (sk.touches(pts.visBone[i], j)) own[j] += w;
      else foreign[j] += w;
    }
  }
  for (int j = 0; j < sk.J; ++j) {
    const bool covered = foreign[j] > 0 && own[j] < kVisibleOwnRatio * foreign[j];
    bool lost = frac[j] < kMinLiveFraction && own[j] + foreign[j] <= 0;
    if (lost && opt.lostAppearanceCheck) lost = !looksAsOnFrameZero(j, gray, sk, pts, js, opt);
    js.vis[j] = !covered && !lost;
  }
}

}  // namespace sketchanim::tracking
