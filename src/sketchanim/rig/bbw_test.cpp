// Bounded biharmonic weights: analytic cases, the libigl golden case stick_s
// (tests/data/bbw, a copy of the public reference data), property checks,
// serial == parallel, and the `weights` command.
#include "sketchanim/rig/bbw.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "test_util.h"

namespace sketchanim {
namespace {

namespace fs = std::filesystem;
using testing::readFile;
using testing::runCli;
using testing::writeFile;

// From CMake, not __FILE__ (a compiler cache may make __FILE__ relative).
fs::path dataDir() { return fs::path(SKETCHANIM_TEST_DATA) / "bbw"; }

Eigen::MatrixXd readMatrix(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::vector<double> row;
    double v;
    while (ss >> v) row.push_back(v);
    if (!row.empty()) rows.push_back(row);
  }
  Eigen::MatrixXd m(rows.size(), rows.empty() ? 0 : rows[0].size());
  for (size_t i = 0; i < rows.size(); ++i)
    for (size_t j = 0; j < rows[i].size(); ++j) m(i, j) = rows[i][j];
  return m;
}

struct Case {
  Eigen::MatrixX2d V, C;
  Eigen::MatrixX3i F;
  Eigen::MatrixX2i BE;
};

Case stickS() {
  Case c;
  c.V = readMatrix(dataDir() / "stick_s.V.txt");
  c.F = readMatrix(dataDir() / "stick_s.F.txt").cast<int>();
  c.C = readMatrix(dataDir() / "stick_s.C.txt");
  c.BE = readMatrix(dataDir() / "stick_s.BE.txt").cast<int>();
  return c;
}

/// A regular grid triangulation of [x0,x1] x [y0,y1] with nx by ny cells,
/// counter-clockwise (positive area) triangles.
void gridMesh(double x0, double x1, double y0, double y1, int nx, int ny, Eigen::MatrixX2d& V,
              Eigen::MatrixX3i& F) {
  V.resize((nx + 1) * (ny + 1), 2);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      V.row(j * (nx + 1) + i) << x0 + (x1 - x0) * i / nx, y0 + (y1 - y0) * j / ny;
  F.resize(2 * nx * ny, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      // Alternate the diagonal so the mesh is symmetric on average.
      if ((i + j) % 2 == 0) {
        F.row(f++) << a, b, d;
        F.row(f++) << a, d, c;
      } else {
        F.row(f++) << a, b, c;
        F.row(f++) << b, d, c;
      }
    }
}

void expectProperties(const BbwResult& r, const Eigen::MatrixX2d& V, const Eigen::MatrixX2d& C,
                      const Eigen::MatrixX2i& BE) {
  ASSERT_EQ(r.W.rows(), V.rows());
  ASSERT_EQ(r.W.cols(), BE.rows());
  EXPECT_GE(r.W.minCoeff(), 0.0);
  EXPECT_LE(r.W.maxCoeff(), 1.0);
  for (Eigen::Index i = 0; i < V.rows(); ++i) EXPECT_NEAR(r.W.row(i).sum(), 1.0, 1e-12) << "row " << i;
  std::string problem;
  BbwHandles h = boneHandles(V, C, BE, 1e-7, &problem);
  EXPECT_EQ(problem, "");
  for (Eigen::Index k = 0; k < h.vertices.size(); ++k)
    for (Eigen::Index b = 0; b < BE.rows(); ++b)
      EXPECT_NEAR(r.W(h.vertices(k), b), h.values(k, b), 1e-15) << "handle " << h.vertices(k);
}

TEST(Bbw, LaplacianAndMassOnGrid) {
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(0, 3, 0, 2, 6, 4, V, F);
  Eigen::SparseMatrix<double> L = cotangentLaplacian(V, F);
  Eigen::VectorXd ones = Eigen::VectorXd::Ones(V.rows());
  EXPECT_LT((L * ones).cwiseAbs().maxCoeff(), 1e-12);
  // L reproduces linear functions at interior vertices.
  Eigen::VectorXd x = V.col(0);
  Eigen::VectorXd lx = L * x;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (V(i, 0) > 0 && V(i, 0) < 3 && V(i, 1) > 0 && V(i, 1) < 2) {
      EXPECT_NEAR(lx(i), 0.0, 1e-12);
    }
  EXPECT_LT((Eigen::MatrixXd(L) - Eigen::MatrixXd(L).transpose()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_NEAR(voronoiMass(V, F).sum(), 6.0, 1e-12);
}

TEST(Bbw, MassOfObtuseTriangleSplitsHalfQuarterQuarter) {
  Eigen::MatrixX2d V(3, 2);
  V << 0, 0, 4, 0, 2, 0.5;  // obtuse at vertex 2, area 1
  Eigen::MatrixX3i F(1, 3);
  F << 0, 1, 2;
  Eigen::VectorXd m = voronoiMass(V, F);
  EXPECT_NEAR(m(0), 0.25, 1e-12);
  EXPECT_NEAR(m(1), 0.25, 1e-12);
  EXPECT_NEAR(m(2), 0.5, 1e-12);
}

TEST(Bbw, OneBoneGivesWeightOneEverywhere) {
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(0, 10, 0, 4, 10, 4, V, F);
  Eigen::MatrixX2d C(2, 2);
  C << 2, 2, 8, 2;
  Eigen::MatrixX2i BE(1, 2);
  BE << 0, 1;
  BbwResult r = boundedBiharmonicWeights(V, F, C, BE);
  ASSERT_EQ(r.status, BbwStatus::Converged) << r.message;
  EXPECT_LT((r.W.array() - 1.0).abs().maxCoeff(), 1e-12);
}

TEST(Bbw, TwoBoneChainOnStripIsMonotoneAndSumsToOne) {
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(0, 40, 0, 8, 40, 8, V, F);
  Eigen::MatrixX2d C(3, 2);
  C << 4, 4, 20, 4, 36, 4;
  Eigen::MatrixX2i BE(2, 2);
  BE << 0, 1, 1, 2;
  BbwResult r = boundedBiharmonicWeights(V, F, C, BE);
  ASSERT_EQ(r.status, BbwStatus::Converged) << r.message;
  expectProperties(r, V, C, BE);
  // Along every row of the grid, bone 0's weight does not increase with x.
  for (int j = 0; j <= 8; ++j)
    for (int i = 0; i < 40; ++i) {
      int a = j * 41 + i;
      EXPECT_GE(r.W(a, 0), r.W(a + 1, 0) - 1e-9) << "row " << j << " col " << i;
    }
  // Left of the chain bone 0 owns everything, right of it bone 1.
  EXPECT_NEAR(r.W(4 * 41 + 0, 0), 1.0, 1e-9);
  EXPECT_NEAR(r.W(4 * 41 + 40, 1), 1.0, 1e-9);
  // The shared joint (20,4) is 1/2 each.
  EXPECT_NEAR(r.W(4 * 41 + 20, 0), 0.5, 1e-15);
  // Mirror symmetry of the setup: w0(x) = w1(40 - x) on the centre row
  // (exact up to the grid's alternating diagonals, which are symmetric here).
  for (int i = 0; i <= 40; ++i) EXPECT_NEAR(r.W(4 * 41 + i, 0), r.W(4 * 41 + 40 - i, 1), 1e-6);
}

TEST(Bbw, GoldenStickSmallMatchesLibigl) {
  Case c = stickS();
  Eigen::MatrixXd ref = readMatrix(dataDir() / "stick_s.W.txt");
  BbwResult r = boundedBiharmonicWeights(c.V, c.F, c.C, c.BE);
  ASSERT_EQ(r.status, BbwStatus::Converged) << r.message;
  ASSERT_EQ(r.W.rows(), ref.rows());
  ASSERT_EQ(r.W.cols(), ref.cols());
  EXPECT_LT((r.W - ref).cwiseAbs().maxCoeff(), 1e-6);
  expectProperties(r, c.V, c.C, c.BE);
  // Each joint's vertex (JV) is a handle: its weights are 1/k on its k bones.
  Eigen::MatrixXd jv = readMatrix(dataDir() / "stick_s.JV.txt");
  for (Eigen::Index j = 0; j < jv.size(); ++j) {
    int k = 0;
    for (Eigen::Index b = 0; b < c.BE.rows(); ++b) k += (c.BE(b, 0) == j) + (c.BE(b, 1) == j);
    for (Eigen::Index b = 0; b < c.BE.rows(); ++b) {
      bool on = c.BE(b, 0) == j || c.BE(b, 1) == j;
      EXPECT_DOUBLE_EQ(r.W(static_cast<int>(jv(j)), b), on ? 1.0 / k : 0.0);
    }
  }
  for (int it : r.iterations) EXPECT_LE(it, 20);
}

TEST(Bbw, SerialEqualsParallelAndPrecomputeIsReusable) {
  Case c = stickS();
  std::string problem;
  BbwHandles h = boneHandles(c.V, c.C, c.BE, 1e-7, &problem);
  ASSERT_EQ(problem, "");
  BbwSolver solver;
  ASSERT_EQ(solver.precompute(c.V, c.F, h.vertices), BbwStatus::Converged) << solver.message();
  BbwOptions one, two;
  one.threads = 1;
  two.threads = 2;
  BbwResult a = solver.solve(h.values, one);
  BbwResult b = solver.solve(h.values, two);
  ASSERT_EQ(a.status, BbwStatus::Converged);
  EXPECT_TRUE(a.W == b.W);  // bitwise equal
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(Bbw, MaxIterationsIsReported) {
  Case c = stickS();
  BbwOptions opt;
  opt.maxIterations = 1;
  BbwResult r = boundedBiharmonicWeights(c.V, c.F, c.C, c.BE, opt);
  EXPECT_EQ(r.status, BbwStatus::MaxIterations);
  EXPECT_FALSE(r.message.empty());
  EXPECT_GE(r.W.minCoeff(), 0.0);  // still a usable, normalised result
  EXPECT_NEAR(r.W.row(0).sum(), 1.0, 1e-12);
}

TEST(Bbw, BadInputIsAnErrorStatus) {
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  gridMesh(0, 4, 0, 4, 4, 4, V, F);
  Eigen::MatrixX2d C(2, 2);
  C << 0.5, 0.5, 0.7, 0.6;  // a bone between grid vertices: no handle
  Eigen::MatrixX2i BE(1, 2);
  BE << 0, 1;
  BbwResult r = boundedBiharmonicWeights(V, F, C, BE);
  EXPECT_EQ(r.status, BbwStatus::Error);
  EXPECT_NE(r.message.find("bone 0"), std::string::npos);

  Eigen::MatrixX3i flipped = F;
  flipped.col(1).swap(flipped.col(2));
  C << 0, 0, 4, 4;
  r = boundedBiharmonicWeights(V, flipped, C, BE);
  EXPECT_EQ(r.status, BbwStatus::Error);
  EXPECT_NE(r.message.find("non-positive area"), std::string::npos);
}

// --- the `weights` command ---------------------------------------------------

TEST(BbwCli, WritesWeightsMatchingTheLibraryExactly) {
  fs::path dir = testing::freshTempDir();
  fs::path out = dir / "W.txt";
  auto r = runCli({"weights", "--vertices", (dataDir() / "stick_s.V.txt").string(), "--faces",
                   (dataDir() / "stick_s.F.txt").string(), "--joints", (dataDir() / "stick_s.C.txt").string(),
                   "--bones", (dataDir() / "stick_s.BE.txt").string(), "--out", out.string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  Eigen::MatrixXd w = readMatrix(out);
  Case c = stickS();
  BbwResult lib = boundedBiharmonicWeights(c.V, c.F, c.C, c.BE);
  ASSERT_EQ(w.rows(), lib.W.rows());
  EXPECT_TRUE(w == lib.W);  // %.17g round-trips exactly
  EXPECT_LT((w - readMatrix(dataDir() / "stick_s.W.txt")).cwiseAbs().maxCoeff(), 1e-6);
  // No temporary files are left behind.
  EXPECT_EQ(testing::listDir(dir), std::vector<std::string>{"W.txt"});
}

class BbwCliBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = testing::freshTempDir();
    writeFile(dir / "V.txt", "0 0\n2 0\n2 2\n0 2\n1 1\n");
    writeFile(dir / "F.txt", "0 1 4\n1 2 4\n2 3 4\n3 0 4\n");
    writeFile(dir / "C.txt", "0 0\n1 1\n");
    writeFile(dir / "BE.txt", "0 1\n");
  }
  testing::CliResult run() {
    return runCli({"weights", "--vertices", (dir / "V.txt").string(), "--faces", (dir / "F.txt").string(),
                   "--joints", (dir / "C.txt").string(), "--bones", (dir / "BE.txt").string(), "--out",
                   (dir / "W.txt").string()});
  }
  void expectRefused(const std::string& file, const std::string& what) {
    auto r = run();
    EXPECT_EQ(r.exitCode, 1) << r.err;
    EXPECT_NE(r.err.find((dir / file).string()), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "W.txt"));
  }
  fs::path dir;
};

TEST_F(BbwCliBadInput, GoodSmallCaseWorks) {
  auto r = run();
  ASSERT_EQ(r.exitCode, 0) << r.err;
  Eigen::MatrixXd w = readMatrix(dir / "W.txt");
  ASSERT_EQ(w.rows(), 5);
  EXPECT_TRUE((w.array() == 1.0).all());
}

TEST_F(BbwCliBadInput, BadNumber) {
  writeFile(dir / "V.txt", "0 0\n2 0\n2 2x\n0 2\n1 1\n");
  expectRefused("V.txt", "line 3");
}

TEST_F(BbwCliBadInput, IndexOutOfRange) {
  writeFile(dir / "F.txt", "0 1 4\n1 2 4\n2 3 5\n3 0 4\n");
  expectRefused("F.txt", "line 3");
}

TEST_F(BbwCliBadInput, WrongColumnCount) {
  writeFile(dir / "BE.txt", "0 1 1\n");
  expectRefused("BE.txt", "expected 2 values");
}

TEST_F(BbwCliBadInput, NonFiniteNumber) {
  writeFile(dir / "C.txt", "0 0\nnan 1\n");
  expectRefused("C.txt", "line 2");
}

TEST_F(BbwCliBadInput, ClockwiseTriangle) {
  writeFile(dir / "F.txt", "0 4 1\n1 2 4\n2 3 4\n3 0 4\n");
  expectRefused("F.txt", "line 1");
}

}  // namespace
}  // namespace sketchanim
