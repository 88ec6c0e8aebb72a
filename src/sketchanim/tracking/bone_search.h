// Articulated search: limbs that turn faster than the flow follows. Each
// limb bone, root outwards, is turned about its parent joint over a range of
// angles and scored by the grey values of its frame-0 points against this
// frame; a clearly better angle is adopted for the bone's whole subtree.
//
// Coordinates: work pixels, x right, y down.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

#include "sketchanim/tracking/point_set.h"
#include "sketchanim/tracking/track_state.h"

namespace sketchanim::tracking {

/// Searches the limbs of `joints` in `gray` (CV_8UC1, work size); frac: per
/// joint its live fraction (fitAndPlaceJoints). A turned subtree's points
/// that disagree with the new pose are lost (the re-match looks for them
/// about the new prediction).
void searchBones(const cv::Mat& gray, const TrackSkeleton& sk, const std::vector<double>& frac, TrackPoints& pts,
                 JointState& joints);

}  // namespace sketchanim::tracking
