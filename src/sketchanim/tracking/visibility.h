// Per-joint visibility, from what is on top at each joint now: live points
// (points under an occluder fail the flow's checks and are lost) near the
// joint that show another part hide it. Which part a point shows comes from
// frame 0's colour regions: a limb drawn over its parent owns its pixels.
//
// Coordinates: work pixels, x right, y down.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

#include "sketchanim/tracking/point_set.h"
#include "sketchanim/tracking/track_options.h"
#include "sketchanim/tracking/track_state.h"

namespace sketchanim::tracking {

/// Sets pts.visBone, the bone whose part each point shows: frame0Bgr (CV_8UC3,
/// work size) cut into regions at colour edges (Canny, closed by a 3x3
/// dilation) inside `mask` (CV_8UC1 work size, or empty); a region's main
/// bone is the bone with the most length inside it. A point whose bone has
/// much less length in its region than the main bone shows the main bone's
/// part, unless the main bone is an ancestor or (opt.regionSiblingLongestOnly:
/// the longest) sibling of its bone, another bone competes for the region,
/// its bone lies mostly in the region (opt.regionWholeBoneRatio), or it lies
/// far from the main bone (opt.regionMaxReach).
void assignPointsToRegions(const cv::Mat& frame0Bgr, const cv::Mat& mask, const TrackSkeleton& sk,
                           const TrackOptions::Visibility& opt, TrackPoints& pts);

/// Sets joints.vis from what covers each joint: hidden when points of other
/// parts within half its neighbourhood radius outweigh its own (x2), or when
/// none is left there and its live fraction (frac, per joint) fell below
/// kMinLiveFraction, unless (opt.lostAppearanceCheck) its frame-0 points,
/// placed by the pose, keep their grey values in `gray`.
void decideVisibility(const cv::Mat& gray, const TrackSkeleton& sk, const TrackPoints& pts,
                      const std::vector<double>& frac, const TrackOptions::Visibility& opt, JointState& joints);

}  // namespace sketchanim::tracking
