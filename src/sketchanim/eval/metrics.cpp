// Quality metrics (see metrics.h).
#include "sketchanim/eval/metrics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace sketchanim {

namespace {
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


}  // namespace sketchanim
