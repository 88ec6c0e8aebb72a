// Quality metrics for the benchmark: pure functions, no I/O.
// Coordinates are pixels, origin at the top-left corner, x right, y down.
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "sketchanim/core/tracks.h"
#include "sketchanim/rig/mesh_quality.h"

namespace sketchanim {

/// Intersection over union of two masks of the same size (CV_8UC1, > 127
/// means inside). Two empty masks give 1. Throws std::invalid_argument on a
/// size or type mismatch.
double maskIoU(const cv::Mat& a, const cv::Mat& b);

struct TapVidOptions {
  /// Positions are scaled to evalSize x evalSize first (x by evalSize/width,
  /// y by evalSize/height, width/height from the truth), as TAP-Vid does.
  int evalSize = 256;
  std::vector<double> thresholds = {1, 2, 4, 8, 16};  ///< pixels at evalSize; "within" is dist < thr
  /// TAP-Vid ("first" query mode) leaves the query frame out of every
  /// average; our query frame is frame 0 (where the tracks equal the input
  /// skeleton), so it is left out by default.
  bool excludeQueryFrame = true;
  int queryFrame = 0;
};

/// TAP-Vid metrics (Doersch et al. 2022). Over all evaluated (frame, joint)
/// pairs:
///  - positionAccuracy (<delta^x_avg): mean over thresholds of the fraction
///    of points visible in the truth whose predicted position is within the
///    threshold (visibility predictions ignored);
///  - occlusionAccuracy (OA): fraction of points whose predicted visibility
///    equals the truth;
///  - averageJaccard (AJ): mean over thresholds of TP / (TP + FP + FN) with
///    TP = truth visible, predicted visible and within the threshold;
///    FP = predicted visible and (truth hidden or not within);
///    FN = truth visible and (predicted hidden or not within).
/// A ratio with an empty denominator counts as 1 (nothing to get wrong).
struct TapVidMetrics {
  double positionAccuracy = 0;
  double occlusionAccuracy = 0;
  double averageJaccard = 0;
  std::vector<double> accuracyPerThreshold;  ///< one per threshold
  std::vector<double> jaccardPerThreshold;   ///< one per threshold
  int pointsEvaluated = 0;                   ///< (frame, joint) pairs used
  int pointsVisible = 0;                     ///< of which visible in the truth
};

/// Throws std::invalid_argument when the tracks differ in frame or joint
/// count, or the truth has no size.
TapVidMetrics tapVidMetrics(const Tracks& truth, const Tracks& predicted, const TapVidOptions& options = {});

/// Joint distances of a prediction against the truth (#J by 2 each), as a
/// percentage of a reference length (usually the diagonal of the bounding
/// box of the truth mask).
struct JointError {
  double meanPercent = 0;
  double maxPercent = 0;
  double meanPixels = 0;
  double maxPixels = 0;
};
JointError jointErrorPercent(const Eigen::MatrixX2d& truth, const Eigen::MatrixX2d& predicted, double referenceLength);
/// The same with the reference length = diagonal of the bounding box of the
/// mask's inside pixels (sqrt(w^2 + h^2), w and h counted in pixels).
/// Throws std::invalid_argument for an empty mask.
JointError skeletonMappingError(const Eigen::MatrixX2d& truth, const Eigen::MatrixX2d& predicted, const cv::Mat& mask);
/// Diagonal length of the bounding box of a mask's inside pixels (0 if empty).
double maskBoxDiagonal(const cv::Mat& mask);

}  // namespace sketchanim
