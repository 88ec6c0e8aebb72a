#include "sketchanim/tracking/point_set.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace sketchanim::tracking {

namespace {

/// A neighbourhood holds at least this many points, however small its radius.
constexpr std::size_t kMinNeighbours = 10;
/// The neighbourhood weight's Gaussian sigma, as a fraction of the radius.
constexpr double kNeighbourSigma = 0.6;

/// Per joint, the neighbourhood radius (work pixels).
std::vector<double> neighbourhoodRadii(const TrackSkeleton& sk, const std::vector<double>& boneLen, cv::Size workSize,
                                       const TrackOptions::Points& opt, double scale) {
  const double diag = std::hypot(workSize.width, workSize.height);
  auto adj = adjacency(sk.skel);
  std::vector<double> radius(sk.J);
  for (int j = 0; j < sk.J; ++j) {
    if (opt.neighbourhoodRadius > 0) {
      radius[j] = opt.neighbourhoodRadius * scale;
      continue;
    }
    double shortest = 1e300;
    for (auto [nb, bi] : adj[j]) shortest = std::min(shortest, boneLen[bi]);
    radius[j] = std::clamp(0.45 * shortest, 6.0 * std::min(1.0, scale * 2), std::max(6.0, 0.05 * diag));
  }
  return radius;
}

/// Texture weight per point from the minimum eigenvalue of the structure
/// tensor, relative to the 80th percentile: flat points weigh 0.25.
std::vector<float> textureWeights(const cv::Mat& gray0, const std::vector<cv::Point2f>& p0) {
  cv::Mat eig;
  cv::cornerMinEigenVal(gray0, eig, 5, 3);
  std::vector<float> e(p0.size());
  for (std::size_t i = 0; i < p0.size(); ++i)
    e[i] = eig.at<float>(std::min(gray0.rows - 1, int(p0[i].y)), std::min(gray0.cols - 1, int(p0[i].x)));
  std::vector<float> es = e;
  float ref = 1e-6f;
  if (!es.empty()) {
    std::nth_element(es.begin(), es.begin() + es.size() * 8 / 10, es.end());
    ref = std::max(ref, es[es.size() * 8 / 10]);
  }
  std::vector<float> texture(p0.size());
  for (std::size_t i = 0; i < p0.size(); ++i) texture[i] = 0.25f + 0.75f * std::min(1.f, e[i] / ref);
  return texture;
}

/// Neighbourhoods: the points of each joint's bones within its radius, at
/// least the nearest kMinNeighbours; each point's home joint is the nearest
/// joint whose neighbourhood holds it.
void buildNeighbourhoods(const TrackSkeleton& sk, TrackPoints& pts) {
  const std::vector<double>& radius = pts.jointRadius;
  pts.nbr.assign(sk.J, {});
  pts.homeJoint.assign(pts.size(), -1);
  std::vector<double> homeD(pts.size(), 1e300);
  for (int j = 0; j < sk.J; ++j) {
    std::vector<std::pair<double, int>> byDist;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (!sk.touches(pts.bone[i], j)) continue;
      byDist.emplace_back((Vec2(pts.p0[i].x, pts.p0[i].y) - sk.j0[j]).norm(), int(i));
    }
    std::sort(byDist.begin(), byDist.end());
    const double sigma = kNeighbourSigma * radius[j];
    for (std::size_t r = 0; r < byDist.size(); ++r) {
      auto [d, i] = byDist[r];
      if (d > radius[j] && r >= kMinNeighbours) break;
      const double w = std::exp(-d * d / (2 * sigma * sigma)) * pts.texture[i];
      pts.nbr[j].idx.push_back(i);
      pts.nbr[j].w.push_back(w);
      pts.nbr[j].total += w;
      if (d < homeD[i]) homeD[i] = d, pts.homeJoint[i] = j;
    }
  }
}

}  // namespace

