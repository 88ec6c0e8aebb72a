// Skeleton: joints and bones (a tree), its JSON format, validation and tree
// utilities (root choice, BFS order, depth). Coordinates are pixels of the
// image the skeleton was drawn on: origin at the top-left pixel corner, x to
// the right, y down; points are (x, y).
#pragma once
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace sketchanim {

struct Skeleton {
  std::vector<std::string> names;  ///< #J joint names ("j<i>" when absent in the file)
  Eigen::MatrixX2d joints;         ///< #J by 2 positions (x, y) in pixels
  Eigen::MatrixX2i bones;          ///< #B by 2 joint index pairs
  std::optional<int> imageWidth;   ///< "image.width" when the file gives it
  std::optional<int> imageHeight;  ///< "image.height" when the file gives it
  /// Per-joint user depth override ("depth" field of a joint), #J entries or empty.
  std::vector<std::optional<double>> depth;

  int jointCount() const { return static_cast<int>(joints.rows()); }
  int boneCount() const { return static_cast<int>(bones.rows()); }
};

/// First rule the skeleton breaks, as a message naming the rule and the joint
/// or bone ("bone 7 (3-3) joins a joint to itself"), or "" when it is valid.
/// Rules: at least 2 joints and 1 bone; finite coordinates; bone indices in
/// range; no self-loops; no duplicate bones (either direction); exactly #J-1
/// bones; connected; acyclic.
std::string skeletonProblem(const Skeleton& s);

/// Degenerate but valid geometry, one message per problem: bones shorter than
/// minLength pixels (their direction, hence every angle computed from them,
/// is undefined), e.g. "bone 3 (2-5) has zero length (joints 2 and 5 coincide)".
/// Precondition: skeletonProblem(s) is empty.
std::vector<std::string> skeletonWarnings(const Skeleton& s, double minLength = 1e-6);

/// First joint outside [0,width] x [0,height], as a message, or "".
std::string jointOutsideImage(const Skeleton& s, int width, int height);

/// Parses and validates skeleton JSON. Throws InputError("<source>: <problem>").
Skeleton parseSkeletonJson(const std::string& text, const std::string& source);
/// The skeleton as JSON text (the project format; "depth" written when set).
std::string skeletonToJson(const Skeleton& s);

/// Joint adjacency: for each joint, the (neighbour, bone index) pairs.
std::vector<std::vector<std::pair<int, int>>> adjacency(const Skeleton& s);

/// The paper's root ("deepest vertex"): the non-leaf joint minimising the sum
/// of shortest-path lengths (bone lengths as edge weights) to all leaves; ties
/// (within 1e-9 relative) go to the highest degree, then the lowest index. A
/// skeleton without non-leaf joints (2 joints) gives joint 0.
/// Precondition: skeletonProblem(s) is empty.
int chooseRoot(const Skeleton& s);

/// Breadth-first order of the tree from a root.
struct TreeOrder {
  int root = 0;
  std::vector<int> order;       ///< #J joints in BFS order (order[0] == root)
  std::vector<int> parent;      ///< #J parent joint, -1 for the root
  std::vector<int> parentBone;  ///< #J index of the bone to the parent, -1 for the root
  std::vector<int> depth;       ///< #J hop count from the root
};

/// BFS from root; neighbours are visited in increasing joint index, so the
/// order is deterministic. Precondition: skeletonProblem(s) is empty.
TreeOrder bfsOrder(const Skeleton& s, int root);

}  // namespace sketchanim
