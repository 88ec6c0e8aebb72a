// Mean value coordinates: linear precision on convex and concave polygons,
// the on-vertex / on-edge cases, and moving points inside a polygon.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "sketchanim/geometry/mvc.h"
#include "test_util.h"

using namespace sketchanim;

namespace {

Eigen::MatrixX2d polygonOf(std::initializer_list<std::pair<double, double>> pts) {
  Eigen::MatrixX2d p(static_cast<int>(pts.size()), 2);
  int i = 0;
  for (auto [x, y] : pts) p.row(i++) << x, y;
  return p;
}

// A convex hexagon (positive shoelace area).
Eigen::MatrixX2d hexagon() {
  Eigen::MatrixX2d p(6, 2);
  for (int i = 0; i < 6; ++i) p.row(i) << 50 + 40 * std::cos(i * M_PI / 3 + 0.2), 60 + 30 * std::sin(i * M_PI / 3 + 0.2);
  return p;
}

// A U shape: two arms joined at the bottom (y down: larger y is lower).
Eigen::MatrixX2d uShape() {
  return polygonOf({{0, 0}, {30, 0}, {30, 70}, {70, 70}, {70, 0}, {100, 0}, {100, 100}, {0, 100}});
}

double area(const Eigen::MatrixX2d& p) {
  double a = 0;
  for (int i = 0; i < p.rows(); ++i) {
    const int j = (i + 1) % p.rows();
    a += p(i, 0) * p(j, 1) - p(j, 0) * p(i, 1);
  }
  return 0.5 * a;
}

void expectLinearPrecision(const Eigen::MatrixX2d& poly, const Eigen::Vector2d& x) {
  const Eigen::VectorXd w = meanValueCoordinates(poly, x);
  ASSERT_EQ(w.size(), poly.rows());
  EXPECT_NEAR(w.sum(), 1.0, 1e-10);
  const Eigen::Vector2d r = poly.transpose() * w;
  EXPECT_NEAR(r.x(), x.x(), 1e-8);
  EXPECT_NEAR(r.y(), x.y(), 1e-8);
}

}  // namespace

TEST(Mvc, PolygonsHavePositiveArea) {
  EXPECT_GT(area(hexagon()), 0);
  EXPECT_GT(area(uShape()), 0);
}

TEST(Mvc, ConvexReproducesLinearFunctionsWithPositiveWeights) {
  const Eigen::MatrixX2d poly = hexagon();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(10, 90), uy(30, 90);
  int tested = 0;
  while (tested < 50) {
    const Eigen::Vector2d x(ux(rng), uy(rng));
    if (!insidePolygon(poly, x)) continue;
    ++tested;
    expectLinearPrecision(poly, x);
    EXPECT_GE(meanValueCoordinates(poly, x).minCoeff(), -1e-12);
  }
}

TEST(Mvc, ConcaveReproducesLinearFunctionsAndHasNegativeWeights) {
  const Eigen::MatrixX2d poly = uShape();
  bool sawNegative = false;
  for (double y = 2.5; y < 100; y += 5)
    for (double x = 2.5; x < 100; x += 5) {
      const Eigen::Vector2d p(x, y);
      if (!insidePolygon(poly, p)) continue;
      expectLinearPrecision(poly, p);
      if (meanValueCoordinates(poly, p).minCoeff() < -1e-6) sawNegative = true;
    }
  EXPECT_TRUE(sawNegative) << "MVC of a U shape should have negative weights somewhere";
}

TEST(Mvc, OnVertexAndOnEdge) {
  const Eigen::MatrixX2d poly = uShape();
  Eigen::VectorXd w = meanValueCoordinates(poly, Eigen::Vector2d(100, 100));
  EXPECT_DOUBLE_EQ(w(6), 1.0);
  EXPECT_DOUBLE_EQ(w.cwiseAbs().sum(), 1.0);
  // Three quarters of the way along edge 6 -> 7 ((100,100) to (0,100)).
  w = meanValueCoordinates(poly, Eigen::Vector2d(25, 100));
  EXPECT_NEAR(w(6), 0.25, 1e-12);
  EXPECT_NEAR(w(7), 0.75, 1e-12);
  EXPECT_NEAR(w.cwiseAbs().sum(), 1.0, 1e-12);
  // Just inside an edge the weights stay finite and linearly precise.
  expectLinearPrecision(poly, Eigen::Vector2d(25, 100 - 1e-7));
  expectLinearPrecision(poly, Eigen::Vector2d(30 - 1e-9, 35));
}

