// The tracking loop: a SkeletonTracker run over a clip, frame 0 then every
// frame a callback hands over, into Tracks. The one loop the command line,
// the pipeline and trackFrames share.
#pragma once
#include <functional>
#include <opencv2/core.hpp>
#include <vector>

#include "sketchanim/core/skeleton.h"
#include "sketchanim/core/tracks.h"
#include "sketchanim/tracking/track.h"

namespace sketchanim {

/// Fills `frame` with the next CV_8UC3 BGR frame (the size of frame 0) and
/// returns true, or returns false at the end of the clip. May throw (a
/// frame of another size, a read error) to stop the loop.
using NextFrame = std::function<bool(cv::Mat& frame)>;
/// Called after frame `index` (1, 2, ..) was tracked, with its step
/// (progress, diagnostics, checks; may throw to stop the loop).
using OnTrackStep = std::function<void(int index, const TrackStep& step)>;

/// Tracks skeleton s from frame0Bgr (CV_8UC3; mask0 as SkeletonTracker takes
/// it) through the frames nextFrame gives. Returns Tracks with frame 0's size,
/// the given fps and the skeleton's joint names; frame 0 holds s's joints.
Tracks trackVideo(const Skeleton& s, const cv::Mat& frame0Bgr, const cv::Mat& mask0, double fps,
                  const NextFrame& nextFrame, const TrackOptions& options = {}, const OnTrackStep& onStep = {});

/// A clip held in memory (framesBgr[0] is frame 0; at least one frame).
Tracks trackFrames(const Skeleton& s, const std::vector<cv::Mat>& framesBgr, const cv::Mat& mask0, double fps,
                   const TrackOptions& options = {}, const OnTrackStep& onStep = {});

}  // namespace sketchanim
