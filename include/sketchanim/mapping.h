// Skeleton mapping (stages 4-5, paper section 3.1, Eq. 1) plus the initial
// pose matching (stage 8, Eq. 2): the video skeleton K_v drawn on the video's
// first frame becomes the sketch skeleton K_s with the same topology.
//  1. shape matching B_v -> B_s gives B~_s (shape_match.h);
//  2. each video joint (moved inside B_v first when it lies outside) gets its
//     mean value coordinates w.r.t. B_v (mvc.h), and p_s = sum_j w_j B~_s[j];
//  3. a mapped joint outside B_s is moved to the nearest boundary point and
//     then inward along the normal up to the medial ridge of the silhouette
//     (where the distance to B_s stops growing), so bones run through the
//     middle of the limb rather than along its edge;
//  4. pose matching (motion.h matchPose) from the root chosen on K_v
//     (skeleton.h chooseRoot; the sketch root is the same joint).
//
// Coordinates: pixels, origin at the top-left pixel corner, x right, y down,
// points (x, y). B_v is in the video frame's pixels, B_s and the results in
// the sketch's pixels. Polygons #P by 2 with positive shoelace area.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "sketchanim/mvc.h"
#include "sketchanim/shape_match.h"
#include "sketchanim/skeleton.h"

namespace sketchanim {

struct MappingOptions {
  ShapeMatchOptions match;
  /// Video joints outside B_v are moved this far (pixels) inside it.
  double videoInsideDepth = 0.5;
  /// Mapped joints outside B_s are moved at least this far (pixels) inside ...
  double sketchInsideDepth = 1.0;
  /// ... and on along the inward normal up to the medial ridge (true), at most
  /// sketchRidgeMaxFraction times B_s's bounding-box diagonal.
  bool sketchToRidge = true;
  double sketchRidgeMaxFraction = 0.05;
  /// Run the initial pose matching (Eq. 2); false leaves poseMatched == mapped.
  bool poseMatch = true;
};

enum class MappingStatus {
  Ok,
  Warnings,  ///< done, with entries in warnings (joints moved inside, ...)
  Failed,    ///< bad input (invalid skeleton, degenerate boundary): see message
};

struct MappingResult {
  MappingStatus status = MappingStatus::Ok;
  std::string message;
  /// K_s from Eq. 1 (after moving joints inside B_s), before pose matching.
  /// Names and bones of the video skeleton; image size unset.
  Skeleton mapped;
  /// K_s^1: mapped after pose matching (Eq. 2) from root.
  Skeleton poseMatched;
  int root = 0;               ///< root joint (chosen on the video skeleton)
  ShapeMatchResult match;     ///< B~_s and the correspondence
  Eigen::MatrixX2d videoJoints;  ///< #J by 2 video joints actually used (moved inside B_v)
  Eigen::MatrixXd weights;    ///< #J by #Pv mean value coordinates w.r.t. B_v
  std::vector<std::string> warnings;
};

/// The whole mapping. video: the video skeleton (valid tree) in the frame's
/// pixels; videoBoundary B_v (#Pv by 2) and sketchBoundary B_s (#Ps by 2).
/// Never throws for bad data: status Failed with a message instead.
MappingResult mapSkeletonToSketch(const Skeleton& video, const Eigen::MatrixX2d& videoBoundary,
                                  const Eigen::MatrixX2d& sketchBoundary, const MappingOptions& options = {});

}  // namespace sketchanim
