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
//  4. limb placement (skeleton-aware, on by default): the limbs of K_v (the
//     chains from a branching joint or the root out to a leaf) are assigned,
//     in the cyclic order the tree's planar layout gives them, to the
//     protrusions of B_s (peaks of the geodesic distance from the mapped root
//     along B_s, in B_s's order), by an order-preserving cyclic assignment
//     that may leave limbs or protrusions out and may give two sibling limbs
//     one wide protrusion (legs drawn fused). A limb whose MVC leaf already
//     lies in its protrusion keeps its MVC joints (its elbow or knee moved
//     onto the medial path when close to it); otherwise the leaf goes to
//     the centre of the protrusion's rounded end and the limb's other joints
//     (and its base joint's child, e.g. the shoulder) are spread along the
//     medial path from there towards the base joint by the video bone
//     lengths. This handles poses that MVC cannot: a video limb folded
//     against the body (no protrusion of its own in B_v) while the sketch's
//     limb sticks out. Two limbs sharing a protrusion each take one half of
//     its cross-section (left/right by their first joints, the hips, as MVC
//     put them), their first joints keep their MVC places. Two sibling limbs
//     whose video chains cross (legs crossing in a walking side view) in
//     two separate protrusions take the sides of their first joints (the
//     hips). A limb of three or more joints left without a protrusion (an
//     arm drawn against the body) runs from its first joint down along B_s,
//     a limb half-width inside;
//  5. pose matching (motion.h matchPose) from the root chosen on K_v
//     (skeleton.h chooseRoot; the sketch root is the same joint).
//
// Coordinates: pixels, origin at the top-left pixel corner, x right, y down,
// points (x, y). B_v is in the video frame's pixels, B_s and the results in
// the sketch's pixels. Polygons #P by 2 with positive shoelace area.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "sketchanim/geometry/mvc.h"
#include "sketchanim/geometry/shape_match.h"
#include "sketchanim/core/skeleton.h"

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
  /// Limb placement (step 4 above); false keeps the MVC joints.
  bool limbPlacement = true;
  /// A protrusion of B_s must rise this much (fraction of B_s's bounding-box
  /// diagonal) in geodesic distance from the root above the lower of the two
  /// saddles around it along B_s (its prominence) ...
  double limbMinProminence = 0.04;
  /// ... and at least this many times its own half-width at the tip.
  double limbMinElongation = 1.0;
  /// Assignment costs, in fractions of the diagonal: a limb matched to a
  /// protrusion costs the distance from its MVC leaf to the placed leaf; a
  /// limb left out costs limbSkipCost (it keeps its MVC joints), a protrusion
  /// left out protrusionSkipCost.
  double limbSkipCost = 0.75;
  double protrusionSkipCost = 0.02;
  /// The sketch limb (leaf to the base joint, along the medial path) must be
  /// within this factor of the video limb's length times the size ratio
  /// sqrt(area B_s / area B_v); |log ratio| is added at limbLengthWeight.
  double limbMaxLengthRatio = 2.0;
  double limbLengthWeight = 0.1;
  /// A leaf that MVC already put within this many half-widths of a
  /// protrusion's medial path (the limb part, tip to saddle) is in that limb:
  /// assigning it there costs little (below) and its limb keeps the MVC joints.
  double limbKeepWidths = 2.0;
  /// ... costs the distance from the MVC leaf to the protrusion's leaf (fraction of
  /// the diagonal) times this instead of 0 (ties between nearby protrusions).
  double limbKeepWeight = 0.1;
  /// A placed limb's first joint (shoulder, hip) moves along the medial path
  /// too (true), or keeps its MVC place (false).
  bool limbMoveFirst = true;
  /// A limb that keeps its MVC joints has its joints between the first and
  /// the leaf (elbow, knee) moved onto the protrusion's medial path (limb
  /// part) when within limbSnapWidths body half-widths of it.
  bool limbSnapInterior = true;
  double limbSnapWidths = 0.5;
  /// ... also for two limbs sharing a protrusion.
  bool limbShareMoveFirst = false;
  /// Two sibling limbs whose video chains cross each other, assigned to two
  /// separate protrusions, swap them when the segments from their MVC first
  /// joints to the protrusions' leaves cross (legs crossing in the video,
  /// drawn apart in the sketch); the swapped limbs are then placed.
  bool limbUncross = true;
  /// A limb of three or more joints left without a protrusion (drawn fused
  /// to the body) goes along B_s from its first joint, away from its base
  /// joint, a limb half-width inside (true), or keeps its MVC joints.
  bool limbFusedAlongSide = true;
  /// ... over the length of its placed sibling limb (the other arm), when
  /// there is one, rather than the video's times the size ratio.
  bool limbFusedSiblingLength = true;
  /// The limbs' cyclic order: leafCycle with this reach.
  double limbOrderReach = 0.35;
  /// Two sibling limbs (same base joint, next to each other in the cycle, as
  /// many joints and at least two, video lengths within a factor 1.5) may
  /// share one protrusion (legs drawn fused) at this extra cost (< 0: never);
  /// they are then placed side by side in it.
  double limbShareCost = 0.3;
  /// ... only when the protrusion's cross-section
  /// (Protrusion::sectionHalfWidth) is at least this many times a single
  /// limb's half-width: the smaller of the two video leaves' larger depth
  /// inside B_v (times the size ratio) and the lower quartile of the
  /// bodyHalfWidth of the sketch's protrusions (a protrusion as wide as two limbs) ...
  double limbShareWidthRatio = 1.6;
  /// ... and its prominence at least this many times its sectionHalfWidth
  /// (elongated like a pair of legs, not a round blob like a canopy).
  double limbShareMinElongation = 2.0;
  /// Shared limbs go this fraction of the way from the middle of the
  /// protrusion's cross-section to its side (0.5: the middle of their half).
  double limbShareOffset = 0.5;
  /// Raster resolution (cells on the longest side of B_s's box) of the
  /// distance fields behind limb placement.
  int limbGridCells = 160;
};

