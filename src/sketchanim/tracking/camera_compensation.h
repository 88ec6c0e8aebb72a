// Camera compensation (hand-held footage: pan, zoom, roll). The tracker
// works in frame 0's camera: every frame, the camera's similarity C_f (frame
// 0 -> frame f) is estimated from the background (camera_motion.h: a
// deterministic RANSAC similarity, Fischler & Bolles 1981, fitted to
// pyramidal LK tracks of corners): frame 0's corners away from the character,
// tracked into the frame warped back by the constant-velocity prediction
// (frame 0 re-anchors the chain while its background is in view: no drift);
// when too few of them are in view or agree, the previous frame's corners
// tracked into this one, chained. The frame is warped by C_f^-1 and tracked
// as under a still camera; the joints are mapped back by C_f. A still
// estimate is the identity and costs no warp; a flat background (too few
// corners in frame 0, or corners spanning too little of the image: a
// textured object over a flat background is not a camera) turns it off.
//
// Coordinates: work pixels, x right, y down.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

#include "sketchanim/tracking/point_set.h"
#include "sketchanim/tracking/track_options.h"
#include "sketchanim/tracking/track_state.h"

namespace sketchanim::tracking {

/// The character where the tracker has it: the points (live at their
/// positions, lost at their predictions) and the bones.
struct CharacterPose {
  const TrackSkeleton& sk;
  const TrackPoints& pts;
  const JointState& joints;
};

/// A frame in frame 0's camera: work grey and its LK pyramid (buildLkPyramid).
struct WorkFrame {
  cv::Mat gray;
  std::vector<cv::Mat> pyramid;
};

class CameraCompensation {
 public:
  /// Off: every frame as it is.
  CameraCompensation() = default;
  /// Frame 0 (gray0 and its pyramid, work size) with the character in it
  /// (mask: CV_8UC1 work size, or empty); on unless the background is flat.
  CameraCompensation(const cv::Mat& gray0, const std::vector<cv::Mat>& pyr0, const cv::Mat& mask,
                     const CharacterPose& character, const CameraMotionOptions& estimate);

  /// The next frame (work grey as it came) in frame 0's camera, with its
  /// pyramid when the estimate built it (else empty); updates the camera.
  WorkFrame compensate(const cv::Mat& raw, const CharacterPose& character);

  bool on() const { return on_; }
  /// Frame 0 -> the last frame, work pixels.
  const Similarity2& camera() const { return cam_; }
  CameraMotionStatus status() const { return status_; }

 private:
  cv::Mat characterMask(const Similarity2& S, const CharacterPose& character) const;
  bool spread(const std::vector<cv::Point2f>& pts) const;
  cv::Mat warp(const cv::Mat& raw, const Similarity2& S) const;
  /// An estimate from frame 0's corners under a prediction of the camera.
  struct Anchored {
    Similarity2 prediction;
    cv::Mat warped;                ///< the frame warped back by the prediction
    std::vector<cv::Mat> pyramid;  ///< its pyramid when the estimate built one
    CameraMotionResult result;
  };
  Anchored anchored(const cv::Mat& raw, const Similarity2& P, const cv::Mat& near) const;
  CameraMotionResult chained(const cv::Mat& raw, const cv::Mat& near) const;

  bool on_ = false;
  CameraMotionOptions estimate_;
  cv::Mat gray0_;
  std::vector<cv::Mat> pyr0_;
  cv::Size workSize_;
  Similarity2 cam_ = identitySimilarity(), camPrev_ = identitySimilarity();
  CameraMotionStatus status_ = CameraMotionStatus::Still;
  std::vector<cv::Point2f> corners0_;  ///< frame 0's background corners
  cv::Mat prevRaw_;                    ///< the previous frame as it came
  double margin_ = 8;                  ///< the character's margin (work pixels)
};

}  // namespace sketchanim::tracking
