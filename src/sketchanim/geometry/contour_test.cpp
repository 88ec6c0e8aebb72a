// Tests of the boundary stage: orientation, spacing, simplicity, accuracy on
// shapes with known outlines, and the polygon queries.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "sketchanim/geometry/contour.h"
#include "test_util.h"

namespace sketchanim {
namespace {

Eigen::MatrixX2d poly(std::initializer_list<std::pair<double, double>> pts) {
  Eigen::MatrixX2d P(static_cast<Eigen::Index>(pts.size()), 2);
  Eigen::Index k = 0;
  for (auto [x, y] : pts) P.row(k++) << x, y;
  return P;
}

void expectEvenSpacing(const Eigen::MatrixX2d& P, double d, double tolerance) {
  const Eigen::Index n = P.rows();
  for (Eigen::Index k = 0; k < n; ++k) {
    double s = (P.row((k + 1) % n) - P.row(k)).norm();
    EXPECT_NEAR(s, d, tolerance * d) << "edge " << k;
  }
}

TEST(Contour, CircleIsAccurateEvenAndPositive) {
  const double r = 60, cx = 120, cy = 100;
  cv::Mat mask = cv::Mat::zeros(220, 260, CV_8UC1);
  cv::circle(mask, cv::Point(120, 100), 60, cv::Scalar(255), cv::FILLED, cv::LINE_8);
  ContourResult res = traceBoundary(mask);
  ASSERT_EQ(res.status, ContourStatus::Ok);
  const Eigen::MatrixX2d& P = res.polygon;
  EXPECT_GE(P.rows(), 150);
  EXPECT_LE(P.rows(), 400);
  // Pixel (x, y) covers [x, x+1] x [y, y+1]: the disc's centre is at (cx+0.5, cy+0.5).
  for (Eigen::Index k = 0; k < P.rows(); ++k) {
    double dist = std::hypot(P(k, 0) - (cx + 0.5), P(k, 1) - (cy + 0.5));
    EXPECT_NEAR(dist, r, 1.0) << "point " << k;
  }
  expectEvenSpacing(P, res.spacing, 0.10);
  EXPECT_GT(signedArea(P), 0);
  EXPECT_NEAR(signedArea(P), M_PI * r * r, 0.02 * M_PI * r * r);
  EXPECT_TRUE(isSimplePolygon(P));
}

TEST(Contour, ExplicitSpacingIsHonoured) {
  cv::Mat mask = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::ellipse(mask, cv::Point(100, 100), cv::Size(70, 40), 30, 0, 360, cv::Scalar(255), cv::FILLED);
  ContourOptions opt;
  opt.spacing = 5;
  ContourResult res = traceBoundary(mask, opt);
  ASSERT_EQ(res.status, ContourStatus::Ok);
  EXPECT_NEAR(res.spacing, 5.0, 0.5);
  expectEvenSpacing(res.polygon, 5.0, 0.10);
  EXPECT_TRUE(isSimplePolygon(res.polygon));
}

TEST(Contour, RectangleEdgesLieOnPixelEdges) {
  // Columns 40..119 and rows 30..89 are inside: edges at x = 40, 120 and y = 30, 90.
  cv::Mat mask = cv::Mat::zeros(150, 170, CV_8UC1);
  mask(cv::Rect(40, 30, 80, 60)).setTo(255);
  ContourResult res = traceBoundary(mask);
  ASSERT_EQ(res.status, ContourStatus::Ok);
  const Eigen::MatrixX2d& P = res.polygon;
  EXPECT_NEAR(P.col(0).minCoeff(), 40, 0.75);
  EXPECT_NEAR(P.col(0).maxCoeff(), 120, 0.75);
  EXPECT_NEAR(P.col(1).minCoeff(), 30, 0.75);
  EXPECT_NEAR(P.col(1).maxCoeff(), 90, 0.75);
  EXPECT_NEAR(signedArea(P), 80 * 60, 0.03 * 80 * 60);
  EXPECT_TRUE(isSimplePolygon(P));
}

TEST(Contour, ShapeTouchingTheBorderIsTracedWhole) {
  cv::Mat mask(64, 80, CV_8UC1, cv::Scalar(255));
  ContourResult res = traceBoundary(mask);
  ASSERT_EQ(res.status, ContourStatus::Ok);
  EXPECT_NEAR(res.polygon.col(0).minCoeff(), 0, 0.75);
  EXPECT_NEAR(res.polygon.col(0).maxCoeff(), 80, 0.75);
  EXPECT_GT(signedArea(res.polygon), 0.97 * 64 * 80);
}

TEST(Contour, ThinAndJaggedShapesGiveSimplePolygons) {
  cv::Mat mask = cv::Mat::zeros(240, 240, CV_8UC1);
  // A body with one-pixel whiskers, a narrow slit and a comb.
  cv::circle(mask, cv::Point(120, 120), 50, cv::Scalar(255), cv::FILLED);
  cv::line(mask, cv::Point(170, 120), cv::Point(230, 100), cv::Scalar(255), 1);
  cv::line(mask, cv::Point(70, 120), cv::Point(10, 140), cv::Scalar(255), 1);
  cv::rectangle(mask, cv::Rect(119, 60, 2, 60), cv::Scalar(0), cv::FILLED);  // slit from the top
  for (int x = 80; x < 160; x += 6) cv::rectangle(mask, cv::Rect(x, 165, 2, 40), cv::Scalar(255), cv::FILLED);
  for (double d : {0.0, 1.0, 3.0, 8.0}) {
    ContourOptions opt;
    opt.spacing = d;
    ContourResult res = traceBoundary(mask, opt);
    ASSERT_EQ(res.status, ContourStatus::Ok);
    EXPECT_TRUE(isSimplePolygon(res.polygon)) << "spacing " << d;
    EXPECT_GT(signedArea(res.polygon), 0) << "spacing " << d;
  }
}

TEST(Contour, HolesAreFilledSoOnlyTheOuterEdgeCounts) {
  cv::Mat mask = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::circle(mask, cv::Point(100, 100), 70, cv::Scalar(255), cv::FILLED);
  cv::circle(mask, cv::Point(100, 100), 40, cv::Scalar(0), cv::FILLED);
  ContourResult res = traceBoundary(mask);
  ASSERT_EQ(res.status, ContourStatus::Ok);
  EXPECT_TRUE(pointInPolygon(res.polygon, Eigen::Vector2d(100.5, 100.5)));
  EXPECT_NEAR(signedArea(res.polygon), M_PI * 70 * 70, 0.02 * M_PI * 70 * 70);
}

TEST(Contour, DetachedPartIsBridgedIntoOnePolygon) {
  cv::Mat mask = cv::Mat::zeros(200, 260, CV_8UC1);
  cv::circle(mask, cv::Point(90, 100), 60, cv::Scalar(255), cv::FILLED);
  cv::circle(mask, cv::Point(185, 100), 20, cv::Scalar(255), cv::FILLED);  // a ball 15 px away
  cv::circle(mask, cv::Point(250, 10), 1, cv::Scalar(255), cv::FILLED);    // a speck: dropped
  ContourResult res = traceBoundary(mask);
  ASSERT_EQ(res.status, ContourStatus::Ok);
  EXPECT_EQ(res.bridgedComponents, 1);
  EXPECT_EQ(res.droppedComponents, 1);
  EXPECT_TRUE(pointInPolygon(res.polygon, Eigen::Vector2d(90.5, 100.5)));
  EXPECT_TRUE(pointInPolygon(res.polygon, Eigen::Vector2d(185.5, 100.5)));
  EXPECT_FALSE(pointInPolygon(res.polygon, Eigen::Vector2d(250.5, 10.5)));
  EXPECT_TRUE(isSimplePolygon(res.polygon));

  ContourOptions off;
  off.bridgeComponents = false;
  ContourResult only = traceBoundary(mask, off);
  EXPECT_FALSE(pointInPolygon(only.polygon, Eigen::Vector2d(185.5, 100.5)));
  EXPECT_EQ(only.droppedComponents, 2);
}

TEST(Contour, EmptyMaskReportsStatus) {
  ContourResult res = traceBoundary(cv::Mat::zeros(50, 50, CV_8UC1));
  EXPECT_EQ(res.status, ContourStatus::EmptyMask);
  EXPECT_EQ(res.polygon.rows(), 0);
  EXPECT_EQ(boundaryPolygon(cv::Mat()).rows(), 0);
}

TEST(Contour, TinyMaskIsHandled) {
  cv::Mat mask = cv::Mat::zeros(20, 20, CV_8UC1);
  mask.at<uchar>(5, 5) = 255;
  ContourResult res = traceBoundary(mask);
  // One pixel: either a tiny positive polygon or TooSmall, never a crash or a bad orientation.
  if (res.status == ContourStatus::Ok) EXPECT_GT(signedArea(res.polygon), 0);
  else EXPECT_EQ(res.polygon.rows(), 0);
}

TEST(Polygon, SquareQueries) {
  Eigen::MatrixX2d sq = poly({{0, 0}, {2, 0}, {2, 2}, {0, 2}});
  EXPECT_DOUBLE_EQ(signedArea(sq), 4.0);
  EXPECT_DOUBLE_EQ(signedArea(sq.colwise().reverse()), -4.0);
  EXPECT_DOUBLE_EQ(perimeter(sq), 8.0);
  EXPECT_TRUE(pointInPolygon(sq, {1, 1}));
  EXPECT_FALSE(pointInPolygon(sq, {3, 1}));
  EXPECT_FALSE(pointInPolygon(sq, {1, -0.5}));
  EXPECT_DOUBLE_EQ(distanceToPolygon(sq, {1, 1}), 1.0);
  EXPECT_DOUBLE_EQ(distanceToPolygon(sq, {5, 2}), 3.0);
  EXPECT_NEAR(distanceToPolygon(sq, {3, 3}), std::sqrt(2.0), 1e-12);
  EXPECT_DOUBLE_EQ(signedDistanceToPolygon(sq, {1, 0.5}), -0.5);
  EXPECT_DOUBLE_EQ(signedDistanceToPolygon(sq, {1, -0.5}), 0.5);
  Eigen::Vector2d c = closestPointOnPolygon(sq, {1, 3});
  EXPECT_NEAR(c.x(), 1, 1e-12);
  EXPECT_NEAR(c.y(), 2, 1e-12);
  EXPECT_TRUE(isSimplePolygon(sq));
}

TEST(Polygon, NonConvexPointInPolygon) {
  // A "U": the notch between the arms is outside.
  Eigen::MatrixX2d u = poly({{0, 0}, {3, 0}, {3, 3}, {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}});
  EXPECT_GT(signedArea(u), 0);
  EXPECT_TRUE(pointInPolygon(u, {0.5, 2.5}));
  EXPECT_TRUE(pointInPolygon(u, {2.5, 2.5}));
  EXPECT_FALSE(pointInPolygon(u, {1.5, 2.5}));
  EXPECT_TRUE(pointInPolygon(u, {1.5, 0.5}));
}

TEST(Polygon, BowTieLoopIsCutAway) {
  // A square whose last two corners are swapped: edges 1 and 3 cross at (1, 1).
  Eigen::MatrixX2d bow = poly({{0, 0}, {2, 0}, {0, 2}, {2, 2}});
  EXPECT_FALSE(isSimplePolygon(bow));
  int removed = 0;
  Eigen::MatrixX2d fixed = removeSelfIntersections(bow, &removed);
  EXPECT_EQ(removed, 1);
  EXPECT_TRUE(isSimplePolygon(fixed));
  EXPECT_NEAR(std::abs(signedArea(fixed)), 1.0, 1e-12);  // one triangle of the bow tie

  // A big square with a small loop kinked into one side: the small loop goes.
  Eigen::MatrixX2d kink = poly({{0, 0}, {4, 0}, {6, 1}, {6, -1}, {5, 0}, {10, 0}, {10, 10}, {0, 10}});
  EXPECT_FALSE(isSimplePolygon(kink));
  Eigen::MatrixX2d k2 = removeSelfIntersections(kink, &removed);
  EXPECT_GE(removed, 1);
  EXPECT_TRUE(isSimplePolygon(k2));
  EXPECT_NEAR(signedArea(k2), 99.0, 1e-9);  // the square minus the notch (4,0)-(6,1)-(6,0)
}

TEST(Polygon, ResampleIsEvenAndKeepsTheShape) {
  Eigen::MatrixX2d sq = poly({{0, 0}, {10, 0}, {10, 10}, {0, 10}});
  Eigen::MatrixX2d r = resampleClosed(sq, 1.0);
  EXPECT_EQ(r.rows(), 40);
  expectEvenSpacing(r, 1.0, 1e-9);
  EXPECT_NEAR(signedArea(r), 100.0, 1e-9);
  EXPECT_EQ(resampleClosed(sq, 1000.0).rows(), 3);
}

TEST(ContourOptions, CheckNamesTheFieldAndTheValue) {
  using sketchanim::testing::invalidArgumentMessage;
  EXPECT_EQ(invalidArgumentMessage([] { ContourOptions{}.check(); }), "");
  ContourOptions o;
  o.targetPoints = 2;
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "ContourOptions::targetPoints must be in 3..100000 (got 2)");
  o.spacing = 4;  // an explicit spacing: targetPoints is not used
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "");
  o.spacing = std::numeric_limits<double>::infinity();
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "ContourOptions::spacing must be finite (got inf)");
  cv::Mat mask = cv::Mat::zeros(40, 40, CV_8UC1);
  cv::rectangle(mask, cv::Rect(10, 10, 20, 20), cv::Scalar(255), cv::FILLED);
  EXPECT_THROW(traceBoundary(mask, o), std::invalid_argument);
}

}  // namespace
}  // namespace sketchanim
