// Quality metrics (see metrics.h).
#include "sketchanim/metrics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace sketchanim {

namespace {
constexpr double kPi = 3.14159265358979323846;

void checkMask(const cv::Mat& m, const char* what) {
  if (m.empty() || m.type() != CV_8UC1) throw std::invalid_argument(std::string(what) + " must be a CV_8UC1 mask");
}
}  // namespace

double maskIoU(const cv::Mat& a, const cv::Mat& b) {
  checkMask(a, "mask a");
  checkMask(b, "mask b");
  if (a.size() != b.size()) throw std::invalid_argument("masks differ in size");
  long long inter = 0, uni = 0;
  for (int y = 0; y < a.rows; ++y) {
    const uchar* pa = a.ptr<uchar>(y);
    const uchar* pb = b.ptr<uchar>(y);
    for (int x = 0; x < a.cols; ++x) {
      bool ia = pa[x] > 127, ib = pb[x] > 127;
      inter += ia && ib;
      uni += ia || ib;
    }
  }
  return uni == 0 ? 1.0 : static_cast<double>(inter) / static_cast<double>(uni);
}

TapVidMetrics tapVidMetrics(const Tracks& truth, const Tracks& pred, const TapVidOptions& opt) {
  if (truth.frameCount() != pred.frameCount()) throw std::invalid_argument("tracks differ in frame count");
  if (truth.jointCount() != pred.jointCount()) throw std::invalid_argument("tracks differ in joint count");
  if (truth.width <= 0 || truth.height <= 0) throw std::invalid_argument("truth tracks have no video size");
  double sx = static_cast<double>(opt.evalSize) / truth.width, sy = static_cast<double>(opt.evalSize) / truth.height;
  std::size_t nt = opt.thresholds.size();
  if (nt == 0) throw std::invalid_argument("no thresholds");
  // Per threshold: within, TP, FP, FN.
  std::vector<std::array<long long, 4>> counts(nt, std::array<long long, 4>{0, 0, 0, 0});
  long long evaluated = 0, visible = 0, occCorrect = 0;
  for (int f = 0; f < truth.frameCount(); ++f) {
    if (opt.excludeQueryFrame && f == opt.queryFrame) continue;
    for (int j = 0; j < truth.jointCount(); ++j) {
      bool tv = truth.visible[f][j], pv = pred.visible[f][j];
      double dx = (pred.positions[f](j, 0) - truth.positions[f](j, 0)) * sx;
      double dy = (pred.positions[f](j, 1) - truth.positions[f](j, 1)) * sy;
      double d = std::sqrt(dx * dx + dy * dy);
      ++evaluated;
      visible += tv;
      occCorrect += tv == pv;
      for (std::size_t t = 0; t < nt; ++t) {
        bool in = d < opt.thresholds[t];
        auto& c = counts[t];
        if (tv && in) ++c[0];
        if (tv && pv && in) ++c[1];
        if (pv && (!tv || !in)) ++c[2];
        if (tv && (!pv || !in)) ++c[3];
      }
    }
  }
  TapVidMetrics m;
  m.pointsEvaluated = static_cast<int>(evaluated);
  m.pointsVisible = static_cast<int>(visible);
  m.occlusionAccuracy = evaluated == 0 ? 1.0 : static_cast<double>(occCorrect) / evaluated;
  for (std::size_t t = 0; t < nt; ++t) {
    const auto& c = counts[t];
    double acc = visible == 0 ? 1.0 : static_cast<double>(c[0]) / visible;
    long long den = c[1] + c[2] + c[3];
    double jac = den == 0 ? 1.0 : static_cast<double>(c[1]) / den;
    m.accuracyPerThreshold.push_back(acc);
    m.jaccardPerThreshold.push_back(jac);
    m.positionAccuracy += acc / nt;
    m.averageJaccard += jac / nt;
  }
  return m;
}

JointError jointErrorPercent(const Eigen::MatrixX2d& truth, const Eigen::MatrixX2d& pred, double ref) {
  if (truth.rows() != pred.rows()) throw std::invalid_argument("joint sets differ in size");
  if (!(ref > 0)) throw std::invalid_argument("reference length must be positive");
  JointError e;
  if (truth.rows() == 0) return e;
  for (int j = 0; j < truth.rows(); ++j) {
    double d = (truth.row(j) - pred.row(j)).norm();
    e.meanPixels += d / truth.rows();
    e.maxPixels = std::max(e.maxPixels, d);
  }
  e.meanPercent = 100.0 * e.meanPixels / ref;
  e.maxPercent = 100.0 * e.maxPixels / ref;
  return e;
}

double maskBoxDiagonal(const cv::Mat& mask) {
  checkMask(mask, "mask");
  cv::Mat inside = mask > 127;
  std::vector<cv::Point> pts;
  cv::findNonZero(inside, pts);
  if (pts.empty()) return 0;
  cv::Rect r = cv::boundingRect(pts);
  return std::hypot(static_cast<double>(r.width), static_cast<double>(r.height));
}

JointError skeletonMappingError(const Eigen::MatrixX2d& truth, const Eigen::MatrixX2d& pred, const cv::Mat& mask) {
  double d = maskBoxDiagonal(mask);
  if (d <= 0) throw std::invalid_argument("mask is empty");
  return jointErrorPercent(truth, pred, d);
}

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