TrackPoints samplePoints(const TrackSkeleton& sk, const cv::Mat& gray0, const cv::Mat& mask,
                         const TrackOptions::Points& opt, double scale) {
  const cv::Size workSize = gray0.size();
  const int B = sk.boneCount();
  std::vector<double> boneLen(B);
  for (int k = 0; k < B; ++k) boneLen[k] = (sk.j0[sk.boneStart(k)] - sk.j0[sk.boneEnd(k)]).norm();
  std::vector<double> sorted = boneLen;
  std::sort(sorted.begin(), sorted.end());
  const double medianLen = sorted[sorted.size() / 2];
  TrackPoints pts;
  pts.jointRadius = neighbourhoodRadii(sk, boneLen, workSize, opt, scale);
  const std::vector<double>& radius = pts.jointRadius;
  const double band = opt.bandRadius > 0 ? opt.bandRadius * scale : std::max(4.0, 0.3 * medianLen);

  // Candidate pixels: inside the mask (or the band), assigned to the nearest
  // bone, within the radius of one of that bone's joints.
  struct Cand {
    float x, y;
    int bone;
    float t;
  };
  std::vector<Cand> cands;
  for (int y = 0; y < workSize.height; ++y) {
    for (int x = 0; x < workSize.width; ++x) {
      Vec2 p(x + 0.5, y + 0.5);
      if (!mask.empty() && mask.at<unsigned char>(y, x) <= 127) continue;
      int bestBone = -1;
      double bestD = 1e300, bestT = 0;
      for (int k = 0; k < B; ++k) {
        double t;
        double d = segmentDistance(p, sk.j0[sk.boneStart(k)], sk.j0[sk.boneEnd(k)], &t);
        if (d < bestD) bestD = d, bestBone = k, bestT = t;
      }
      if (mask.empty() && bestD > band) continue;
      const int a = sk.boneStart(bestBone), c = sk.boneEnd(bestBone);
      if ((p - sk.j0[a]).norm() > radius[a] && (p - sk.j0[c]).norm() > radius[c]) continue;
      cands.push_back({float(p.x()), float(p.y()), bestBone, float(bestT)});
    }
  }
  // Subsample on a regular grid to about maxPoints.
  const double spacing = std::max(1.0, std::sqrt(double(cands.size()) / std::max(1, opt.maxPoints)));
  pts.spacing = spacing;
  for (const Cand& c : cands) {
    int gx = int(std::floor((c.x - 0.5) / spacing)), gy = int(std::floor((c.y - 0.5) / spacing));
    float cx = float((gx + 0.5) * spacing), cy = float((gy + 0.5) * spacing);
    if (std::abs(c.x - 0.5f - cx) > 0.5f || std::abs(c.y - 0.5f - cy) > 0.5f) continue;
    pts.p0.emplace_back(c.x, c.y);
    pts.bone.push_back(c.bone);
    pts.boneT.push_back(c.t);
  }
  pts.texture = textureWeights(gray0, pts.p0);
  buildNeighbourhoods(sk, pts);
  pts.visBone = pts.bone;
  pts.cur = pts.p0;
  pts.alive.assign(pts.size(), 1);
  pts.quality.assign(pts.size(), 1.f);
  pts.ref0.resize(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) pts.ref0[i] = sampleGray(gray0, pts.p0[i].x, pts.p0[i].y);
  return pts;
}

Vec2 predictPoint(const TrackPoints& pts, int i, const TrackSkeleton& sk, const JointState& js) {
  const int a = sk.boneStart(pts.bone[i]), c = sk.boneEnd(pts.bone[i]);
  const Vec2 p(pts.p0[i].x, pts.p0[i].y);
  const Vec2 qa = js.A[a] * (p - sk.j0[a]) + js.b[a];
  const Vec2 qc = js.A[c] * (p - sk.j0[c]) + js.b[c];
  const double t = pts.boneT[i];
  return (1 - t) * qa + t * qc;
}

float sampleGray(const cv::Mat& g, double x, double y) {
  x = std::clamp(x, 0.0, double(g.cols - 1));
  y = std::clamp(y, 0.0, double(g.rows - 1));
  int x0 = int(x), y0 = int(y);
  int x1 = std::min(x0 + 1, g.cols - 1), y1 = std::min(y0 + 1, g.rows - 1);
  float fx = float(x - x0), fy = float(y - y0);
  const float a = g.at<unsigned char>(y0, x0), b = g.at<unsigned char>(y0, x1);
  const float c = g.at<unsigned char>(y1, x0), d = g.at<unsigned char>(y1, x1);
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
}

int agreeingPoints(const TrackPoints& pts, const cv::Mat& gray) {
  int n = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!pts.alive[i]) continue;
    const Vec2 q(pts.cur[i].x, pts.cur[i].y);
    if (q.allFinite() && std::abs(sampleGray(gray, q.x(), q.y()) - pts.ref0[i]) < kAgreeGrey) ++n;
  }
  return n;
}

std::vector<std::vector<int>> pointsByBone(const TrackPoints& pts, int boneCount) {
  std::vector<std::vector<int>> byBone(boneCount);
  for (std::size_t i = 0; i < pts.size(); ++i) byBone[pts.bone[i]].push_back(int(i));
  return byBone;
}

PointBox boxOf(const std::vector<cv::Point2f>& points) {
  PointBox box;
  for (const auto& p : points) box.add(p);
  return box;
}

}  // namespace sketchanim::tracking
