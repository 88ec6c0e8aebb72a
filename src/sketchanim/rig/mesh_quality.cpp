// Mesh-quality measures (see mesh_quality.h).
#include "sketchanim/rig/mesh_quality.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace sketchanim {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Bones of the reference no longer than this (pixels) have no direction.
constexpr double kMinBoneLength = 1e-6;
}  // namespace

double boneAngleErrorDegrees(const std::vector<Eigen::MatrixX2d>& a, const std::vector<Eigen::MatrixX2d>& b,
                             const Eigen::MatrixX2i& bones) {
  const std::size_t frames = std::min(a.size(), b.size());
  double sum = 0;
  long n = 0;
  for (std::size_t f = 0; f < frames; ++f) {
    if (a[f].rows() != b[f].rows()) throw std::invalid_argument("joint sets differ in size");
    for (int i = 0; i < bones.rows(); ++i) {
      const int p = bones(i, 0), c = bones(i, 1);
      if (p < 0 || c < 0 || p >= a[f].rows() || c >= a[f].rows()) throw std::invalid_argument("bone index out of range");
      const Eigen::Vector2d u = (a[f].row(c) - a[f].row(p)).transpose(), v = (b[f].row(c) - b[f].row(p)).transpose();
      if (v.norm() <= kMinBoneLength) continue;
      sum += std::abs(std::remainder(std::atan2(u.y(), u.x()) - std::atan2(v.y(), v.x()), 2 * kPi));
      ++n;
    }
  }
  return n == 0 ? 0.0 : sum / n * 180.0 / kPi;
}

double boneAngleErrorDegrees(const Eigen::MatrixX2d& a, const Eigen::MatrixX2d& b, const Eigen::MatrixX2i& bones) {
  return boneAngleErrorDegrees(std::vector<Eigen::MatrixX2d>{a}, std::vector<Eigen::MatrixX2d>{b}, bones);
}

Eigen::VectorXd triangleSignedAreas(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F) {
  Eigen::VectorXd A(F.rows());
  for (int i = 0; i < F.rows(); ++i) {
    for (int k = 0; k < 3; ++k)
      if (F(i, k) < 0 || F(i, k) >= V.rows()) throw std::invalid_argument("face index out of range");
    Eigen::RowVector2d p = V.row(F(i, 0)), q = V.row(F(i, 1)), r = V.row(F(i, 2));
    A(i) = 0.5 * ((q.x() - p.x()) * (r.y() - p.y()) - (r.x() - p.x()) * (q.y() - p.y()));
  }
  return A;
}

int flippedTriangles(const Eigen::VectorXd& restArea, const Eigen::VectorXd& area) {
  if (restArea.size() != area.size()) throw std::invalid_argument("area sets differ in size");
  int flipped = 0;
  for (Eigen::Index i = 0; i < area.size(); ++i)
    if (restArea(i) != 0 && restArea(i) * area(i) <= 0) ++flipped;
  return flipped;
}

int flippedTriangles(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& deformed, const Eigen::MatrixX3i& F) {
  if (rest.rows() != deformed.rows()) throw std::invalid_argument("vertex sets differ in size");
  return flippedTriangles(triangleSignedAreas(rest, F), triangleSignedAreas(deformed, F));
}

double maxAreaRatio(const Eigen::VectorXd& restArea, const Eigen::VectorXd& area) {
  if (restArea.size() != area.size()) throw std::invalid_argument("area sets differ in size");
  double m = 0;
  for (Eigen::Index i = 0; i < area.size(); ++i)
    if (restArea(i) != 0) m = std::max(m, std::abs(area(i) / restArea(i)));
  return m;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  p = std::clamp(p, 0.0, 1.0);
  double pos = p * (v.size() - 1);
  std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  std::size_t hi = std::min(v.size() - 1, lo + 1);
  double t = pos - lo;
  return v[lo] * (1 - t) + v[hi] * t;
}

namespace {
std::vector<double> ratios(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& deformed, const Eigen::MatrixX3i& F,
                           bool distortion) {
  if (rest.rows() != deformed.rows()) throw std::invalid_argument("vertex sets differ in size");
  Eigen::VectorXd a = triangleSignedAreas(rest, F), b = triangleSignedAreas(deformed, F);
  std::vector<double> r;
  for (int i = 0; i < F.rows(); ++i) {
    if (a(i) == 0) continue;
    if (distortion) {
      double q = std::abs(b(i)) / std::abs(a(i));
      r.push_back(q == 0 ? std::numeric_limits<double>::infinity() : std::max(q, 1.0 / q));
    } else {
      r.push_back(b(i) / a(i));
    }
  }
  return r;
}
}  // namespace

double areaDistortionPercentile(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& deformed,
                                const Eigen::MatrixX3i& F, double p) {
  std::vector<double> r = ratios(rest, deformed, F, true);
  return r.empty() ? 1.0 : percentile(r, p);
}

double areaRatioPercentile(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& deformed, const Eigen::MatrixX3i& F,
                           double p) {
  std::vector<double> r = ratios(rest, deformed, F, false);
  return r.empty() ? 1.0 : percentile(r, p);
}

double temporalJitter(const std::vector<Eigen::MatrixX2d>& frames) {
  if (frames.size() < 3) return 0;
  double sum = 0;
  long long n = 0;
  for (std::size_t t = 1; t + 1 < frames.size(); ++t) {
    if (frames[t - 1].rows() != frames[t].rows() || frames[t + 1].rows() != frames[t].rows())
      throw std::invalid_argument("frames differ in vertex count");
    for (int i = 0; i < frames[t].rows(); ++i) {
      sum += (frames[t + 1].row(i) - 2 * frames[t].row(i) + frames[t - 1].row(i)).norm();
      ++n;
    }
  }
  return n == 0 ? 0.0 : sum / n;
}
}  // namespace sketchanim
