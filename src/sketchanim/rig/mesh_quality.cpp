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
}  // namespace

double boneAngleErrorDegrees(const Eigen::MatrixX2d& a, const Eigen::MatrixX2d& b, const Eigen::MatrixX2i& bones) {
  if (a.rows() != b.rows()) throw std::invalid_argument("joint sets differ in size");
  double sum = 0;
  int n = 0;
  for (int i = 0; i < bones.rows(); ++i) {
    int p = bones(i, 0), c = bones(i, 1);
    if (p < 0 || c < 0 || p >= a.rows() || c >= a.rows()) throw std::invalid_argument("bone index out of range");
    Eigen::Vector2d u = (a.row(c) - a.row(p)).transpose(), v = (b.row(c) - b.row(p)).transpose();
    if (u.norm() == 0 || v.norm() == 0) continue;
    double ang = std::atan2(u.x() * v.y() - u.y() * v.x(), u.dot(v));  // in [-pi, pi]
    sum += std::abs(ang) * 180.0 / kPi;
    ++n;
  }
  return n == 0 ? 0.0 : sum / n;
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

int flippedTriangles(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& deformed, const Eigen::MatrixX3i& F) {
  if (rest.rows() != deformed.rows()) throw std::invalid_argument("vertex sets differ in size");
  Eigen::VectorXd a = triangleSignedAreas(rest, F), b = triangleSignedAreas(deformed, F);
  int flipped = 0;
  for (int i = 0; i < F.rows(); ++i) {
    if (a(i) == 0) continue;
    if (a(i) * b(i) <= 0) ++flipped;
  }
  return flipped;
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
