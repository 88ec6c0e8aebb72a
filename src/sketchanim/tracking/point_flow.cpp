#include "sketchanim/tracking/point_flow.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sketchanim/tracking/forward_backward_lk.h"

namespace sketchanim::tracking {

namespace {

/// Coarse shifts shorter than this (input pixels) are left to the flow (the
/// coarse estimate is noisier).
constexpr double kMinCoarseShift = 12;
/// The coarse shift is dropped when the flow with it explains fewer than this
/// fraction of the points the flow without it explains (and those are at
/// least half the live points).
constexpr double kShiftVerifyRatio = 0.9;
/// A dense-flow point explains the frame when its grey value is kept within this.
constexpr float kKeptGrey = 8.f;
/// The coarse scale: the character's longer side about this many coarse pixels.
constexpr double kCoarseSide = 40;
/// The coarse search reaches this fraction of the character's side about the previous shift.
constexpr double kCoarseReach = 0.45;

/// Bilinear sample of a CV_32FC2 field, clamped at the border.
cv::Vec2f sampleFlow(const cv::Mat& flow, float x, float y) {
  x = std::clamp(x, 0.f, static_cast<float>(flow.cols - 1));
  y = std::clamp(y, 0.f, static_cast<float>(flow.rows - 1));
  int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  int x1 = std::min(x0 + 1, flow.cols - 1), y1 = std::min(y0 + 1, flow.rows - 1);
  float fx = x - x0, fy = y - y0;
  const cv::Vec2f a = flow.at<cv::Vec2f>(y0, x0), b = flow.at<cv::Vec2f>(y0, x1);
  const cv::Vec2f c = flow.at<cv::Vec2f>(y1, x0), d = flow.at<cv::Vec2f>(y1, x1);
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
}

/// Sub-pixel offset of a minimum from its two neighbours (parabola).
float parabolaMinimum(float l, float m, float r) {
  const float den = l - 2 * m + r;
  return den > 1e-6f ? std::clamp(0.5f * (l - r) / den, -0.5f, 0.5f) : 0.f;
}

}  // namespace

PointFlow::PointFlow(const TrackOptions& opt, double scale, WorkFrame frame0)
    : mode_(opt.mode),
      fbThreshold_(float(opt.flow.fbThreshold)),
      coarseShift_(opt.search.coarseShift),
      verifyShift_(opt.search.coarseShiftVerify),
      scale_(scale),
      prev_(std::move(frame0)) {
  if (mode_ == TrackerMode::Best) dis_ = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
}

/// The region of the character (its live points and joints, with a margin),
/// where the dense flow is computed.
cv::Rect PointFlow::denseRegion(const TrackPoints& pts, const JointState& joints) const {
  const cv::Size size = prev_.gray.size();
  PointBox box;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (pts.alive[i]) box.add(pts.cur[i]);
  for (const Vec2& p : joints.pos) box.add(float(p.x()), float(p.y()));
  const float m = std::max(32.f, 0.25f * std::max(box.width(), box.height()));
  const int ix0 = std::max(0, int(box.x0 - m)), iy0 = std::max(0, int(box.y0 - m));
  const int ix1 = std::min(size.width, int(box.x1 + m) + 1), iy1 = std::min(size.height, int(box.y1 + m) + 1);
  if (ix1 - ix0 < 32 || iy1 - iy0 < 32) return cv::Rect(0, 0, size.width, size.height);
  return cv::Rect(ix0, iy0, ix1 - ix0, iy1 - iy0);
}

/// Translation of the points `ids` from the previous frame to `gray` (work
/// pixels), by masked template matching at a coarse scale about the previous shift.
Vec2 PointFlow::coarseShift(const cv::Mat& gray, const TrackPoints& pts, const std::vector<int>& ids) {
  PointBox box;
  for (int i : ids) box.add(pts.cur[i]);
  if (ids.size() < 20 || box.width() < 8 || box.height() < 8) return Vec2::Zero();
  const double side = std::max(box.width(), box.height());
  const double f = std::max(1.0, side / kCoarseSide);  // coarse pixel size
  const int pad = 2;
  cv::Rect tr(int(std::floor(box.x0)) - pad, int(std::floor(box.y0)) - pad, int(std::ceil(box.width())) + 2 * pad + 1,
              int(std::ceil(box.height())) + 2 * pad + 1);
  tr &= cv::Rect(0, 0, gray.cols, gray.rows);
  if (tr.width < 8 || tr.height < 8) return Vec2::Zero();
  const Vec2 c0 = lastShift_;
  const int range = int(std::ceil(kCoarseReach * side));
  const cv::Size ts(std::max(4, int(std::lround(tr.width / f))), std::max(4, int(std::lround(tr.height / f))));
  cv::Mat tmpl;
  cv::resize(prev_.gray(tr), tmpl, ts, 0, 0, cv::INTER_AREA);
  cv::Mat mask(ts, CV_8UC1, cv::Scalar(0));
  const int rad = std::max(1, int(std::lround(1.5 * pts.spacing / f)));
  for (int i : ids)
    cv::circle(mask, cv::Point(int((pts.cur[i].x - tr.x) / f), int((pts.cur[i].y - tr.y) / f)), rad, 255, cv::FILLED);
  const cv::Rect sr(tr.x + int(std::lround(c0.x())) - range, tr.y + int(std::lround(c0.y())) - range,
                    tr.width + 2 * range, tr.height + 2 * range);
  const cv::Size ss(int(std::lround(sr.width / f)), int(std::lround(sr.height / f)));
  if (ss.width <= ts.width || ss.height <= ts.height) return Vec2::Zero();
  cv::Mat big, search;
  cv::getRectSubPix(gray, sr.size(), cv::Point2f(sr.x + 0.5f * (sr.width - 1), sr.y + 0.5f * (sr.height - 1)), big);
  cv::resize(big, search, ss, 0, 0, cv::INTER_AREA);
  cv::Mat tf, sf, res;
  tmpl.convertTo(tf, CV_32F);
  search.convertTo(sf, CV_32F);
  cv::matchTemplate(sf, tf, res, cv::TM_SQDIFF, mask);
  double mn;
  cv::Point loc;
  cv::minMaxLoc(res, &mn, nullptr, &loc, nullptr);
  double dx = loc.x, dy = loc.y;
  if (loc.x > 0 && loc.x < res.cols - 1)
    dx += parabolaMinimum(res.at<float>(loc.y, loc.x - 1), res.at<float>(loc.y, loc.x), res.at<float>(loc.y, loc.x + 1));
  if (loc.y > 0 && loc.y < res.rows - 1)
    dy += parabolaMinimum(res.at<float>(loc.y - 1, loc.x), res.at<float>(loc.y, loc.x), res.at<float>(loc.y + 1, loc.x));
  // The template's origin in the search image is the shift + range (coarse pixels).
  const double fx = double(sr.width) / ss.width, fy = double(sr.height) / ss.height;
  const Vec2 d(dx * fx - range + c0.x(), dy * fy - range + c0.y());
  if (!d.allFinite()) return Vec2::Zero();
  lastShift_ = d;
  return d;
}

/// DIS flow forward and backward between prevRegion (the previous frame's
/// region) and gray's region shifted by `shift`: each point's end where its
/// forward-backward error beats err[k]. Returns the points that pass the
/// check and keep their grey value.
int PointFlow::denseFlow(const cv::Mat& prevRegion, const cv::Mat& gray, cv::Rect region, const TrackPoints& pts,
                         const std::vector<int>& ids, cv::Point2f shift, std::vector<cv::Point2f>& to,
                         std::vector<float>& err) {
  const float ox = float(region.x), oy = float(region.y);
  cv::Mat c, fwd, bwd;
  cv::getRectSubPix(gray, region.size(),
                    cv::Point2f(region.x + shift.x + 0.5f * (region.width - 1), region.y + shift.y + 0.5f * (region.height - 1)),
                    c);
  dis_->calc(prevRegion, c, fwd);
  dis_->calc(c, prevRegion, bwd);
  int n = 0;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const int i = ids[k];
    const float x = pts.cur[i].x - ox, y = pts.cur[i].y - oy;
    const cv::Vec2f f = sampleFlow(fwd, x, y);
    const float qx = x + f[0], qy = y + f[1];
    const cv::Vec2f g = sampleFlow(bwd, qx, qy);
    const float e = std::hypot(qx + g[0] - x, qy + g[1] - y);
    const bool inside = qx >= 0 && qy >= 0 && qx < region.width && qy < region.height;
    if (inside && e < err[k]) {
      err[k] = e;
      to[k] = cv::Point2f(qx + ox, qy + oy) + shift;
    }
    if (inside && e <= fbThreshold_ &&
        std::abs(sampleGray(gray, to[k].x, to[k].y) - sampleGray(prev_.gray, pts.cur[i].x, pts.cur[i].y)) < kKeptGrey)
      ++n;
  }
  return n;
}

