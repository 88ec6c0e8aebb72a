// Depth order (paper 3.3): joints, bones, vertices.
#include "sketchanim/rig/depth.h"

#include <gtest/gtest.h>

using namespace sketchanim;

namespace {

Skeleton makeSkeleton(int nj, const std::vector<std::pair<int, int>>& bones) {
  Skeleton s;
  s.joints = Eigen::MatrixX2d::Zero(nj, 2);
  for (int j = 0; j < nj; ++j) s.joints.row(j) << j, j * j;  // positions do not matter
  s.bones.resize(static_cast<Eigen::Index>(bones.size()), 2);
  for (size_t b = 0; b < bones.size(); ++b) s.bones.row(static_cast<Eigen::Index>(b)) << bones[b].first, bones[b].second;
  return s;
}

// pelvis 0 (root); chest 1; head 2; elbow 3; hand 4; left knee 5; left foot 6;
// right knee 7; right foot 8. Bone 4 is written child-first on purpose.
Skeleton figure() {
  return makeSkeleton(9, {{0, 1}, {1, 2}, {1, 3}, {3, 4}, {5, 0}, {5, 6}, {0, 7}, {7, 8}});
}

}  // namespace

TEST(JointDepth, ChainHopCounts) {
  const Skeleton s = makeSkeleton(5, {{0, 1}, {1, 2}, {2, 3}, {3, 4}});
  const Eigen::VectorXd z = jointDepth(bfsOrder(s, 0), {}, {});
  for (int j = 0; j < 5; ++j) EXPECT_EQ(z(j), j);
  const Eigen::VectorXd z2 = jointDepth(bfsOrder(s, 2), {}, {});
  const double want[5] = {2, 1, 0, 1, 2};
  for (int j = 0; j < 5; ++j) EXPECT_EQ(z2(j), want[j]);
}

TEST(JointDepth, HiddenNegativeAndOverrideWins) {
  const Skeleton s = makeSkeleton(5, {{0, 1}, {1, 2}, {2, 3}, {3, 4}});
  const std::vector<bool> hidden = {false, false, true, false, true};
  std::vector<std::optional<double>> over(5);
  over[4] = 7.5;
  over[1] = -3.0;
  const Eigen::VectorXd z = jointDepth(bfsOrder(s, 0), hidden, over);
  const double want[5] = {0, -3, -2, 3, 7.5};
  for (int j = 0; j < 5; ++j) EXPECT_EQ(z(j), want[j]);
}

TEST(JointDepth, EverHiddenFromVisibility) {
  const std::vector<std::vector<bool>> vis = {{true, true, true}, {true, false, true}, {true, true, true}};
  EXPECT_EQ(everHiddenJoints(vis, 3), (std::vector<bool>{false, true, false}));
}

TEST(BoneDepth, VisibleLimbsGrowOutward) {
  const Skeleton s = figure();
  const TreeOrder order = bfsOrder(s, 0);
  const Eigen::VectorXd b = boneDepth(s, order, jointDepth(order, {}, {}));
  const double want[8] = {1, 2, 2, 3, 1, 2, 1, 2};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(b(i), want[i]) << "bone " << i;
}

TEST(BoneDepth, HiddenFootSendsTheWholeLegBehind) {
  const Skeleton s = figure();
  const TreeOrder order = bfsOrder(s, 0);
  std::vector<bool> hidden(9, false);
  hidden[6] = true;  // left foot hidden once
  const Eigen::VectorXd b = boneDepth(s, order, jointDepth(order, hidden, {}));
  EXPECT_EQ(b(4), -1);  // thigh
  EXPECT_EQ(b(5), -2);  // shin
  EXPECT_EQ(b(6), 1);   // the other leg stays in front
  EXPECT_EQ(b(7), 2);
  EXPECT_EQ(b(0), 1);   // torso unchanged
}

TEST(BoneDepth, ArmBehindBodyStopsAtTheBranch) {
  const Skeleton s = figure();
  const TreeOrder order = bfsOrder(s, 0);
  std::vector<bool> hidden(9, false);
  hidden[4] = true;  // hand passed behind the body
  const Eigen::VectorXd b = boneDepth(s, order, jointDepth(order, hidden, {}));
  EXPECT_EQ(b(2), -2);  // upper arm
  EXPECT_EQ(b(3), -3);  // forearm
  EXPECT_EQ(b(0), 1);   // chest bone (a different limb) stays in front
  EXPECT_EQ(b(1), 2);   // head
  for (int i : {2, 3})
    for (int k : {0, 1, 4, 5, 6, 7}) EXPECT_LT(b(i), b(k));
}

TEST(VertexDepth, BlendsBoneDepthWithWeights) {
  Eigen::MatrixXd W(3, 2);
  W << 1, 0, 0.25, 0.75, 0, 1;
  const Eigen::VectorXd bz = (Eigen::VectorXd(2) << 2, -2).finished();
  const Eigen::VectorXd z = vertexDepth(W, bz);
  EXPECT_DOUBLE_EQ(z(0), 2);
  EXPECT_DOUBLE_EQ(z(1), -1);
  EXPECT_DOUBLE_EQ(z(2), -2);
  EXPECT_THROW(vertexDepth(W, Eigen::VectorXd(3)), std::invalid_argument);
}

// The studio's preview recomputes bone depths from boneLimbJoints with the
// documented rule; it must agree with boneDepth for every hidden pattern.
TEST(BoneDepth, LimbJointsRuleMatchesBoneDepth) {
  const Skeleton s = figure();
  const TreeOrder order = bfsOrder(s, 0);
  const auto limbs = boneLimbJoints(s, order);
  ASSERT_EQ(limbs.size(), 8u);
  EXPECT_EQ(limbs[2], (std::vector<int>{3, 4}));  // upper arm: elbow and hand
  EXPECT_EQ(limbs[0], (std::vector<int>{1}));     // chest bone: its own limb
  for (int mask = 0; mask < (1 << 9); mask += 7) {
    std::vector<bool> hidden(9);
    for (int j = 0; j < 9; ++j) hidden[j] = (mask >> j) & 1;
    const Eigen::VectorXd jz = jointDepth(order, hidden, {});
    const Eigen::VectorXd b = boneDepth(s, order, jz);
    for (int i = 0; i < 8; ++i) {
      int child = order.parent[s.bones(i, 1)] == s.bones(i, 0) ? s.bones(i, 1) : s.bones(i, 0);
      bool negative = false;
      for (int j : limbs[i]) negative = negative || jz(j) < 0;
      EXPECT_EQ(b(i), (negative ? -1 : 1) * std::abs(jz(child))) << "bone " << i << " mask " << mask;
    }
  }
}
