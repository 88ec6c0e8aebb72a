// Motion transfer (Eq. 2, Eq. 3) and per-bone skinning transforms.
#include "sketchanim/rig/motion.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>
#include <random>

using namespace sketchanim;

namespace {

Skeleton makeSkeleton(const Eigen::MatrixX2d& joints, const std::vector<std::pair<int, int>>& bones) {
  Skeleton s;
  s.joints = joints;
  s.bones.resize(static_cast<Eigen::Index>(bones.size()), 2);
  for (size_t b = 0; b < bones.size(); ++b) s.bones.row(static_cast<Eigen::Index>(b)) << bones[b].first, bones[b].second;
  for (int j = 0; j < joints.rows(); ++j) s.names.push_back("j" + std::to_string(j));
  return s;
}

Eigen::MatrixX2d pts(std::initializer_list<std::pair<double, double>> p) {
  Eigen::MatrixX2d m(static_cast<Eigen::Index>(p.size()), 2);
  int i = 0;
  for (auto [x, y] : p) m.row(i++) << x, y;
  return m;
}

Eigen::Vector2d dirOf(double a) { return {std::cos(a), std::sin(a)}; }

// A 2-bone arm: shoulder (root) 0, elbow 1, hand 2.
struct Arm {
  Skeleton s = makeSkeleton(pts({{0, 0}, {10, 0}, {15, 0}}), {{0, 1}, {1, 2}});
  TreeOrder order = bfsOrder(s, 0);
};

// Video arm with bone lengths l1, l2 and absolute bone angles a1, a2, root at r.
Eigen::MatrixX2d videoArm(Eigen::Vector2d r, double l1, double a1, double l2, double a2) {
  Eigen::MatrixX2d v(3, 2);
  const Eigen::Vector2d e = r + l1 * dirOf(a1);
  const Eigen::Vector2d h = e + l2 * dirOf(a2);
  v << r.x(), r.y(), e.x(), e.y(), h.x(), h.y();
  return v;
}

double angleOf(const Eigen::RowVector2d& d) { return std::atan2(d.y(), d.x()); }
double angleDiff(double a, double b) { return std::remainder(a - b, 2 * M_PI); }

}  // namespace