void PointFlow::move(const WorkFrame& frame, TrackPoints& pts, const JointState& joints) {
  std::vector<int> ids;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (pts.alive[i]) ids.push_back(int(i));
  if (ids.empty()) return;
  std::vector<cv::Point2f> from;
  for (int i : ids) from.push_back(pts.cur[i]);
  cv::Point2f shift(0.f, 0.f);
  if (coarseShift_) {
    const Vec2 d = coarseShift(frame.gray, pts, ids);
    if (d.norm() >= kMinCoarseShift * scale_) shift = cv::Point2f(float(std::round(d.x())), float(std::round(d.y())));
  }
  std::vector<cv::Point2f> to = from;
  for (auto& z : to) z += shift;
  std::vector<float> err;
  if (mode_ == TrackerMode::Fast) {
    FbLkMatch m = forwardBackwardLk(prev_.pyramid, frame.pyramid, from, to, kLkLevels);
    to.swap(m.to);
    err.swap(m.fbError);
  } else {
    const cv::Rect region = denseRegion(pts, joints);
    const cv::Mat prevRegion = prev_.gray(region).clone();
    err.assign(ids.size(), 1e30f);
    const int n1 = denseFlow(prevRegion, frame.gray, region, pts, ids, shift, to, err);
    if (verifyShift_ && (shift.x != 0.f || shift.y != 0.f)) {
      // The shift is kept unless the flow without it explains clearly more
      // points, and most of them (flat colours: the coarse match ties
      // anywhere; a character that left the region, e.g. a teleport, is
      // explained by neither, the shift is kept and the loss goes to the
      // re-detection).
      std::vector<cv::Point2f> to0 = from;
      std::vector<float> err0(ids.size(), 1e30f);
      const int n0 = denseFlow(prevRegion, frame.gray, region, pts, ids, cv::Point2f(0.f, 0.f), to0, err0);
      if (n1 < kShiftVerifyRatio * n0 && n0 >= 0.5 * double(ids.size())) {
        to.swap(to0);
        err.swap(err0);
        lastShift_ = Vec2::Zero();
      }
    }
  }
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const int i = ids[k];
    const float e = err[k];
    if (!(e <= fbThreshold_)) {
      pts.alive[i] = 0;
      continue;
    }
    pts.cur[i] = to[k];
    pts.quality[i] = 1.f / (1.f + (e / (0.5f * fbThreshold_)) * (e / (0.5f * fbThreshold_)));
  }
}

}  // namespace sketchanim::tracking
