// Similarities and their fits. See similarity.h.
#include "sketchanim/geometry/similarity.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>

namespace sketchanim {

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
  // the boundary, where the hypot of applySimilarity's residual does: the same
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
        Eigen::Vector2d p = applySimilarity(M, Eigen::Vector2d(x, y));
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

cv::Mat similarityToCv(const Similarity2& S) {
  return (cv::Mat_<double>(2, 3) << S(0, 0), S(0, 1), S(0, 2), S(1, 0), S(1, 1), S(1, 2));
}

}  // namespace sketchanim
