#include "sketchanim/vision/camera_motion.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "sketchanim/core/option_check.h"

namespace sketchanim {

void CameraMotionOptions::check() const {
  const auto fail = [](const char* field, double v, const char* want) { throwBadOption("CameraMotionOptions", field, v, want); };
  if (maxCorners < 0) fail("maxCorners", maxCorners, ">= 0");
  if (!(minDistance >= 0 && std::isfinite(minDistance))) fail("minDistance", minDistance, "finite and >= 0");
  if (minCorners < 0) fail("minCorners", minCorners, ">= 0");
  if (!(inlierTolerance > 0 && std::isfinite(inlierTolerance))) fail("inlierTolerance", inlierTolerance, "finite and > 0");
  if (!(minInlierFraction >= 0 && minInlierFraction <= 1)) fail("minInlierFraction", minInlierFraction, "in [0, 1]");
  if (!(minMotion >= 0 && std::isfinite(minMotion))) fail("minMotion", minMotion, "finite and >= 0");
  if (lkWindow < 3) fail("lkWindow", lkWindow, "at least 3");
  if (lkLevels < 0 || lkLevels > 10) fail("lkLevels", lkLevels, "in 0..10");
}

std::vector<cv::Point2f> backgroundCorners(const cv::Mat& gray, const cv::Mat& allowed,
                                           const CameraMotionOptions& opt) {
  opt.check();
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
  opt.check();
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
      const Eigen::Vector2d q = applySimilarity(guess, Eigen::Vector2d(p.x, p.y));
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
    worst = std::max(worst, (applySimilarity(S, c) - c).norm());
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

}  // namespace sketchanim
