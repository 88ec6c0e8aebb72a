// Forward-backward pyramidal Lucas-Kanade: the point matcher of the tracker
// (the flow of the fast preset, the re-match against frame 0, the re-detection).
//
// Pyramidal Lucas-Kanade (Bouguet 2001, "Pyramidal implementation of the
// affine Lucas Kanade feature tracker", OpenCV's calcOpticalFlowPyrLK) tracks
// each point forward; tracking the result back and measuring how far it lands
// from the start is the forward-backward error (Kalal, Mikolajczyk, Matas
// 2010, "Forward-Backward Error: Automatic Detection of Tracking Failures"):
// a point that does not retrace its path was not followed.
//
// Coordinates: pixels of the images, origin at the top-left pixel corner,
// x right, y down.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

namespace sketchanim::tracking {

/// The window of every Lucas-Kanade match of the tracker (pixels, square).
inline constexpr int kLkWindow = 15;
/// Levels of the pyramids the tracker builds once per frame (level 0 is the
/// image) and shares between its matches.
inline constexpr int kLkLevels = 3;
/// A match whose windows differ by more than this (mean absolute grey
/// difference, OpenCV's LK error) matched something else.
inline constexpr float kMaxLkError = 14.f;

/// The LK pyramid of a CV_8UC1 image for a kLkWindow window on kLkLevels
/// levels (with the derivatives the matcher needs from the first image).
void buildLkPyramid(const cv::Mat& gray, std::vector<cv::Mat>& pyramid, bool derivatives = true);

struct FbLkMatch {
  std::vector<cv::Point2f> guess;  ///< where each point was expected in `next` (the forward start)
  std::vector<cv::Point2f> to;     ///< where the forward track ended, in `next`
  /// Distance from the start to the end of the backward track; +inf where
  /// either direction failed or `to` fell outside `next`.
  std::vector<float> fbError;
  std::vector<float> lkError;      ///< the forward match's LK error (see kMaxLkError)

  /// Whether match i is trusted: retraced within fbThreshold, no farther than
  /// maxMove from its guess, with windows that look alike.
  bool accepted(std::size_t i, float fbThreshold, float maxMove) const;
};

/// Matches `from` (pixels of `prev`) into `next`, each starting at its guess
/// (#from entries), with kLkWindow windows on maxLevel pyramid levels, and
/// back from there into `prev` starting at `from`. prev and next are CV_8UC1
/// images of one size, or pyramids of them from buildLkPyramid.
FbLkMatch forwardBackwardLk(cv::InputArray prev, cv::InputArray next, const std::vector<cv::Point2f>& from,
                            std::vector<cv::Point2f> guess, int maxLevel);

}  // namespace sketchanim::tracking