/// A protrusion of the sketch boundary found by limb placement.
struct Protrusion {
  int vertex = 0;            ///< tip: index into B_s
  /// Where a leaf goes: from the tip along the medial path up to where the
  /// distance to the outside stops growing as fast as the path (the centre
  /// of the limb's rounded end); sketch pixels.
  Eigen::Vector2d leaf = Eigen::Vector2d::Zero();
  double prominence = 0;     ///< pixels of geodesic distance
  double halfWidth = 0;      ///< distance from leaf to the outside, pixels
  /// Median distance to the outside along the limb part of the medial path
  /// (at least halfWidth), pixels: the limb's half-width.
  double bodyHalfWidth = 0;
  /// Half-length of the cross-sections of B_s across the medial path: the
  /// smaller of the one two halfWidths up the path from the leaf (above a
  /// foot) and the median over the limb part,
  /// pixels (two limbs drawn fused: both limbs' width).
  double sectionHalfWidth = 0;
  std::vector<Eigen::Vector2d> path;  ///< medial path from leaf towards the root (sketch pixels)
  int limbEnd = 0;           ///< last index of path still above the saddle (the limb proper)
};

/// Protrusions of polygon B_s (#P by 2, positive area) seen from root (inside
/// B_s): see MappingOptions::limbMinProminence / limbMinElongation. In
/// increasing vertex order.
std::vector<Protrusion> findProtrusions(const Eigen::MatrixX2d& sketchBoundary, const Eigen::Vector2d& root,
                                        const MappingOptions& options = {});

/// The leaves of a tree skeleton (degree-1 joints other than root) in the
/// cyclic order a walk around the drawn tree meets them, the same direction
/// as a positive-area boundary around it (increasing angle atan2(y, x) on the
/// joint numbers at each branching joint, of the bone leaving it, or with
/// reach in (0, 1] of the direction to the point that fraction of the way
/// along the unbranched chain the bone starts, never short of the bone's end:
/// a short hip bone says little about where its leg goes). Precondition:
/// valid skeleton.
std::vector<int> leafCycle(const Skeleton& skeleton, int root, double reach = 0);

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
  /// Limb placement: for each leaf joint, the protrusion its limb was
  /// assigned to (index into protrusions; the limb keeps its MVC joints when
  /// MVC already put the leaf in it) or -1 (not assigned: MVC joints); #J
  /// entries, -1 for non-leaves. Empty when limb placement is off.
  std::vector<int> leafProtrusion;
  std::vector<Protrusion> protrusions;
  std::vector<std::string> warnings;
};

/// The whole mapping. video: the video skeleton (valid tree) in the frame's
/// pixels; videoBoundary B_v (#Pv by 2) and sketchBoundary B_s (#Ps by 2).
/// Never throws for bad data: status Failed with a message instead.
MappingResult mapSkeletonToSketch(const Skeleton& video, const Eigen::MatrixX2d& videoBoundary,
                                  const Eigen::MatrixX2d& sketchBoundary, const MappingOptions& options = {});

}  // namespace sketchanim
