#include "sketchanim/tracking/redetect.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sketchanim/tracking/forward_backward_lk.h"

namespace sketchanim::tracking {

namespace {

constexpr double kRangeDegrees = 60;
/// The coarse scale: the character's longer side about this many coarse pixels.
constexpr double kCoarseSide = 40;
/// Pyramid levels of the re-match from the placement.
constexpr int kRematchLevels = 2;

/// The coarse search: the rotation and the centre (work pixels) where frame
/// 0's points region matches `gray` best; false when nothing was matched.
struct Placement {
  double angle = 0;
  cv::Point2d centre;
};
bool bestPlacement(const cv::Mat& gray0, const cv::Mat& gray, const TrackPoints& pts, const PointBox& box,
                   double f, double stepDegrees, Placement& best) {
  const Vec2 c0(0.5 * (box.x0 + box.x1), 0.5 * (box.y0 + box.y1));
  // Square template canvas (coarse pixels) holding the character at any rotation.
  const double half = 0.5 * std::hypot(box.width(), box.height()) + 2 * pts.spacing;
  const int ts = std::max(8, int(std::ceil(2 * half / f)));
  cv::Mat search;
  cv::resize(gray, search, cv::Size(std::max(1, int(std::lround(gray.cols / f))), std::max(1, int(std::lround(gray.rows / f)))),
             0, 0, cv::INTER_AREA);
  if (search.cols <= ts || search.rows <= ts) return false;
  cv::Mat sf;
  search.convertTo(sf, CV_32F);
  double bestCost = 1e300;
  const double range = kRangeDegrees * M_PI / 180, stepA = stepDegrees * M_PI / 180;
  for (double ang = -range; ang <= range + 1e-9; ang += stepA) {
    // The coarse template: q = R (p - c0) / f + (ts/2, ts/2).
    const double cs = std::cos(ang) / f, sn = std::sin(ang) / f;
    cv::Mat aff = (cv::Mat_<double>(2, 3) << cs, -sn, 0.5 * ts - (cs * c0.x() - sn * c0.y()), sn, cs,
                   0.5 * ts - (sn * c0.x() + cs * c0.y()));
    cv::Mat tmpl, tf;
    cv::warpAffine(gray0, tmpl, aff, cv::Size(ts, ts), cv::INTER_AREA, cv::BORDER_CONSTANT);
    tmpl.convertTo(tf, CV_32F);
    cv::Mat mask(ts, ts, CV_8UC1, cv::Scalar(0));
    const int rad = std::max(1, int(std::lround(0.75 * pts.spacing / f)));
    for (const auto& p : pts.p0) {
      const double qx = cs * (p.x - c0.x()) - sn * (p.y - c0.y()) + 0.5 * ts,
                   qy = sn * (p.x - c0.x()) + cs * (p.y - c0.y()) + 0.5 * ts;
      cv::circle(mask, cv::Point(int(qx), int(qy)), rad, 255, cv::FILLED);
    }
    const double area = cv::countNonZero(mask);
    if (area < 8) continue;
    cv::Mat res;
    cv::matchTemplate(sf, tf, res, cv::TM_SQDIFF, mask);
    double mn;
    cv::Point loc;
    cv::minMaxLoc(res, &mn, nullptr, &loc, nullptr);
    const double cost = mn / area;
    if (cost < bestCost) bestCost = cost, best.angle = ang, best.centre = cv::Point2d((loc.x + 0.5 * ts) * f, (loc.y + 0.5 * ts) * f);
  }
  return bestCost < 1e300;
}

}  // namespace

std::optional<Redetection> findCharacter(const cv::Mat& gray0, const cv::Mat& gray, const TrackPoints& pts,
                                         double stepDegrees, float fbThreshold) {
  if (pts.size() < 20) return std::nullopt;
  const PointBox box = boxOf(pts.p0);
  const double side = std::max(box.width(), box.height());
  if (side < 8) return std::nullopt;
  const double f = std::max(1.0, side / kCoarseSide);
  Placement best;
  if (!bestPlacement(gray0, gray, pts, box, f, stepDegrees, best)) return std::nullopt;
  const Vec2 c0(0.5 * (box.x0 + box.x1), 0.5 * (box.y0 + box.y1));
  Redetection r;
  r.R = rotation(best.angle);
  r.t = Vec2(best.centre.x, best.centre.y) - r.R * c0;
  // Every point re-matched by LK from frame 0 warped by the placement.
  cv::Mat aff = (cv::Mat_<double>(2, 3) << r.R(0, 0), r.R(0, 1), r.t.x(), r.R(1, 0), r.R(1, 1), r.t.y());
  cv::Mat warped;
  cv::warpAffine(gray0, warped, aff, gray.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  std::vector<cv::Point2f> from(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Vec2 q = r.R * Vec2(pts.p0[i].x, pts.p0[i].y) + r.t;
    from[i] = cv::Point2f(float(q.x()), float(q.y()));
  }
  const FbLkMatch m = forwardBackwardLk(warped, gray, from, from, kRematchLevels);
  r.matched.assign(pts.size(), 0);
  const float lim = float(2 * f + 4);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!m.accepted(i, fbThreshold, lim)) continue;
    if (std::abs(sampleGray(gray, m.to[i].x, m.to[i].y) - pts.ref0[i]) >= kAgreeGrey) continue;
    r.matched[i] = 1;
    ++r.matches;
  }
  r.at.resize(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) r.at[i] = r.matched[i] ? m.to[i] : from[i];
  return r;
}

}  // namespace sketchanim::tracking
