// Mean value coordinates (Floater 2003; for arbitrary simple polygons as in
// Hormann & Floater 2006) and the small polygon queries the skeleton mapping
// needs (inside test, closest boundary point, moving a point inside).
//
// Coordinates: pixels, origin at the top-left pixel corner, x right, y down,
// points (x, y). Polygons are #P by 2, closed implicitly (last != first),
// positive shoelace area on the (x, y) numbers (so the interior lies to the
// left of each edge direction (dx, dy), i.e. towards (-dy, dx)).
#pragma once
#include <Eigen/Core>

namespace sketchanim {

/// Mean value coordinates of x w.r.t. a polygon: #P weights w with
/// sum w_i = 1 and sum w_i p_i = x (linear precision). Uses
/// w_i ~ (tan(a_{i-1}/2) + tan(a_i/2)) / |p_i - x| with the signed angles a_i
/// at x computed by atan2(cross, dot), so it holds for concave polygons too
/// (where some weights are negative: expected). x on a vertex gets weight 1
/// there; x on an edge gets the edge's linear weights. Defined (and still
/// linearly precise) outside the polygon, but the mapping only uses inside points.
Eigen::VectorXd meanValueCoordinates(const Eigen::MatrixX2d& polygon, const Eigen::Vector2d& x);

/// #X by #P: one row of coordinates per point of points (#X by 2).
Eigen::MatrixXd meanValueWeights(const Eigen::MatrixX2d& polygon, const Eigen::MatrixX2d& points);

/// Closest point of the polygon's boundary to x.
struct BoundaryPoint {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  int edge = 0;         ///< edge index i (from vertex i to vertex i+1 mod #P)
  double t = 0;         ///< position along the edge in [0, 1]
  double distance = 0;  ///< |x - point|
};
BoundaryPoint closestBoundaryPoint(const Eigen::MatrixX2d& polygon, const Eigen::Vector2d& x);

/// Whether x is inside the polygon (even-odd crossing test; points within
/// 1e-9 of the bbox diagonal from the boundary count as inside).
bool insidePolygon(const Eigen::MatrixX2d& polygon, const Eigen::Vector2d& x);

struct MoveInsideOptions {
  /// Distance (pixels) the point is placed inside the boundary, along the
  /// direction from x to its closest boundary point (the inward normal
  /// there), so that it is inside by a margin and not on the edge.
  double depth = 0.5;
  /// March further inward, from the closest boundary point along that
  /// direction, up to the medial ridge (where the distance to the boundary
  /// stops growing), so that a joint lands in the middle of its limb.
  bool toRidge = false;
  /// Cap of the ridge march in pixels (with toRidge), so that a point near a
  /// wide body does not travel to its far middle.
  double maxDepth = 0;

  /// Throws std::invalid_argument naming the first field out of range.
  void check() const;
};

struct MovedPoint {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  bool moved = false;     ///< x was outside and has been moved
  double distance = 0;    ///< |point - x|
};

/// x unchanged when inside the polygon; otherwise the closest boundary point
/// moved inward as MoveInsideOptions says (the depth is halved until the point
/// is inside, for very thin parts; the boundary point itself as a last resort).
/// Throws std::invalid_argument when options.check() does.
MovedPoint moveInside(const Eigen::MatrixX2d& polygon, const Eigen::Vector2d& x,
                      const MoveInsideOptions& options = {});

}  // namespace sketchanim
