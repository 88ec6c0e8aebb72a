// Depth order for self-occlusion (paper 3.3, stage 10): a discrete depth per
// skeleton joint, carried to bones and by the skinning weights to mesh
// vertices, used as z when rendering. Larger depth = nearer the viewer (drawn
// in front); negative = behind the root's layer.
#pragma once
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "sketchanim/core/skeleton.h"

namespace sketchanim {

/// Per joint: true where the video joint was not visible in at least one
/// frame. visible: #frames entries of #J flags (Tracks::visible). Frames with
/// fewer flags count only the joints they have.
std::vector<bool> everHiddenJoints(const std::vector<std::vector<bool>>& visible, int jointCount);

/// Joint depth (the paper): hop count from the root (order.depth), negated
/// where everHidden[j]; userOverride[j], when set, replaces the value.
///   everHidden    #J flags, or empty (none hidden)
///   userOverride  #J entries, or empty (no overrides; Skeleton::depth)
/// Returns #J depths.
Eigen::VectorXd jointDepth(const TreeOrder& order, const std::vector<bool>& everHidden,
                           const std::vector<std::optional<double>>& userOverride);

/// Bone depth, #B entries in skeleton bone order. Rule:
///  - magnitude: |depth of the bone's child joint| (the end away from the root),
///    so a limb's layers grow outward (upper arm 2, forearm 3) and every limb
///    bone lies in front of the torso bones next to the root;
///  - sign: negative when any joint of the bone's limb has a negative depth.
///    A limb is a maximal chain of joints hanging below a branch joint (or the
///    root) through joints with exactly one child; the branch joint itself
///    belongs to the limb above it. So a leg whose ankle was hidden behind the
///    other leg goes behind as a whole (thigh and shin), and an arm that
///    passes behind the body goes behind the torso from the shoulder out,
///    while the torso itself (a different limb) stays in front.
///  The rule reads only jointZ, so user overrides act through it: a positive
///  override on a hidden joint brings its limb forward unless another joint
///  of the limb is negative.
///   topology  the skeleton (bones define the tree)
///   order     bfsOrder(topology, root)
///   jointZ    #J joint depths (jointDepth)
Eigen::VectorXd boneDepth(const Skeleton& topology, const TreeOrder& order, const Eigen::VectorXd& jointZ);

/// Per bone, the joints of its limb (ascending), the set whose signs decide
/// the sign of the bone's depth in boneDepth: bone b's depth is
/// -|jointZ(child of b)| when any of them is negative, else jointZ(child).
/// For clients that recompute depths themselves (the studio's preview).
std::vector<std::vector<int>> boneLimbJoints(const Skeleton& topology, const TreeOrder& order);

/// Vertex depth = W * boneZ: W #V by #B skinning weights (rows sum to 1),
/// boneZ #B bone depths. Returns #V depths.
Eigen::VectorXd vertexDepth(const Eigen::MatrixXd& W, const Eigen::VectorXd& boneZ);

}  // namespace sketchanim
