#include "sketchanim/rig/depth.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sketchanim {

std::vector<bool> everHiddenJoints(const std::vector<std::vector<bool>>& visible, int jointCount) {
  std::vector<bool> hidden(static_cast<size_t>(std::max(jointCount, 0)), false);
  for (const auto& frame : visible)
    for (size_t j = 0; j < frame.size() && j < hidden.size(); ++j)
      if (!frame[j]) hidden[j] = true;
  return hidden;
}

Eigen::VectorXd jointDepth(const TreeOrder& order, const std::vector<bool>& everHidden,
                           const std::vector<std::optional<double>>& userOverride) {
  const size_t nj = order.depth.size();
  if (!everHidden.empty() && everHidden.size() != nj)
    throw std::invalid_argument("jointDepth: everHidden has a size other than the joint count");
  if (!userOverride.empty() && userOverride.size() != nj)
    throw std::invalid_argument("jointDepth: userOverride has a size other than the joint count");
  Eigen::VectorXd z(static_cast<Eigen::Index>(nj));
  for (size_t j = 0; j < nj; ++j) {
    double d = order.depth[j];
    if (!everHidden.empty() && everHidden[j]) d = -d;
    if (!userOverride.empty() && userOverride[j]) d = *userOverride[j];
    z(static_cast<Eigen::Index>(j)) = d;
  }
  return z;
}

namespace {

// limbTop[j]: the top joint of j's limb (walk up while the parent is a
// non-root joint with one child); -1 for the root. Also the child end of each bone.
struct Limbs {
  std::vector<int> top;
  std::vector<int> boneChild;
};

Limbs findLimbs(const Skeleton& topology, const TreeOrder& order, int nj) {
  if (static_cast<int>(order.parent.size()) != nj || topology.bones.rows() != nj - 1)
    throw std::invalid_argument("boneDepth: skeleton, BFS order and joint depths disagree in size");
  std::vector<int> children(nj, 0);
  for (int j = 0; j < nj; ++j)
    if (order.parent[j] >= 0) ++children[order.parent[j]];
  // BFS order visits parents first, so the parent's value is ready.
  Limbs l;
  l.top.assign(nj, -1);
  for (int j : order.order) {
    const int p = order.parent[j];
    if (p < 0) continue;
    l.top[j] = (p != order.root && children[p] == 1) ? l.top[p] : j;
  }
  for (int b = 0; b < topology.bones.rows(); ++b) {
    int child = topology.bones(b, 1);
    if (order.parent[child] != topology.bones(b, 0)) child = topology.bones(b, 0);
    l.boneChild.push_back(child);
  }
  return l;
}

}  // namespace

Eigen::VectorXd boneDepth(const Skeleton& topology, const TreeOrder& order, const Eigen::VectorXd& jointZ) {
  const int nj = static_cast<int>(jointZ.size());
  const Limbs limbs = findLimbs(topology, order, nj);
  std::vector<bool> limbHidden(nj, false);
  for (int j = 0; j < nj; ++j)
    if (limbs.top[j] >= 0 && jointZ(j) < 0) limbHidden[limbs.top[j]] = true;
  Eigen::VectorXd z(topology.bones.rows());
  for (int b = 0; b < topology.bones.rows(); ++b) {
    const int child = limbs.boneChild[b];
    const double m = std::abs(jointZ(child));
    z(b) = limbHidden[limbs.top[child]] ? -m : jointZ(child);
  }
  return z;
}

std::vector<std::vector<int>> boneLimbJoints(const Skeleton& topology, const TreeOrder& order) {
  const int nj = static_cast<int>(order.parent.size());
  const Limbs limbs = findLimbs(topology, order, nj);
  std::vector<std::vector<int>> out;
  for (int b = 0; b < topology.bones.rows(); ++b) {
    const int top = limbs.top[limbs.boneChild[b]];
    std::vector<int> joints;
    for (int j = 0; j < nj; ++j)
      if (limbs.top[j] == top) joints.push_back(j);
    out.push_back(std::move(joints));
  }
  return out;
}

Eigen::VectorXd vertexDepth(const Eigen::MatrixXd& W, const Eigen::VectorXd& boneZ) {
  if (W.cols() != boneZ.size()) throw std::invalid_argument("vertexDepth: weights have a column count other than #B");
  return W * boneZ;
}

}  // namespace sketchanim
