// Boundaries (stage 3): the outer contour of a mask as a closed, simple,
// evenly resampled polygon, and the polygon queries other stages need
// (signed area, point in polygon, distance to the boundary).
//
// Coordinates: pixels, origin at the top-left pixel CORNER, x right, y down.
// Mask pixel (x, y) covers the square [x, x+1] x [y, y+1], so a mask that is
// 255 on columns 10..19 has its left and right edges at x = 10 and x = 20.
// Polygons are #P by 2 (x, y), closed implicitly (last point != first) and
// oriented so that the shoelace area 0.5 * sum(x_i y_{i+1} - x_{i+1} y_i) is
// POSITIVE (clockwise on screen, where y points down).
//
// Holes and parts: the mesh uses only the outer contour, so holes inside the
// mask (the gap between an arm and the body, the hole of a handle) are filled:
// the polygon follows the outer edge and everything it encloses is inside.
// Separate components (a detached hat, a ball held near the hand) are joined
// to the largest one by a thin bridge along their shortest gap when
// bridgeComponents is set (default), so they stay part of the one polygon;
// otherwise only the largest component is traced.
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>

namespace sketchanim {

struct ContourOptions {
  /// Point spacing d in pixels, for a caller that needs a given sampling;
  /// <= 0 picks d = perimeter / targetPoints (clamped to 1..40 px).
  double spacing = 0;
  /// The number of points when spacing <= 0: about 250 for a character of
  /// any size, enough for its limbs, few enough for the O(n^2) matchers.
  int targetPoints = 250;
  /// Join other components (a detached hat, a held ball) to the largest by
  /// a thin bridge along their shortest gap, so they stay in the one
  /// polygon; false traces the largest alone.
  bool bridgeComponents = true;

  /// Throws std::invalid_argument naming the first field out of range.
  void check() const;
};

enum class ContourStatus {
  Ok,
  EmptyMask,  ///< no pixel > 127: the polygon is empty
  TooSmall,   ///< the mask has fewer than 3 pixels of boundary: the polygon is empty
};

struct ContourResult {
  Eigen::MatrixX2d polygon;  ///< #P by 2, positive area, simple, evenly spaced
  ContourStatus status = ContourStatus::Ok;
  std::string message;
  double spacing = 0;        ///< the d actually used (perimeter / #P)
  int bridgedComponents = 0; ///< components joined by a bridge
  int droppedComponents = 0; ///< components ignored (too small, or bridging off)
  int removedLoops = 0;      ///< self-intersection loops cut away
};

/// The outer boundary of mask (CV_8UC1, > 127 inside) as described above.
/// Throws std::invalid_argument when options.check() does.
ContourResult traceBoundary(const cv::Mat& mask, const ContourOptions& options = {});
/// traceBoundary(...).polygon (empty, 0 by 2, when the mask is empty).
Eigen::MatrixX2d boundaryPolygon(const cv::Mat& mask, const ContourOptions& options = {});

/// Shoelace signed area of the polygon P (#P by 2); positive for our orientation.
double signedArea(const Eigen::MatrixX2d& P);
/// Length of the closed polyline P.
double perimeter(const Eigen::MatrixX2d& P);
/// Even-odd rule point-in-polygon test (points exactly on an edge may go either way).
bool pointInPolygon(const Eigen::MatrixX2d& P, const Eigen::Vector2d& p);
/// Euclidean distance from p to the boundary of P (>= 0).
double distanceToPolygon(const Eigen::MatrixX2d& P, const Eigen::Vector2d& p);
/// distanceToPolygon with a sign: negative inside, positive outside.
double signedDistanceToPolygon(const Eigen::MatrixX2d& P, const Eigen::Vector2d& p);
/// Closest point of the boundary of P to p.
Eigen::Vector2d closestPointOnPolygon(const Eigen::MatrixX2d& P, const Eigen::Vector2d& p);
/// True when no two non-adjacent edges touch and no edge is degenerate.
bool isSimplePolygon(const Eigen::MatrixX2d& P);
/// The closed polyline P resampled at N = max(3, round(perimeter / spacing))
/// points evenly spaced along its arc length, starting at P's first point.
Eigen::MatrixX2d resampleClosed(const Eigen::MatrixX2d& P, double spacing);
/// Cuts away the loops formed where edges of P cross, keeping the piece with
/// the largest absolute area at each crossing. removed: loops cut (optional).
Eigen::MatrixX2d removeSelfIntersections(const Eigen::MatrixX2d& P, int* removed = nullptr);

}  // namespace sketchanim
