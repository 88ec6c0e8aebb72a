// Motion transfer from the video skeleton to the sketch skeleton (paper 3.2.2
// and 3.2.3, Eq. 2 and Eq. 3) and the per-bone transforms that drive linear
// blend skinning (stage 13).
//
// Coordinates: pixels, origin at the top-left pixel corner, x to the right,
// y down; points are (x, y). Angles are measured with atan2(cross, dot) on
// these numbers (positive = from +x towards +y, clockwise on screen).
// Joint matrices are #J by 2 and share the joint indexing of the Skeleton
// whose topology is passed; the sketch and the video skeleton are isomorphic
// (same joints, same bones, same indices).
#pragma once
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "sketchanim/core/skeleton.h"

namespace sketchanim {

/// Initial pose matching (Eq. 2). Walks the tree in BFS order from
/// order.root; the root keeps its sketch position and every child joint q is
/// placed at
///   q'_s = p'_s + |q_s - p_s| * unit(q_v - p_v)
/// where p'_s is the already moved parent. So each sketch bone keeps its
/// length and takes the direction of its video bone. A video bone shorter
/// than 1e-9 px keeps the sketch bone's own direction.
///   sketchJoints  #J by 2 sketch skeleton (e.g. from mapping, stage 5)
///   videoJoints   #J by 2 video skeleton at frame 0
///   topology      the skeleton whose bones define the tree (its joints are not used)
///   order         bfsOrder(topology, root)
/// Returns #J by 2 pose-matched sketch joints.
Eigen::MatrixX2d matchPose(const Eigen::MatrixX2d& sketchJoints, const Eigen::MatrixX2d& videoJoints,
                           const Skeleton& topology, const TreeOrder& order);

struct MotionOptions {
  /// Factor on the video root's displacement before it moves the sketch root:
  /// r_s^t = r_s^0 + rootScale * (r_v^t - r_v^0). Unset (default) means
  /// sketch size / video size = (sum of the sketch rest bone lengths) /
  /// (sum of the frame-0 video bone lengths), so a sketch half the size of the
  /// video character walks half as far. The paper uses 1 (set 1.0 for that).
  std::optional<double> rootScale;
  /// true (default, as the paper): each sketch bone's length follows its video
  /// bone's length ratio (foreshortening transfers). false: bones keep the
  /// sketch rest lengths (only directions transfer).
  bool scaleBones = true;
  /// With scaleBones, a bone's length stays within [minBoneScale, maxBoneScale]
  /// times its sketch rest length, so a tracking glitch cannot collapse or
  /// blow up a limb. Defaults 0.2 and 5.
  double minBoneScale = 0.2;
  double maxBoneScale = 5.0;
  /// A video bone shorter than this (pixels) is degenerate in that frame: the
  /// sketch bone holds its previous direction and length. Default 1e-6 px.
  double degenerateLength = 1e-6;
};

struct MotionResult {
  /// #frames entries, each #J by 2 sketch joints; frames[0] equals sketchRest
  /// (up to rounding) when no frame-0 video bone is degenerate.
  std::vector<Eigen::MatrixX2d> frames;
  double rootScale = 1.0;   ///< the root scale factor used
  int degenerateEdges = 0;  ///< (frame, bone) pairs with a degenerate video bone (held)
  int clampedEdges = 0;     ///< (frame, bone) pairs whose length was clamped
};

/// Motion mapping (Eq. 3). Per frame t: the root translates by rootScale times
/// the video root's displacement from frame 0; every bone, in BFS order from
/// the root, rotates by the signed angle atan2(cross, dot) between its video
/// bone at t-1 and at t and (with scaleBones) scales by their length ratio.
/// The per-step rotations are accumulated in closed form (the sum of the
/// signed angles from frame 0 to t is the angle from the frame-0 video
/// direction to the frame-t one), so there is no drift: after pose matching a
/// sketch bone's direction equals its video bone's direction at every frame
/// to rounding, and the length is rest length * |e_v^t| / |e_v^0|. A
/// degenerate video bone holds the previous sketch direction and length; the
/// next valid frame rotates from the last valid video direction.
///   sketchRest   #J by 2 pose-matched sketch joints (matchPose)
///   videoFrames  #frames entries of #J by 2 video joints (frame 0 first)
/// Throws std::invalid_argument when the sizes disagree.
MotionResult transferMotion(const Eigen::MatrixX2d& sketchRest, const std::vector<Eigen::MatrixX2d>& videoFrames,
                            const Skeleton& topology, const TreeOrder& order, const MotionOptions& options = {});

/// How a bone's length change shows in its skinning transform.
enum class BoneScaleMode {
  /// Similarity (the paper): rotation + uniform scale. A bone twice as long is
  /// also twice as thick, which fattens stretched limbs and thins
  /// foreshortened ones.
  Uniform,
  /// Default. Rotation + scale along the rest bone's axis only: the limb keeps
  /// its width while its length follows the bone. Both bone ends still map
  /// exactly. Chosen because foreshortening in a video shortens a limb without
  /// making it thinner, and a uniformly scaled short limb looks withered while
  /// a long one balloons over the body (see the contact sheets in the report).
  AlongBone,
  /// Rigid: rotation + translation only; the parent end maps exactly, the
  /// child end lands at the parent end plus the rest length along the posed
  /// direction.
  None,
};

/// Per-bone 2x3 affine transforms T (x_posed = T * [x_rest; 1]) that map each
/// rest bone onto the posed bone: the parent end maps exactly onto the posed
/// parent end, the rest direction onto the posed direction, and (Uniform,
/// AlongBone) the child end onto the posed child end.
///   rest, posed  #J by 2 joint positions
///   bones        #B by 2 joint index pairs (skeleton bone order)
///   order        decides which end of each bone is the parent end
/// A rest bone shorter than 1e-12 px gives a pure translation.
std::vector<Eigen::Matrix<double, 2, 3>> boneTransforms(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& posed,
                                                        const Eigen::MatrixX2i& bones, const TreeOrder& order,
                                                        BoneScaleMode mode = BoneScaleMode::AlongBone);

/// As above with bones(b, 0) taken as the parent end of bone b.
std::vector<Eigen::Matrix<double, 2, 3>> boneTransforms(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& posed,
                                                        const Eigen::MatrixX2i& bones,
                                                        BoneScaleMode mode = BoneScaleMode::AlongBone);

}  // namespace sketchanim
