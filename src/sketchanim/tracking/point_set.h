// The points the tracker follows: a grid of points on the character in
// frame 0, each belonging to its nearest bone, and per joint the weighted
// neighbourhood of points that places it.
//
// Coordinates: work pixels, origin at the top-left pixel corner, x right,
// y down; points are (x, y).
#pragma once
#include <algorithm>
#include <opencv2/core.hpp>
#include <vector>

#include "sketchanim/tracking/track_options.h"
#include "sketchanim/tracking/track_state.h"

namespace sketchanim::tracking {

/// The points that place one joint: indices into the point set, each with a
/// weight (a Gaussian of its frame-0 distance to the joint x its texture).
struct Neighbourhood {
  std::vector<int> idx;
  std::vector<double> w;
  double total = 0;  ///< sum of w
};

/// #P points, one entry each per vector.
struct TrackPoints {
  std::vector<cv::Point2f> p0;       ///< frame-0 positions
  std::vector<cv::Point2f> cur;      ///< current positions (meaningful while alive)
  std::vector<unsigned char> alive;  ///< followed by the flow (1) or lost (0)
  std::vector<float> quality;        ///< flow reliability in (0, 1]
  std::vector<int> bone;             ///< nearest bone in frame 0
  std::vector<int> visBone;          ///< the bone whose part the point shows (visibility)
  std::vector<float> boneT;          ///< projection along the bone, 0 at its start joint, 1 at its end
  std::vector<float> texture;        ///< texture weight from frame 0, in [0.25, 1]
  std::vector<int> homeJoint;        ///< nearest joint whose neighbourhood holds the point (-1: none)
  std::vector<float> ref0;           ///< frame-0 grey value
  double spacing = 1;                ///< grid spacing of the sample
  std::vector<Neighbourhood> nbr;    ///< #J neighbourhoods
  std::vector<double> jointRadius;   ///< #J neighbourhood radii

  std::size_t size() const { return p0.size(); }
};

/// The points of frame 0 (gray0, CV_8UC1 work size): inside `mask` (CV_8UC1
/// work size, >127 inside) or, without one, within the band around the
/// bones; within a joint's radius of one of their bone's joints; subsampled
/// on a regular grid to about opt.maxPoints. All alive, at p0, visBone = bone.
/// scale: work pixels per input pixel (the options' lengths are input pixels).
TrackPoints samplePoints(const TrackSkeleton& sk, const cv::Mat& gray0, const cv::Mat& mask,
                         const TrackOptions::Points& opt, double scale);

/// Where point i is if it moves with its bone's joints: their affines blended
/// along the bone.
Vec2 predictPoint(const TrackPoints& pts, int i, const TrackSkeleton& sk, const JointState& js);

/// Grey value of a CV_8UC1 image at (x, y), bilinear, clamped at the border.
float sampleGray(const cv::Mat& gray, double x, double y);

/// Grey levels within which a point's grey value agrees with frame 0's.
inline constexpr float kAgreeGrey = 20.f;
/// Live points whose grey value in `gray` agrees with frame 0's.
int agreeingPoints(const TrackPoints& pts, const cv::Mat& gray);

/// Per bone, its points' indices in increasing order.
std::vector<std::vector<int>> pointsByBone(const TrackPoints& pts, int boneCount);

/// Bounding box of points, grown one point at a time.
struct PointBox {
  float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
  void add(float x, float y) { x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y); }
  void add(const cv::Point2f& p) { add(p.x, p.y); }
  float width() const { return x1 - x0; }
  float height() const { return y1 - y0; }
};
PointBox boxOf(const std::vector<cv::Point2f>& points);

}  // namespace sketchanim::tracking
