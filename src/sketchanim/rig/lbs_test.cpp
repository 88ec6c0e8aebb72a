// Linear blend skinning.
#include "sketchanim/rig/lbs.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace sketchanim;

namespace {

using T23 = Eigen::Matrix<double, 2, 3>;

T23 rigid(double angle, double tx, double ty) {
  T23 t;
  t << std::cos(angle), -std::sin(angle), tx, std::sin(angle), std::cos(angle), ty;
  return t;
}

// A grid of vertices on [0, 100] x [0, 40] and smooth random-ish weights.
struct Stand {
  Eigen::MatrixX2d V;
  Eigen::MatrixXd W;
  Stand(int nb, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    V.resize(11 * 5, 2);
    W.resize(11 * 5, nb);
    int k = 0;
    for (int i = 0; i <= 10; ++i)
      for (int j = 0; j <= 4; ++j, ++k) {
        V.row(k) << 10 * i, 10 * j;
        for (int b = 0; b < nb; ++b) W(k, b) = std::pow(u(rng), 4);  // many tiny weights
        W.row(k) /= W.row(k).sum();
      }
  }
};

Eigen::MatrixX2d denseLbs(const Eigen::MatrixX2d& V, const Eigen::MatrixXd& W, const std::vector<T23>& T) {
  Eigen::MatrixX2d out = Eigen::MatrixX2d::Zero(V.rows(), 2);
  for (int v = 0; v < V.rows(); ++v)
    for (int b = 0; b < W.cols(); ++b)
      out.row(v) += W(v, b) * (T[b] * Eigen::Vector3d(V(v, 0), V(v, 1), 1)).transpose();
  return out;
}

}  // namespace

TEST(Lbs, IdentityTransformsGiveRest) {
  Stand st(5, 1);
  LbsDeformer d(st.V, st.W);
  std::vector<T23> T(5, rigid(0, 0, 0));
  Eigen::MatrixX2d out;
  d.deform(T, out);
  EXPECT_LT((out - st.V).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Lbs, SingleBoneRigidRotationIsExact) {
  Stand st(1, 2);
  LbsDeformer d(st.V, Eigen::MatrixXd::Ones(st.V.rows(), 1));
  const T23 t = rigid(0.7, 12, -5);
  Eigen::MatrixX2d out;
  d.deform({t}, out);
  for (int v = 0; v < st.V.rows(); ++v) {
    const Eigen::Vector2d want = t * Eigen::Vector3d(st.V(v, 0), st.V(v, 1), 1);
    EXPECT_LT((out.row(v).transpose() - want).norm(), 1e-12);
  }
}

TEST(Lbs, PartitionOfUnityKeepsCommonTransforms) {
  // Every bone moving the same way moves every vertex that way, also after
  // the small weights have been dropped and the rest renormalised.
  Stand st(15, 3);
  LbsOptions opt;
  opt.weightEpsilon = 0.05;
  LbsDeformer d(st.V, st.W, opt);
  EXPECT_LT(d.nonZeros(), st.V.rows() * 15);  // sparsity used
  const T23 t = rigid(-1.1, 3, 40);
  Eigen::MatrixX2d out;
  d.deform(std::vector<T23>(15, t), out);
  for (int v = 0; v < st.V.rows(); ++v) {
    const Eigen::Vector2d want = t * Eigen::Vector3d(st.V(v, 0), st.V(v, 1), 1);
    EXPECT_LT((out.row(v).transpose() - want).norm(), 1e-9);
  }
  const Eigen::VectorXd ones = d.blend(Eigen::VectorXd::Constant(15, 3.5));
  EXPECT_LT((ones.array() - 3.5).abs().maxCoeff(), 1e-12);
}

TEST(Lbs, MatchesDenseFormulaWithoutEpsilon) {
  Stand st(6, 4);
  LbsOptions opt;
  opt.weightEpsilon = 0;
  LbsDeformer d(st.V, st.W, opt);
  std::vector<T23> T;
  for (int b = 0; b < 6; ++b) {
    T23 t = rigid(0.3 * b, b, -2.0 * b);
    t.leftCols<2>() *= 1 + 0.1 * b;
    T.push_back(t);
  }
  Eigen::MatrixX2d out;
  d.deform(T, out);
  EXPECT_LT((out - denseLbs(st.V, st.W, T)).cwiseAbs().maxCoeff(), 1e-9);
  // With the default epsilon the result stays close.
  LbsDeformer dd(st.V, st.W);
  Eigen::MatrixX2d out2;
  dd.deform(T, out2);
  EXPECT_LT((out2 - out).cwiseAbs().maxCoeff(), 0.05);
}

TEST(Lbs, VertexWithOnlyTinyWeightsKeepsItsLargest) {
  Eigen::MatrixX2d V(1, 2);
  V << 1, 2;
  Eigen::MatrixXd W(1, 3);
  W << 1e-6, 3e-6, 2e-6;
  LbsDeformer d(V, W);
  EXPECT_EQ(d.nonZeros(), 1);
  Eigen::MatrixX2d out;
  d.deform({rigid(0, 0, 0), rigid(0, 5, 0), rigid(0, 0, 9)}, out);
  EXPECT_NEAR(out(0, 0), 6, 1e-12);
  EXPECT_NEAR(out(0, 1), 2, 1e-12);
}

TEST(Lbs, BadSizesThrow) {
  Stand st(3, 5);
  EXPECT_THROW(LbsDeformer(st.V, Eigen::MatrixXd::Ones(3, 3)), std::invalid_argument);
  LbsDeformer d(st.V, st.W);
  Eigen::MatrixX2d out;
  EXPECT_THROW(d.deform({rigid(0, 0, 0)}, out), std::invalid_argument);
}
