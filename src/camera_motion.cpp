#include "sketchanim/camera_motion.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace sketchanim {

namespace {

Eigen::Vector2d apply(const Similarity2& S, double x, double y) {
  return S.leftCols<2>() * Eigen::Vector2d(x, y) + S.col(2);
}

}  // namespace

Similarity2 identitySimilarity() {
  Similarity2 S;
  S << 1, 0, 0, 0, 1, 0;
  return S;
}

Similarity2 fitSimilarity(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b,
                          const std::vector<unsigned char>& use) {
  // b - mb = q (a - ma) in complex numbers, q = s e^{i theta}.
  std::complex<double> ma(0, 0), mb(0, 0);
  double n = 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (use[i]) ma += std::complex<double>(a[i].x, a[i].y), mb += std::complex<double>(b[i].x, b[i].y), n += 1;
  if (n < 1) return identitySimilarity();
  ma /= n;
  mb /= n;
  std::complex<double> num(0, 0);
  double den = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!use[i]) continue;
    std::complex<double> za = std::complex<double>(a[i].x, a[i].y) - ma, zb = std::complex<double>(b[i].x, b[i].y) - mb;
    num += std::conj(za) * zb;
    den += std::norm(za);
  }
  // Coincident points: a translation.
  const std::complex<double> q = den > 1e-9 ? num / den : std::complex<double>(1, 0), t = mb - q * ma;
  Similarity2 S;
  S << q.real(), -q.imag(), t.real(), q.imag(), q.real(), t.imag();
  return S;
}

bool fitSimilarityRansac(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b, double tolerance,
                         Similarity2& S, std::vector<unsigned char>& inliers, int iterations) {
  const size_t n = a.size();
  inliers.assign(n, 0);
  if (n < 2) return false;
  auto count = [&](const Similarity2& M, std::vector<unsigned char>& flags) {
    int c = 0;
    for (size_t i = 0; i < n; ++i) {
      Eigen::Vector2d p = apply(M, a[i].x, a[i].y);
      flags[i] = std::hypot(p.x() - b[i].x, p.y() - b[i].y) <= tolerance;
      c += flags[i];
    }
    return c;
  };
  std::uint64_t state = 0x9E3779B97F4A7C15ULL;  // fixed sequence: deterministic
  int best = -1;
  std::vector<unsigned char> flags(n), pair(n, 0);
  for (int it = 0; it < iterations; ++it) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    size_t i = static_cast<size_t>((state >> 33) % n), j = static_cast<size_t>((state >> 13) % n);
    if (i == j || std::hypot(a[i].x - a[j].x, a[i].y - a[j].y) < 4) continue;
    pair[i] = pair[j] = 1;
    Similarity2 M = fitSimilarity(a, b, pair);
    pair[i] = pair[j] = 0;
    int c = count(M, flags);
    if (c > best) best = c, inliers = flags;
  }
  if (best < 2) return false;
  S = fitSimilarity(a, b, inliers);
  count(S, inliers);
  return true;
}

std::vector<cv::Point2f> backgroundCorners(const cv::Mat& gray, const cv::Mat& allowed,
                                           const CameraMotionOptions& opt) {
  std::vector<cv::Point2f> corners;
  if (gray.empty() || opt.maxCorners <= 0) return corners;
  const double diag = std::hypot(gray.cols, gray.rows);
  const double minDistance = opt.minDistance > 0 ? opt.minDistance : std::max(4.0, diag / 80);
  cv::goodFeaturesToTrack(gray, corners, opt.maxCorners, 0.01, minDistance, allowed.empty() ? cv::noArray() : allowed,
                          5);
  return corners;
}

CameraMotionResult estimateCameraMotion(const cv::Mat& gray0, const std::vector<cv::Point2f>& corners0,
                                        const cv::Mat& gray1, const CameraMotionOptions& opt) {
  CameraMotionResult res;
  if (static_cast<int>(corners0.size()) < opt.minCorners || gray0.size() != gray1.size()) return res;
  const int W = gray0.cols, H = gray0.rows;
  std::vector<cv::Point2f> p1;
  std::vector<unsigned char> ok;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(gray0, gray1, corners0, p1, ok, err, cv::Size(opt.lkWindow, opt.lkWindow), opt.lkLevels,
                           cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01));
  std::vector<cv::Point2f> a, b;
  for (size_t i = 0; i < corners0.size(); ++i) {
    if (!ok[i] || p1[i].x < 0 || p1[i].y < 0 || p1[i].x >= W || p1[i].y >= H) continue;
    a.push_back(corners0[i]);
    b.push_back(p1[i]);
  }
  res.tracked = static_cast<int>(a.size());
  if (res.tracked < opt.minCorners) return res;
  Similarity2 S;
  std::vector<unsigned char> inl;
  if (!fitSimilarityRansac(a, b, opt.inlierTolerance, S, inl)) return res;
  double moved = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!inl[i]) continue;
    ++res.inliers;
    moved = std::max(moved, static_cast<double>(std::hypot(b[i].x - a[i].x, b[i].y - a[i].y)));
  }
  if (res.inliers < opt.minCorners || res.inliers < opt.minInlierFraction * res.tracked) return res;
  double worst = 0;  // how far the fit moves the image's corners
  for (Eigen::Vector2d c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(W, 0), Eigen::Vector2d(0, H), Eigen::Vector2d(W, H)})
    worst = std::max(worst, (apply(S, c.x(), c.y()) - c).norm());
  res.similarity = identitySimilarity();
  if (worst < opt.minMotion || moved < opt.minMotion) {
    res.status = CameraMotionStatus::Still;
    return res;
  }
  res.status = CameraMotionStatus::Moved;
  res.similarity = S;
  return res;
}

cv::Mat similarityToCv(const Similarity2& S) {
  return (cv::Mat_<double>(2, 3) << S(0, 0), S(0, 1), S(0, 2), S(1, 0), S(1, 1), S(1, 2));
}

}  // namespace sketchanim
