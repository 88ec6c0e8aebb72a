// Mean value coordinates and polygon queries. See mvc.h.
#include "sketchanim/geometry/mvc.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "sketchanim/core/option_check.h"
#include "sketchanim/geometry/segment_point.h"

namespace sketchanim {

namespace {

double bboxDiagonal(const Eigen::MatrixX2d& p) {
  if (p.rows() == 0) return 1;
  const double d = (p.colwise().maxCoeff() - p.colwise().minCoeff()).norm();
  return d > 0 ? d : 1;
}

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

}  // namespace

Eigen::VectorXd meanValueCoordinates(const Eigen::MatrixX2d& poly, const Eigen::Vector2d& x) {
  const int n = static_cast<int>(poly.rows());
  Eigen::VectorXd w = Eigen::VectorXd::Zero(n);
  if (n == 0) return w;
  const double eps = 1e-12 * bboxDiagonal(poly);
  std::vector<Eigen::Vector2d> d(n);
  std::vector<double> r(n);
  for (int i = 0; i < n; ++i) {
    d[i] = poly.row(i).transpose() - x;
    r[i] = d[i].norm();
    if (r[i] <= eps) {  // on a vertex
      w(i) = 1;
      return w;
    }
  }
  std::vector<double> tanHalf(n);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const double A = cross(d[i], d[j]), D = d[i].dot(d[j]);
    if (std::abs(A) <= 1e-12 * r[i] * r[j] && D < 0) {  // on edge i: linear weights
      w.setZero();
      w(i) = r[j] / (r[i] + r[j]);
      w(j) = r[i] / (r[i] + r[j]);
      return w;
    }
    tanHalf[i] = std::tan(0.5 * std::atan2(A, D));
  }
  for (int i = 0; i < n; ++i) w(i) = (tanHalf[(i - 1 + n) % n] + tanHalf[i]) / r[i];
  const double s = w.sum();
  if (std::abs(s) > 0 && std::isfinite(s)) w /= s;
  return w;
}

Eigen::MatrixXd meanValueWeights(const Eigen::MatrixX2d& poly, const Eigen::MatrixX2d& pts) {
  Eigen::MatrixXd W(pts.rows(), poly.rows());
  for (int k = 0; k < pts.rows(); ++k) W.row(k) = meanValueCoordinates(poly, Eigen::Vector2d(pts.row(k).transpose())).transpose();
  return W;
}

BoundaryPoint closestBoundaryPoint(const Eigen::MatrixX2d& poly, const Eigen::Vector2d& x) {
  const int n = static_cast<int>(poly.rows());
  BoundaryPoint best;
  best.distance = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const SegmentPoint q = nearestOnSegment(x, poly.row(i).transpose(), poly.row((i + 1) % n).transpose());
    const double dist = (q.point - x).norm();
    if (dist < best.distance) {
      best.distance = dist;
      best.point = q.point;
      best.edge = i;
      best.t = q.t;
    }
  }
  return best;
}

bool insidePolygon(const Eigen::MatrixX2d& poly, const Eigen::Vector2d& x) {
  const int n = static_cast<int>(poly.rows());
  if (n < 3) return false;
  bool in = false;
  for (int i = 0, j = n - 1; i < n; j = i++) {
    const double xi = poly(i, 0), yi = poly(i, 1), xj = poly(j, 0), yj = poly(j, 1);
    if ((yi > x.y()) != (yj > x.y()) && x.x() < (xj - xi) * (x.y() - yi) / (yj - yi) + xi) in = !in;
  }
  if (in) return true;
  return closestBoundaryPoint(poly, x).distance <= 1e-9 * bboxDiagonal(poly);
}

void MoveInsideOptions::check() const {
  if (!(depth >= 0 && std::isfinite(depth))) throwBadOption("MoveInsideOptions", "depth", depth, "finite and >= 0");
  if (!(maxDepth >= 0 && std::isfinite(maxDepth))) throwBadOption("MoveInsideOptions", "maxDepth", maxDepth, "finite and >= 0");
}

MovedPoint moveInside(const Eigen::MatrixX2d& poly, const Eigen::Vector2d& x, const MoveInsideOptions& o) {
  o.check();
  MovedPoint out;
  out.point = x;
  if (poly.rows() < 3 || insidePolygon(poly, x)) return out;
  const int n = static_cast<int>(poly.rows());
  const BoundaryPoint bp = closestBoundaryPoint(poly, x);
  Eigen::Vector2d dir = bp.point - x;
  if (dir.norm() > 1e-12) {
    dir.normalize();
  } else {
    const Eigen::Vector2d e = (poly.row((bp.edge + 1) % n) - poly.row(bp.edge)).transpose();
    dir = Eigen::Vector2d(-e.y(), e.x()).normalized();  // inward (left) normal
  }
  Eigen::Vector2d p = bp.point;
  double depth = std::max(o.depth, 1e-6);
  for (int k = 0; k < 30; ++k, depth *= 0.5) {
    const Eigen::Vector2d c = bp.point + depth * dir;
    if (insidePolygon(poly, c)) {
      p = c;
      break;
    }
  }
  if (o.toRidge && o.maxDepth > depth) {
    // Distance to the boundary grows at rate 1 along the inward normal until
    // the medial ridge; stop where it grows by less than half a step.
    const double h = std::max(0.5, o.maxDepth / 200);
    double last = closestBoundaryPoint(poly, p).distance;
    for (double s = depth + h; s <= o.maxDepth; s += h) {
      const Eigen::Vector2d c = bp.point + s * dir;
      if (!insidePolygon(poly, c)) break;
      const double dist = closestBoundaryPoint(poly, c).distance;
      if (dist < last + 0.5 * h) break;
      p = c;
      last = dist;
    }
  }
  out.point = p;
  out.moved = true;
  out.distance = (p - x).norm();
  return out;
}

}  // namespace sketchanim
