// The camera's motion between two frames, from the background: a similarity
// (scale, rotation, translation) fitted by a deterministic RANSAC to
// pyramidal Lucas-Kanade tracks (Lucas & Kanade 1981; Bouguet 2000,
// "Pyramidal implementation of the Lucas Kanade feature tracker") of corners
// (Shi & Tomasi 1994, "Good features to track") that lie away from the
// character.
// Used by the frame segmentation (aligning sample frames before the median
// background) and available to the tracker.
//
// Coordinates: pixels, origin at the top-left pixel corner, x right, y down.
// Similarities as in geometry/similarity.h, mapping a point of the first
// frame to the second.
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "sketchanim/geometry/similarity.h"

namespace sketchanim {

struct CameraMotionOptions {
  /// Corners to track (cv::goodFeaturesToTrack): at most maxCorners, quality
  /// level 0.01, at least minDistance px apart (0: the image diagonal / 80,
  /// at least 4 px).
  int maxCorners = 300;
  double minDistance = 0;
  /// Fewer tracked corners, or fewer agreeing ones (inliers within
  /// inlierTolerance px), than minCorners: the estimate is unreliable (a flat
  /// background), and so is a fit that fewer than minInlierFraction of the
  /// tracked corners agree with.
  int minCorners = 12;
  double inlierTolerance = 1.5;
  double minInlierFraction = 0.5;
  /// A fit that moves no image corner, and no agreeing corner, by minMotion
  /// px is a still camera.
  double minMotion = 0.75;
  /// Pyramidal LK window and pyramid levels.
  int lkWindow = 21;
  int lkLevels = 4;

  /// Throws std::invalid_argument naming the first field out of range.
  void check() const;
};

enum class CameraMotionStatus { Still, Moved, Unreliable };

struct CameraMotionResult {
  CameraMotionStatus status = CameraMotionStatus::Unreliable;
  /// First frame to second; the identity unless status is Moved.
  Similarity2 similarity = Similarity2::Zero();
  int tracked = 0;  ///< corners LK followed into the second frame (inside it)
  int inliers = 0;  ///< of those, the ones agreeing with the fit
  /// Per corner (as given): 1 when tracked and agreeing with the fit; empty
  /// when no fit was made (too few corners tracked).
  std::vector<unsigned char> inlierFlags;
};

/// Corners of a grey CV_8UC1 image where `allowed` (CV_8UC1, same size, or
/// empty for everywhere) is non-zero. The estimates below and this throw
/// std::invalid_argument when opt.check() does.
std::vector<cv::Point2f> backgroundCorners(const cv::Mat& gray, const cv::Mat& allowed,
                                           const CameraMotionOptions& opt = {});

/// The motion of `corners0` (from backgroundCorners on gray0) into gray1
/// (both CV_8UC1, same size) as a similarity, with its status. `guess`: the
/// expected motion (e.g. predicted from earlier frames); LK starts each
/// corner at guess(corner) instead of at the corner, so a motion far beyond
/// LK's reach (a fast pan) is recovered. The result is the whole motion,
/// guess included, and stillness is judged on it (the identity guess is
/// the plain estimate).
CameraMotionResult estimateCameraMotion(const cv::Mat& gray0, const std::vector<cv::Point2f>& corners0,
                                        const cv::Mat& gray1, const CameraMotionOptions& opt = {},
                                        const Similarity2& guess = identitySimilarity());

/// The same on LK pyramids of the two frames as cv::buildOpticalFlowPyramid
/// builds them (a window of at least opt.lkWindow, at least opt.lkLevels
/// levels; pyr0 with derivatives, the default) — the result bit for bit as
/// from the images, without building them again (the tracker has them).
CameraMotionResult estimateCameraMotion(const std::vector<cv::Mat>& pyr0, const std::vector<cv::Point2f>& corners0,
                                        const std::vector<cv::Mat>& pyr1, const CameraMotionOptions& opt = {},
                                        const Similarity2& guess = identitySimilarity());

}  // namespace sketchanim