TEST(Mvc, WeightsMatrixMatchesSinglePoints) {
  const Eigen::MatrixX2d poly = hexagon();
  Eigen::MatrixX2d pts(2, 2);
  pts << 50, 60, 40, 70;
  const Eigen::MatrixXd W = meanValueWeights(poly, pts);
  ASSERT_EQ(W.rows(), 2);
  ASSERT_EQ(W.cols(), 6);
  EXPECT_TRUE(W.row(1).transpose().isApprox(meanValueCoordinates(poly, Eigen::Vector2d(40, 70))));
}

TEST(Mvc, InsideTestAndClosestPoint) {
  const Eigen::MatrixX2d poly = uShape();
  EXPECT_TRUE(insidePolygon(poly, Eigen::Vector2d(10, 10)));
  EXPECT_FALSE(insidePolygon(poly, Eigen::Vector2d(50, 30)));  // the gap between the arms
  EXPECT_FALSE(insidePolygon(poly, Eigen::Vector2d(-1, 50)));
  const BoundaryPoint bp = closestBoundaryPoint(poly, Eigen::Vector2d(50, 30));
  EXPECT_NEAR(bp.distance, 20.0, 1e-12);
  EXPECT_NEAR(bp.point.x(), 30.0, 1e-12);  // (30, 30) on edge 1 and (70, 30) on edge 3 tie: lower edge wins
}

TEST(Mvc, MoveInsideSmallOffsetAndRidge) {
  // A 200 x 20 bar: its medial ridge is y = 10.
  const Eigen::MatrixX2d bar = polygonOf({{0, 0}, {200, 0}, {200, 20}, {0, 20}});
  ASSERT_GT(area(bar), 0);
  MovedPoint m = moveInside(bar, Eigen::Vector2d(100, 5));
  EXPECT_FALSE(m.moved);
  EXPECT_EQ(m.point, Eigen::Vector2d(100, 5));

  m = moveInside(bar, Eigen::Vector2d(100, -7));
  EXPECT_TRUE(m.moved);
  EXPECT_NEAR(m.point.x(), 100, 1e-9);
  EXPECT_NEAR(m.point.y(), 0.5, 1e-9);
  EXPECT_TRUE(insidePolygon(bar, m.point));

  MoveInsideOptions o;
  o.toRidge = true;
  o.maxDepth = 50;
  m = moveInside(bar, Eigen::Vector2d(100, 30), o);
  EXPECT_TRUE(m.moved);
  EXPECT_NEAR(m.point.x(), 100, 1e-9);
  EXPECT_NEAR(m.point.y(), 10, 0.6);
  // Capped by maxDepth.
  o.maxDepth = 3;
  m = moveInside(bar, Eigen::Vector2d(100, 30), o);
  EXPECT_GE(m.point.y(), 17 - 1e-9);
  EXPECT_LE(m.point.y(), 19.5 + 1e-9);
}

TEST(MoveInsideOptions, CheckNamesTheFieldAndTheValue) {
  using sketchanim::testing::invalidArgumentMessage;
  EXPECT_EQ(invalidArgumentMessage([] { MoveInsideOptions{}.check(); }), "");
  MoveInsideOptions o;
  o.depth = -1;
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "MoveInsideOptions::depth must be finite and >= 0 (got -1)");
  o = {};
  o.maxDepth = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "MoveInsideOptions::maxDepth must be finite and >= 0 (got nan)");
  Eigen::MatrixX2d square(4, 2);
  square << 0, 0, 10, 0, 10, 10, 0, 10;
  EXPECT_THROW(moveInside(square, Eigen::Vector2d(20, 5), o), std::invalid_argument);
}
