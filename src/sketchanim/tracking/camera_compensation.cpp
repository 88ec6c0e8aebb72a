#include "sketchanim/tracking/camera_compensation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sketchanim/tracking/forward_backward_lk.h"

namespace sketchanim::tracking {

namespace {

/// Background corners lie farther than this fraction of the character's size
/// (plus kMarginPixels) from its points, now and in frame 0.
constexpr double kMarginFraction = 0.08, kMarginPixels = 4;
/// Corners spanning less than this fraction of the image's width or height
/// do not tell the camera's motion from a moving object's.
constexpr double kMinSpread = 0.3;
/// The character mask's cell (work pixels).
constexpr int kMaskCell = 4;
/// Frame 0's corners within this many pixels of the image's edge are out of view.
constexpr float kEdge = 4.f;
/// The previous frame's corners are tracked without a prediction: LK at
/// least this large.
constexpr int kChainedLkWindow = 21, kChainedLkLevels = 4;

Similarity2 compose(const Similarity2& a, const Similarity2& b) {  // a after b
  Similarity2 r;
  r.leftCols<2>() = a.leftCols<2>() * b.leftCols<2>();
  r.col(2) = a.leftCols<2>() * b.col(2) + a.col(2);
  return r;
}

Similarity2 invert(const Similarity2& a) {
  Similarity2 r;
  const Mat2 Mi = a.leftCols<2>().inverse();
  r.leftCols<2>() = Mi;
  r.col(2) = -Mi * a.col(2);
  return r;
}

bool isIdentity(const Similarity2& a) { return a == identitySimilarity(); }

/// The farthest a similarity moves a corner of a w x h image.
double cornerMotion(const Similarity2& S, cv::Size size) {
  double worst = 0;
  for (Vec2 c : {Vec2(0, 0), Vec2(size.width, 0), Vec2(0, size.height), Vec2(size.width, size.height)})
    worst = std::max(worst, (applySimilarity(S, c) - c).norm());
  return worst;
}

}  // namespace

CameraCompensation::CameraCompensation(const cv::Mat& gray0, const std::vector<cv::Mat>& pyr0, const cv::Mat& mask,
                                       const CharacterPose& character, const CameraMotionOptions& estimate)
    : estimate_(estimate), gray0_(gray0), pyr0_(pyr0), workSize_(gray0.size()), prevRaw_(gray0) {
  const PointBox box = boxOf(character.pts.p0);
  margin_ = kMarginFraction * std::max(box.width(), box.height()) + kMarginPixels;
  cv::Mat near = characterMask(identitySimilarity(), character), allowed;
  cv::resize(near, allowed, workSize_, 0, 0, cv::INTER_NEAREST);
  if (!mask.empty()) {
    cv::Mat grown;
    const int r = int(std::ceil(margin_));
    cv::dilate(mask > 127, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
    allowed |= grown;
  }
  allowed = allowed == 0;
  corners0_ = backgroundCorners(gray0_, allowed, estimate_);
  on_ = int(corners0_.size()) >= estimate_.minCorners && spread(corners0_);
}

bool CameraCompensation::spread(const std::vector<cv::Point2f>& pts) const {
  if (pts.empty()) return false;
  const PointBox box = boxOf(pts);
  return box.width() >= kMinSpread * workSize_.width && box.height() >= kMinSpread * workSize_.height;
}

/// Where the character is, mapped by S, grown by the margin, on a grid of
/// kMaskCell work pixels (255 inside).
cv::Mat CameraCompensation::characterMask(const Similarity2& S, const CharacterPose& c) const {
  const int f = kMaskCell;
  cv::Mat m = cv::Mat::zeros((workSize_.height + f - 1) / f, (workSize_.width + f - 1) / f, CV_8UC1);
  const int r = std::max(1, int(std::ceil(margin_ / f)));
  // The cells holding points, grown by a disc of radius r (one dilation: the
  // union of the discs about each point's cell).
  cv::Mat seeds = cv::Mat::zeros(m.size(), CV_8UC1);
  for (std::size_t i = 0; i < c.pts.size(); ++i) {
    const Vec2 q = c.pts.alive[i] ? Vec2(c.pts.cur[i].x, c.pts.cur[i].y) : predictPoint(c.pts, int(i), c.sk, c.joints);
    if (!q.allFinite()) continue;
    const Vec2 cell = applySimilarity(S, q) / f;
    const int cx = int(std::floor(cell.x())), cy = int(std::floor(cell.y()));
    if (cx >= 0 && cy >= 0 && cx < m.cols && cy < m.rows) seeds.at<unsigned char>(cy, cx) = 255;
  }
  cv::Mat disc = cv::Mat::zeros(2 * r + 1, 2 * r + 1, CV_8UC1);
  cv::circle(disc, cv::Point(r, r), r, 1, cv::FILLED);
  cv::dilate(seeds, m, disc);
  // The bones too (the points lie near the joints only).
  for (int k = 0; k < c.sk.boneCount(); ++k) {
    const Vec2 a = applySimilarity(S, c.joints.pos[c.sk.boneStart(k)]) / f;
    const Vec2 e = applySimilarity(S, c.joints.pos[c.sk.boneEnd(k)]) / f;
    if (!a.allFinite() || !e.allFinite()) continue;
    cv::line(m, cv::Point(int(std::floor(a.x())), int(std::floor(a.y()))),
             cv::Point(int(std::floor(e.x())), int(std::floor(e.y()))), 255, 2 * r + 1);
  }
  return m;
}

cv::Mat CameraCompensation::warp(const cv::Mat& raw, const Similarity2& S) const {
  if (isIdentity(S)) return raw;
  cv::Mat out;
  cv::warpAffine(raw, out, similarityToCv(S), workSize_, cv::INTER_CUBIC | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  return out;
}

/// Frame 0's corners in view (by the prediction P) and away from the
/// character (`near`), tracked into the frame warped back by P.
CameraCompensation::Anchored CameraCompensation::anchored(const cv::Mat& raw, const Similarity2& P,
                                                          const cv::Mat& near) const {
  Anchored a;
  a.prediction = P;
  std::vector<cv::Point2f> use;
  for (const auto& p : corners0_) {
    const Vec2 q = applySimilarity(P, Vec2(p.x, p.y));
    if (q.x() < kEdge || q.y() < kEdge || q.x() > workSize_.width - kEdge || q.y() > workSize_.height - kEdge) continue;
    const int cx = std::clamp(int(q.x()) / kMaskCell, 0, near.cols - 1), cy = std::clamp(int(q.y()) / kMaskCell, 0, near.rows - 1);
    if (near.at<unsigned char>(cy, cx)) continue;
    use.push_back(p);
  }
  a.warped = warp(raw, P);
  if (!spread(use)) return a;
  // The residual to the prediction is kept however small (a still residual
  // left out accumulates through the prediction); stillness is decided on
  // the camera itself.
  CameraMotionOptions co = estimate_;
  co.minMotion = 0;
  // The tracker's pyramids serve the estimate when its LK fits in them.
  if (co.lkWindow > kLkWindow || co.lkLevels > kLkLevels) {
    a.result = estimateCameraMotion(gray0_, use, a.warped, co);
    return a;
  }
  // Derivatives only when the frame may be the one tracked (a still camera:
  // the frame itself).
  buildLkPyramid(a.warped, a.pyramid, isIdentity(P));
  a.result = estimateCameraMotion(pyr0_, use, a.pyramid, co);
  return a;
}

/// The previous frame's corners away from the character tracked into this one.
CameraMotionResult CameraCompensation::chained(const cv::Mat& raw, const cv::Mat& near) const {
  cv::Mat away = near == 0, allowed;
  cv::resize(away, allowed, workSize_, 0, 0, cv::INTER_NEAREST);
  const std::vector<cv::Point2f> corners = backgroundCorners(prevRaw_, allowed, estimate_);
  if (!spread(corners)) return CameraMotionResult{};
  CameraMotionOptions co = estimate_;
  co.minMotion = 0;
  co.lkWindow = std::max(co.lkWindow, kChainedLkWindow);
  co.lkLevels = std::max(co.lkLevels, kChainedLkLevels);
  return estimateCameraMotion(prevRaw_, corners, raw, co);
}

WorkFrame CameraCompensation::compensate(const cv::Mat& raw, const CharacterPose& character) {
  if (!on_) return {raw, {}};
  const Similarity2 extrapolated = compose(compose(cam_, invert(camPrev_)), cam_);  // constant velocity
  const cv::Mat near = characterMask(cam_, character);  // the character in the previous frame's image
  Anchored a = anchored(raw, extrapolated, near);
  if (a.result.status == CameraMotionStatus::Unreliable && !(extrapolated == cam_)) {
    // A jerk: the previous frame's camera instead of the extrapolation.
    Anchored b = anchored(raw, cam_, near);
    if (b.result.status != CameraMotionStatus::Unreliable) a = std::move(b);
  }
  Similarity2 next = cam_;
  bool found = a.result.status != CameraMotionStatus::Unreliable;
  if (a.result.status == CameraMotionStatus::Moved) {
    next = compose(a.prediction, a.result.similarity);
  } else if (a.result.status == CameraMotionStatus::Still) {
    next = a.prediction;
  } else {
    // Frame 0's background out of view (or hidden): the previous frame's corners, chained.
    const CameraMotionResult r = chained(raw, near);
    found = r.status != CameraMotionStatus::Unreliable;
    if (r.status == CameraMotionStatus::Moved) next = compose(r.similarity, cam_);
  }
  if (cornerMotion(next, workSize_) < estimate_.minMotion) next = identitySimilarity();
  status_ = isIdentity(next) ? CameraMotionStatus::Still
                             : (found ? CameraMotionStatus::Moved : CameraMotionStatus::Unreliable);
  camPrev_ = cam_;
  cam_ = next;
  prevRaw_ = raw;
  // The frame warped back by the camera: the warp (and pyramid) already made
  // for the prediction when the camera is the prediction.
  WorkFrame out;
  if (isIdentity(cam_)) {
    out.gray = raw;
    if (isIdentity(a.prediction)) out.pyramid.swap(a.pyramid);
  } else if (cam_ == a.prediction) {
    out.gray = a.warped;
    out.pyramid.swap(a.pyramid);
  } else {
    out.gray = warp(raw, cam_);
  }
  return out;
}

}  // namespace sketchanim::tracking
