// Moving the live points from the previous frame to this one. Fast:
// forward-backward pyramidal Lucas-Kanade on the points. Best: DIS dense
// optical flow (Kroeger, Timofte, Dai, Van Gool 2016, "Fast Optical Flow
// using Dense Inverse Search"), forward and backward over the character's
// region, after a coarse masked template match of the whole character's
// shift (motions too fast for the flow), kept only when the flow does not
// explain clearly more points without it. A point failing the
// forward-backward check is lost.
//
// Coordinates: work pixels, x right, y down.
#pragma once
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>
#include <vector>

#include "sketchanim/tracking/camera_compensation.h"
#include "sketchanim/tracking/point_set.h"
#include "sketchanim/tracking/track_options.h"
#include "sketchanim/tracking/track_state.h"

namespace sketchanim::tracking {

class PointFlow {
 public:
  /// frame0: frame 0 in work pixels; scale: work pixels per input pixel.
  PointFlow(const TrackOptions& opt, double scale, WorkFrame frame0);

  /// Moves pts' live points from the previous frame into `frame` (the pose
  /// `joints` bounds the dense flow's region). Fast needs frame's pyramid.
  void move(const WorkFrame& frame, TrackPoints& pts, const JointState& joints);
  /// `frame` is the previous frame from now on.
  void setPrevious(WorkFrame frame) { prev_ = std::move(frame); }

  /// The character was placed anew (re-detection): no velocity to predict from.
  void forgetShift() { lastShift_ = Vec2::Zero(); }

 private:
  Vec2 coarseShift(const cv::Mat& gray, const TrackPoints& pts, const std::vector<int>& ids);
  cv::Rect denseRegion(const TrackPoints& pts, const JointState& joints) const;
  int denseFlow(const cv::Mat& prevRegion, const cv::Mat& gray, cv::Rect region, const TrackPoints& pts,
                const std::vector<int>& ids, cv::Point2f shift, std::vector<cv::Point2f>& to, std::vector<float>& err);

  TrackerMode mode_;
  float fbThreshold_;
  bool coarseShift_, verifyShift_;
  double scale_;
  Vec2 lastShift_ = Vec2::Zero();  ///< the previous coarse shift (velocity prior)
  WorkFrame prev_;
  cv::Ptr<cv::DISOpticalFlow> dis_;
};

}  // namespace sketchanim::tracking
