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
  /// Step 1, shape matching B_v -> B_s: the matcher and its tuning.
  ShapeMatchOptions match;
  /// Step 5, the initial pose matching (Eq. 2); false leaves poseMatched ==
  /// mapped, for a caller that poses the sketch itself.
  bool poseMatch = true;
  /// Step 4, limb placement.
  struct Limbs {
    /// Place the limbs in the sketch's protrusions, for poses MVC cannot
    /// map (a limb folded against the body in the video); false keeps the
    /// MVC joints.
    bool place = true;
    /// Two sibling limbs whose video chains cross (legs crossing in a
    /// walking side view), assigned to two protrusions, swap them when the
    /// segments from their MVC first joints to the protrusions' leaves cross.
    bool uncross = true;
    /// A limb of three or more joints left without a protrusion (an arm
    /// drawn against the body) runs from its first joint along B_s, a limb
    /// half-width inside, rather than keeping its scattered MVC joints.
    bool fusedAlongSide = true;
    /// Extra cost (fraction of B_s's diagonal) of two sibling limbs sharing
    /// one protrusion (legs drawn fused), against placing one and skipping
    /// the other; < 0: never shared.
    double shareCost = 0.3;
  } limbs;

  /// Throws std::invalid_argument naming the first field out of range.
  void check() const;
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
/// B_s): peaks of the geodesic distance from the root along B_s that rise
/// above the lower of their two saddles by 4% of B_s's bounding-box diagonal
/// and by at least their half-width at the tip. In increasing vertex order.
std::vector<Protrusion> findProtrusions(const Eigen::MatrixX2d& sketchBoundary, const Eigen::Vector2d& root);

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
/// Never throws for bad data: status Failed with a message instead; throws
/// std::invalid_argument when options.check() does.
MappingResult mapSkeletonToSketch(const Skeleton& video, const Eigen::MatrixX2d& videoBoundary,
                                  const Eigen::MatrixX2d& sketchBoundary, const MappingOptions& options = {});

}  // namespace sketchanim