TEST(MatchPose, KeepsSketchLengthsTakesVideoDirections) {
  Arm arm;
  const Eigen::MatrixX2d sketch = pts({{0, 0}, {10, 0}, {10, 5}});
  const Eigen::MatrixX2d video = pts({{100, 100}, {100, 120}, {80, 120}});
  const Eigen::MatrixX2d m = matchPose(sketch, video, arm.s, arm.order);
  const Eigen::MatrixX2d want = pts({{0, 0}, {0, 10}, {-5, 10}});
  EXPECT_LT((m - want).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(MatchPose, RootStaysAndNonRootBfsUsesMovedParent) {
  // Root in the middle: joint 1; both ends follow the video from the root.
  Skeleton s = makeSkeleton(pts({{0, 0}, {3, 0}, {3, 4}}), {{0, 1}, {1, 2}});
  const TreeOrder order = bfsOrder(s, 1);
  const Eigen::MatrixX2d video = pts({{0, 0}, {0, 1}, {1, 1}});
  const Eigen::MatrixX2d m = matchPose(s.joints, video, s, order);
  EXPECT_NEAR(m(1, 0), 3, 1e-12);
  EXPECT_NEAR(m(1, 1), 0, 1e-12);
  EXPECT_NEAR(m(0, 0), 3, 1e-12);  // bone 1->0 of length 3 now points up (0,-1)
  EXPECT_NEAR(m(0, 1), -3, 1e-12);
  EXPECT_NEAR(m(2, 0), 7, 1e-12);  // bone 1->2 of length 4 now points along +x
  EXPECT_NEAR(m(2, 1), 0, 1e-12);
}

TEST(MatchPose, DegenerateVideoBoneKeepsSketchDirection) {
  Arm arm;
  const Eigen::MatrixX2d sketch = pts({{0, 0}, {10, 0}, {10, 5}});
  const Eigen::MatrixX2d video = pts({{0, 0}, {0, 0}, {0, 7}});  // first bone zero length
  const Eigen::MatrixX2d m = matchPose(sketch, video, arm.s, arm.order);
  EXPECT_LT((m.row(1) - Eigen::RowVector2d(10, 0)).norm(), 1e-12);
  EXPECT_LT((m.row(2) - Eigen::RowVector2d(10, 5)).norm(), 1e-12);
}

TEST(TransferMotion, AnalyticArmExactPositions) {
  Arm arm;
  // Video lengths 20 and 10 (twice the sketch); rotate by known angles.
  const std::vector<double> a1 = {0.0, 0.3, 1.2, -0.7, 2.5};
  const std::vector<double> a2 = {0.0, -0.4, 2.0, 3.0, -2.9};
  std::vector<Eigen::MatrixX2d> video;
  for (size_t t = 0; t < a1.size(); ++t) video.push_back(videoArm({50, 60}, 20, a1[t], 10, a2[t]));
  MotionOptions opt;
  const MotionResult r = transferMotion(arm.s.joints, video, arm.s, arm.order, opt);
  ASSERT_EQ(r.frames.size(), a1.size());
  EXPECT_NEAR(r.rootScale, 0.5, 1e-12);  // sketch 15 px of bones, video 30
  for (size_t t = 0; t < a1.size(); ++t) {
    const Eigen::MatrixX2d want = videoArm({0, 0}, 10, a1[t], 5, a2[t]);
    EXPECT_LT((r.frames[t] - want).cwiseAbs().maxCoeff(), 1e-9) << "frame " << t;
  }
}

TEST(TransferMotion, RootTranslationScaled) {
  Arm arm;
  std::vector<Eigen::MatrixX2d> video = {videoArm({50, 60}, 20, 0, 10, 0), videoArm({70, 50}, 20, 0, 10, 0)};
  MotionResult r = transferMotion(arm.s.joints, video, arm.s, arm.order);
  EXPECT_LT((r.frames[1].row(0) - Eigen::RowVector2d(10, -5)).norm(), 1e-12);  // 0.5 * (20, -10)
  MotionOptions paper;
  paper.rootScale = 1.0;
  r = transferMotion(arm.s.joints, video, arm.s, arm.order, paper);
  EXPECT_LT((r.frames[1].row(0) - Eigen::RowVector2d(20, -10)).norm(), 1e-12);
  EXPECT_LT((r.frames[1].row(2) - Eigen::RowVector2d(35, -10)).norm(), 1e-12);
}

TEST(TransferMotion, ScaleBonesOnAndOff) {
  Arm arm;
  std::vector<Eigen::MatrixX2d> video = {videoArm({0, 0}, 20, 0, 10, 0), videoArm({0, 0}, 30, M_PI / 2, 5, M_PI / 2)};
  MotionOptions on;
  MotionResult r = transferMotion(arm.s.joints, video, arm.s, arm.order, on);
  EXPECT_LT((r.frames[1].row(1) - Eigen::RowVector2d(0, 15)).norm(), 1e-12);
  EXPECT_LT((r.frames[1].row(2) - Eigen::RowVector2d(0, 17.5)).norm(), 1e-12);
  MotionOptions off;
  off.scaleBones = false;
  r = transferMotion(arm.s.joints, video, arm.s, arm.order, off);
  EXPECT_LT((r.frames[1].row(1) - Eigen::RowVector2d(0, 10)).norm(), 1e-12);
  EXPECT_LT((r.frames[1].row(2) - Eigen::RowVector2d(0, 15)).norm(), 1e-12);
}

TEST(TransferMotion, BoneScaleIsClamped) {
  Arm arm;
  std::vector<Eigen::MatrixX2d> video = {videoArm({0, 0}, 20, 0, 10, 0), videoArm({0, 0}, 1, 0, 10, 0)};
  const MotionResult r = transferMotion(arm.s.joints, video, arm.s, arm.order);
  EXPECT_NEAR((r.frames[1].row(1) - r.frames[1].row(0)).norm(), 2.0, 1e-12);  // 0.2 * 10
  EXPECT_EQ(r.clampedEdges, 1);
}

TEST(TransferMotion, SignedAnglesAcrossThePiWrap) {
  Arm arm;
  // The first bone turns in +20 degree steps through +-pi; the second in -35 degree steps.
  std::vector<Eigen::MatrixX2d> video;
  const double d1 = 20 * M_PI / 180, d2 = -35 * M_PI / 180;
  for (int t = 0; t < 12; ++t) video.push_back(videoArm({0, 0}, 20, 2.6 + d1 * t, 10, -2.8 + d2 * t));
  Eigen::MatrixX2d rest = matchPose(arm.s.joints, video[0], arm.s, arm.order);
  const MotionResult r = transferMotion(rest, video, arm.s, arm.order);
  for (int t = 0; t < 12; ++t) {
    const Eigen::MatrixX2d want = videoArm({0, 0}, 10, 2.6 + d1 * t, 5, -2.8 + d2 * t);
    EXPECT_LT((r.frames[t] - want).cwiseAbs().maxCoeff(), 1e-9) << "frame " << t;
  }
  // Clockwise on screen (negative angle) goes the other way, not the same way.
  std::vector<Eigen::MatrixX2d> cw = {videoArm({0, 0}, 20, 0, 10, 0), videoArm({0, 0}, 20, -0.5, 10, -0.5)};
  const MotionResult rc = transferMotion(arm.s.joints, cw, arm.s, arm.order);
  EXPECT_LT(rc.frames[1](1, 1), 0);
  EXPECT_NEAR(angleOf(rc.frames[1].row(1) - rc.frames[1].row(0)), -0.5, 1e-12);
}

TEST(TransferMotion, DirectionsEqualVideoOver200RandomFrames) {
  // A 15-joint tree: root 0 with three chains and a branch.
  const std::vector<std::pair<int, int>> bones = {{0, 1}, {1, 2}, {2, 3}, {0, 4}, {4, 5}, {5, 6}, {0, 7},
                                                  {7, 8},  {8, 9},  {9, 10}, {9, 11}, {11, 12}, {10, 13}, {1, 14}};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixX2d sketch(15, 2), video0(15, 2);
  for (int j = 0; j < 15; ++j) {
    sketch.row(j) << 100 + 50 * u(rng), 100 + 50 * u(rng);
    video0.row(j) << 300 + 80 * u(rng), 200 + 80 * u(rng);
  }
  const Skeleton s = makeSkeleton(sketch, bones);
  const TreeOrder order = bfsOrder(s, 0);
  std::vector<Eigen::MatrixX2d> video = {video0};
  for (int t = 1; t < 200; ++t) {  // random walk with large angle steps
    Eigen::MatrixX2d v = video.back();
    for (int j = 0; j < 15; ++j) v.row(j) += 15 * Eigen::RowVector2d(u(rng), u(rng));
    video.push_back(v);
  }
  const Eigen::MatrixX2d rest = matchPose(sketch, video0, s, order);
  MotionOptions opt;
  opt.minBoneScale = 0;
  opt.maxBoneScale = 1e9;
  const MotionResult r = transferMotion(rest, video, s, order, opt);
  ASSERT_EQ(r.frames.size(), 200u);
  double worstAngle = 0, worstRatio = 0;
  for (int t = 0; t < 200; ++t)
    for (int j = 1; j < 15; ++j) {
      const int p = order.parent[j];
      const Eigen::RowVector2d es = r.frames[t].row(j) - r.frames[t].row(p);
      const Eigen::RowVector2d ev = video[t].row(j) - video[t].row(p);
      worstAngle = std::max(worstAngle, std::abs(angleDiff(angleOf(es), angleOf(ev))));
      const double want = (rest.row(j) - rest.row(p)).norm() * ev.norm() / (video0.row(j) - video0.row(p)).norm();
      worstRatio = std::max(worstRatio, std::abs(es.norm() / want - 1));
    }
  EXPECT_LT(worstAngle, 1e-6);
  EXPECT_LT(worstRatio, 1e-9);
  EXPECT_LT((r.frames[0] - rest).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(TransferMotion, ZeroLengthVideoBoneHoldsThenResumes) {
  Arm arm;
  std::vector<Eigen::MatrixX2d> video = {videoArm({0, 0}, 20, 0, 10, 0), videoArm({0, 0}, 20, 0.5, 10, 0.5),
                                         videoArm({0, 0}, 20, 0.7, 0, 0), videoArm({0, 0}, 20, 0.9, 10, 1.5)};
  const MotionResult r = transferMotion(arm.s.joints, video, arm.s, arm.order);
  EXPECT_EQ(r.degenerateEdges, 1);
  const Eigen::RowVector2d forearm2 = r.frames[2].row(2) - r.frames[2].row(1);
  EXPECT_NEAR(angleOf(forearm2), 0.5, 1e-12);  // held from frame 1
  EXPECT_NEAR(forearm2.norm(), 5, 1e-12);
  const Eigen::RowVector2d forearm3 = r.frames[3].row(2) - r.frames[3].row(1);
  EXPECT_NEAR(angleOf(forearm3), 1.5, 1e-12);
  EXPECT_NEAR(forearm3.norm(), 5, 1e-12);
}

TEST(TransferMotion, SizeMismatchThrows) {
  Arm arm;
  std::vector<Eigen::MatrixX2d> video = {pts({{0, 0}, {1, 1}})};
  EXPECT_THROW(transferMotion(arm.s.joints, video, arm.s, arm.order), std::invalid_argument);
}

TEST(BoneTransforms, RestBoneMapsOntoPosedBone) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-100, 100);
  const Skeleton s = makeSkeleton(pts({{0, 0}, {1, 0}, {2, 0}, {3, 0}}), {{1, 0}, {1, 2}, {2, 3}});
  const TreeOrder order = bfsOrder(s, 1);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::MatrixX2d rest(4, 2), posed(4, 2);
    for (int j = 0; j < 4; ++j) {
      rest.row(j) << u(rng), u(rng);
      posed.row(j) << u(rng), u(rng);
    }
    for (BoneScaleMode mode : {BoneScaleMode::Uniform, BoneScaleMode::AlongBone, BoneScaleMode::None}) {
      const auto T = boneTransforms(rest, posed, s.bones, order, mode);
      ASSERT_EQ(T.size(), 3u);
      for (int b = 0; b < 3; ++b) {
        int a = s.bones(b, 0), c = s.bones(b, 1);
        if (order.parent[a] == c) std::swap(a, c);
        auto apply = [&](const Eigen::RowVector2d& p) { return Eigen::Vector2d(T[b] * Eigen::Vector3d(p.x(), p.y(), 1)); };
        const Eigen::Vector2d pa = apply(rest.row(a)), pc = apply(rest.row(c));
        EXPECT_LT((pa - posed.row(a).transpose()).norm(), 1e-9);
        const Eigen::Vector2d dr = (rest.row(c) - rest.row(a)).transpose(), dp = (posed.row(c) - posed.row(a)).transpose();
        const Eigen::Matrix2d A = T[b].leftCols<2>();
        const Eigen::Vector2d perp = Eigen::Vector2d(-dr.y(), dr.x()).normalized();
        if (mode == BoneScaleMode::None) {
          EXPECT_LT(((pc - pa).normalized() - dp.normalized()).norm(), 1e-9);
          EXPECT_NEAR((pc - pa).norm(), dr.norm(), 1e-9);
          EXPECT_LT((A.transpose() * A - Eigen::Matrix2d::Identity()).norm(), 1e-9);
        } else {
          EXPECT_LT((pc - posed.row(c).transpose()).norm(), 1e-9);
        }
        if (mode == BoneScaleMode::Uniform) {
          const double k = dp.squaredNorm() / dr.squaredNorm();
          EXPECT_LT((A.transpose() * A - k * Eigen::Matrix2d::Identity()).norm(), 1e-9 * std::max(1.0, k));
        }
        if (mode == BoneScaleMode::AlongBone) {
          EXPECT_NEAR((A * perp).norm(), 1.0, 1e-9);  // width kept
        }
        EXPECT_GT(A.determinant(), 0);  // no mirroring
      }
    }
  }
}

TEST(BoneTransforms, SamePoseGivesIdentity) {
  const Skeleton s = makeSkeleton(pts({{3, 4}, {10, 2}, {20, 9}}), {{0, 1}, {1, 2}});
  for (BoneScaleMode mode : {BoneScaleMode::Uniform, BoneScaleMode::AlongBone, BoneScaleMode::None}) {
    const auto T = boneTransforms(s.joints, s.joints, s.bones, mode);
    Eigen::Matrix<double, 2, 3> I;
    I << 1, 0, 0, 0, 1, 0;
    for (const auto& t : T) EXPECT_LT((t - I).cwiseAbs().maxCoeff(), 1e-12);
  }
}
