// Stage 6: tracking the video skeleton through the video, with per-joint
// visibility. Classical and CPU-only: many points on the character around each
// bone are tracked with optical flow (forward-backward checked), re-matched
// against frame 0 (warped by each bone's rotation) to stop drift, and each
// joint is placed by a robust (Cauchy IRLS) local affine fit of the points
// around it ("track together"). Limbs that turn faster than the flow follows
// are found by an articulated search (each bone turned about its parent
// joint, scored by frame-0 appearance); fast whole-body motion by a coarse
// template match before the flow (Best).
// A joint whose neighbourhood points are lost (occluded) is carried with its
// parent by the skeleton until its points are re-acquired; a joint is hidden
// when the points seen at its position belong to other parts (or none are
// left). When tracking is lost (Best), the whole frame-0 character is
// searched for over the frame (with rotation) and tracking resumes there.
//
// A moving camera (pan, zoom, roll) is compensated: the tracker works in frame
// 0's camera, each frame warped back by the camera's similarity estimated
// from the background (see TrackOptions::Camera).
//
// Coordinates are pixels of the video frame: origin at the top-left pixel
// corner, x to the right, y down; points are (x, y).
//
// Memory is flat in the number of frames: the tracker keeps frame 0 and the
// previous frame only. Deterministic: same frames, same options, same output.
#pragma once
#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>

#include "sketchanim/core/skeleton.h"
#include "sketchanim/tracking/track_options.h"
#include "sketchanim/vision/camera_motion.h"

namespace sketchanim {

/// One frame's result.
struct TrackStep {
  Eigen::MatrixX2d positions;  ///< #J by 2 joint positions (x, y), input-frame pixels
  std::vector<bool> visible;   ///< #J flags
  int livePoints = 0;          ///< tracked points currently alive (diagnostic)
  int agreeingPoints = 0;      ///< live points agreeing with frame 0's grey values (diagnostic; Best)
  bool redetected = false;     ///< the whole-skeleton re-detection was adopted this frame (diagnostic)
  /// The camera's similarity from frame 0 to this frame (input-frame pixels;
  /// the identity with TrackOptions::camera off or a still camera).
  Similarity2 camera = identitySimilarity();
  /// How this frame's camera was found: Still (identity or unchanged), Moved,
  /// Unreliable (kept from the previous frame). Diagnostic.
  CameraMotionStatus cameraStatus = CameraMotionStatus::Still;
};

/// Stateful tracker, fed frame by frame. Frame 0 is given to the constructor
/// and its result is the skeleton's joints exactly, all visible.
class SkeletonTracker {
 public:
  /// s: the video skeleton on frame 0 (valid: skeletonProblem(s) empty).
  /// frame0Bgr: CV_8UC3 BGR frame 0. mask0: optional CV_8UC1 (>127 inside),
  /// same size as the frame, may be empty. Throws std::invalid_argument for an
  /// empty frame, a mask of another size, an invalid skeleton, or options
  /// that options.check() refuses.
  SkeletonTracker(const Skeleton& s, const cv::Mat& frame0Bgr, const cv::Mat& mask0,
                  const TrackOptions& options = {});
  ~SkeletonTracker();
  SkeletonTracker(const SkeletonTracker&) = delete;
  SkeletonTracker& operator=(const SkeletonTracker&) = delete;

  /// The result for frame 0 (the skeleton's joints, all visible).
  TrackStep first() const;
  /// Tracks the next frame (CV_8UC3 BGR, the size of frame 0).
  TrackStep step(const cv::Mat& frameBgr);
  /// Index of the frame the last step() returned (0 before any step).
  int frameIndex() const;
  /// Frame-0 positions of the sampled points, #P by 2 (diagnostic).
  Eigen::MatrixX2d samplePoints() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace sketchanim
