// Re-matching against frame 0: every point is looked for again by
// forward-backward Lucas-Kanade from frame 0, warped per bone by the bone's
// current rotation and scale (so turned limbs still match), starting at its
// current position (live points) or at its prediction from the bone's joints
// (lost points). Removes the flow's drift and re-acquires points after an
// occlusion.
//
// Coordinates: work pixels, x right, y down.
#pragma once
#include <opencv2/core.hpp>

#include "sketchanim/tracking/point_set.h"
#include "sketchanim/tracking/track_state.h"

namespace sketchanim::tracking {

/// A re-matched point is kept when it lands within this many work pixels of
/// where it was looked for (twice as far for a lost point).
inline constexpr double kRematchRadius = 3.0;

/// Re-matches the points of `pts` from gray0 (frame 0) into gray (both
/// CV_8UC1, work size) for the pose `joints`; matches within fbThreshold
/// (forward-backward, work pixels) move their point and bring it back alive.
void rematchPoints(const cv::Mat& gray0, const cv::Mat& gray, const TrackSkeleton& sk, const JointState& joints,
                   float fbThreshold, TrackPoints& pts);

}  // namespace sketchanim::tracking
