#include "sketchanim/vision/camera_motion.h"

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

namespace {

/// fitSimilarity over the pairs idx[0..count) (increasing indices): the one
/// arithmetic for all the pairs and for the two-pair RANSAC samples (the
/// same sums in the same order: the same bits).
Similarity2 fitOver(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b, const size_t* idx,
                    size_t count) {
  // b - mb = q (a - ma) in complex numbers, q = s e^{i theta}.
  std::complex<double> ma(0, 0), mb(0, 0);
  double n = 0;
  for (size_t k = 0; k < count; ++k) {
    const size_t i = idx[k];
    ma += std::complex<double>(a[i].x, a[i].y), mb += std::complex<double>(b[i].x, b[i].y), n += 1;
  }
  if (n < 1) return identitySimilarity();
  ma /= n;
  mb /= n;
  std::complex<double> num(0, 0);
  double den = 0;
  for (size_t k = 0; k < count; ++k) {
    const size_t i = idx[k];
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

}  // namespace

Similarity2 fitSimilarity(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b,
                          const std::vector<unsigned char>& use) {
  std::vector<size_t> idx;
  idx.reserve(a.size());
  for (size_t i = 0; i < a.size(); ++i)
    if (use[i]) idx.push_back(i);
  return fitOver(a, b, idx.data(), idx.size());
}

bool fitSimilarityRansac(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b, double tolerance,
                         Similarity2& S, std::vector<unsigned char>& inliers, int iterations) {
  const size_t n = a.size();
  inliers.assign(n, 0);
  if (n < 2) return false;
  // A pair is within tolerance when hypot(residual) <= tolerance; the
  // squared residual decides (no hypot) except within a relative 1e-9 of
  // the boundary, where the hypot of apply()'s residual does: the same
  // flags as hypot everywhere, at a fraction of the cost.
  const double tol2 = tolerance * tolerance, below = tol2 * (1 - 1e-9), above = tol2 * (1 + 1e-9);
  auto count = [&](const Similarity2& M, std::vector<unsigned char>& flags) {
    const double m00 = M(0, 0), m01 = M(0, 1), m02 = M(0, 2), m10 = M(1, 0), m11 = M(1, 1), m12 = M(1, 2);
    int c = 0;
    for (size_t i = 0; i < n; ++i) {
      const double x = a[i].x, y = a[i].y;
      const double dx = m00 * x + m01 * y + m02 - b[i].x, dy = m10 * x + m11 * y + m12 - b[i].y;
      const double d2 = dx * dx + dy * dy;
      bool in = d2 <= below;
      if (!in && d2 <= above) {
        Eigen::Vector2d p = apply(M, x, y);
        in = std::hypot(p.x() - b[i].x, p.y() - b[i].y) <= tolerance;
      }
      flags[i] = in;
      c += in;
    }
    return c;
  };
  std::uint64_t state = 0x9E3779B97F4A7C15ULL;  // fixed sequence: deterministic
  int best = -1;
  std::vector<unsigned char> flags(n);
  for (int it = 0; it < iterations; ++it) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    size_t i = static_cast<size_t>((state >> 33) % n), j = static_cast<size_t>((state >> 13) % n);
    if (i == j || std::hypot(a[i].x - a[j].x, a[i].y - a[j].y) < 4) continue;
    const size_t pair[2] = {std::min(i, j), std::max(i, j)};
    Similarity2 M = fitOver(a, b, pair, 2);
    int c = count(M, flags);
    if (c > best) best = c, inliers = flags;
    if (best == static_cast<int>(n)) break;  // every pair agrees: no sample can do better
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

namespace {

/// estimateCameraMotion on images or pyramids (cv::calcOpticalFlowPyrLK
/// takes either) of size `size`.
CameraMotionResult estimate(cv::InputArray in0, const std::vector<cv::Point2f>& corners0, cv::InputArray in1,
                            cv::Size size, const CameraMotionOptions& opt, const Similarity2& guess) {
  CameraMotionResult res;
  if (static_cast<int>(corners0.size()) < opt.minCorners) return res;
  const int W = size.width, H = size.height;
  std::vector<cv::Point2f> p1;
  std::vector<unsigned char> ok;
  std::vector<float> err;
  int flags = 0;
  if (!(guess == identitySimilarity())) {
    p1.reserve(corners0.size());
    for (const cv::Point2f& p : corners0) {
      const Eigen::Vector2d q = apply(guess, p.x, p.y);
      p1.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
    }
    flags = cv::OPTFLOW_USE_INITIAL_FLOW;
  }
  cv::calcOpticalFlowPyrLK(in0, in1, corners0, p1, ok, err, cv::Size(opt.lkWindow, opt.lkWindow), opt.lkLevels,
                           cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01), flags);
  std::vector<cv::Point2f> a, b;
  std::vector<size_t> from;  // index in corners0 of each pair
  for (size_t i = 0; i < corners0.size(); ++i) {
    if (!ok[i] || p1[i].x < 0 || p1[i].y < 0 || p1[i].x >= W || p1[i].y >= H) continue;
    a.push_back(corners0[i]);
    b.push_back(p1[i]);
    from.push_back(i);
  }
  res.tracked = static_cast<int>(a.size());
  if (res.tracked < opt.minCorners) return res;
  Similarity2 S;
  std::vector<unsigned char> inl;
  if (!fitSimilarityRansac(a, b, opt.inlierTolerance, S, inl)) return res;
  double moved = 0;
  res.inlierFlags.assign(corners0.size(), 0);
  for (size_t i = 0; i < a.size(); ++i) {
    if (!inl[i]) continue;
    ++res.inliers;
    res.inlierFlags[from[i]] = 1;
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

}  // namespace

CameraMotionResult estimateCameraMotion(const cv::Mat& gray0, const std::vector<cv::Point2f>& corners0,
                                        const cv::Mat& gray1, const CameraMotionOptions& opt,
                                        const Similarity2& guess) {
  if (gray0.size() != gray1.size()) return {};
  return estimate(gray0, corners0, gray1, gray0.size(), opt, guess);
}

CameraMotionResult estimateCameraMotion(const std::vector<cv::Mat>& pyr0, const std::vector<cv::Point2f>& corners0,
                                        const std::vector<cv::Mat>& pyr1, const CameraMotionOptions& opt,
                                        const Similarity2& guess) {
  if (pyr0.empty() || pyr1.empty() || pyr0[0].size() != pyr1[0].size()) return {};
  return estimate(pyr0, corners0, pyr1, pyr0[0].size(), opt, guess);
}

cv::Mat similarityToCv(const Similarity2& S) {
  return (cv::Mat_<double>(2, 3) << S(0, 0), S(0, 1), S(0, 2), S(1, 0), S(1, 1), S(1, 2));
}

}  // namespace sketchanim
