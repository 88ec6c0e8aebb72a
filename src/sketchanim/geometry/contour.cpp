// Boundary tracing and polygon utilities (see contour.h).
#include "sketchanim/geometry/contour.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <vector>

#include "sketchanim/core/option_check.h"
#include "sketchanim/geometry/mvc.h"
#include "sketchanim/geometry/segment_point.h"

namespace sketchanim {

namespace {

using Vec2 = Eigen::Vector2d;

// The tracing's fixed tuning.
constexpr double kMinSpacing = 1.0;   // px: the automatic spacing's range ...
constexpr double kMaxSpacing = 40.0;  // ... (150-400 points across sizes)
constexpr int kBridgeWidth = 3;       // px: bridges that join components
constexpr int kMinComponentArea = 16; // px: smaller components are dropped, not bridged
constexpr int kSmoothPasses = 4;      // [1/4 1/2 1/4] passes over the pixel staircase before resampling

double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

Vec2 row(const Eigen::MatrixX2d& P, Eigen::Index i) { return P.row(i).transpose(); }

// Intersection of segments [a,b] and [c,d], touching and collinear overlap
// included; returns a point common to both.
std::optional<Vec2> segmentIntersection(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  Vec2 r = b - a, s = d - c;
  double denom = cross(r, s);
  Vec2 ca = c - a;
  double scale = std::max({r.squaredNorm(), s.squaredNorm(), 1e-300});
  if (std::abs(denom) > 1e-12 * scale) {
    double t = cross(ca, s) / denom;
    double u = cross(ca, r) / denom;
    const double eps = 1e-12;
    if (t >= -eps && t <= 1 + eps && u >= -eps && u <= 1 + eps) return a + std::clamp(t, 0.0, 1.0) * r;
    return std::nullopt;
  }
  // Parallel: intersect only when collinear and overlapping.
  if (std::abs(cross(ca, r)) > 1e-12 * scale) return std::nullopt;
  const double tol = 1e-12 * std::sqrt(scale);
  if (pointSegmentDistance(c, a, b) <= tol) return c;
  if (pointSegmentDistance(d, a, b) <= tol) return d;
  if (pointSegmentDistance(a, c, d) <= tol) return a;
  if (pointSegmentDistance(b, c, d) <= tol) return b;
  return std::nullopt;
}

struct Crossing {
  Eigen::Index i = -1, j = -1;  // edges i -> i+1 and j -> j+1 (mod n), i < j
  Vec2 point;
};

// First crossing of two non-adjacent edges (in the order of a sweep along x).
std::optional<Crossing> findCrossing(const Eigen::MatrixX2d& P) {
  const Eigen::Index n = P.rows();
  if (n < 4) return std::nullopt;
  std::vector<Eigen::Index> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  auto minX = [&](Eigen::Index e) { return std::min(P(e, 0), P((e + 1) % n, 0)); };
  auto maxX = [&](Eigen::Index e) { return std::max(P(e, 0), P((e + 1) % n, 0)); };
  std::sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) { return minX(a) < minX(b); });
  for (size_t k = 0; k < order.size(); ++k) {
    Eigen::Index e = order[k];
    double ex = maxX(e);
    double eyMin = std::min(P(e, 1), P((e + 1) % n, 1)), eyMax = std::max(P(e, 1), P((e + 1) % n, 1));
    for (size_t m = k + 1; m < order.size() && minX(order[m]) <= ex; ++m) {
      Eigen::Index f = order[m];
      Eigen::Index i = std::min(e, f), j = std::max(e, f);
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;  // adjacent edges share a vertex
      double fyMin = std::min(P(f, 1), P((f + 1) % n, 1)), fyMax = std::max(P(f, 1), P((f + 1) % n, 1));
      if (fyMin > eyMax || fyMax < eyMin) continue;
      auto x = segmentIntersection(row(P, i), row(P, (i + 1) % n), row(P, j), row(P, (j + 1) % n));
      if (x) return Crossing{i, j, *x};
    }
  }
  return std::nullopt;
}

Eigen::MatrixX2d fromPoints(const std::vector<Vec2>& pts) {
  Eigen::MatrixX2d P(static_cast<Eigen::Index>(pts.size()), 2);
  for (size_t k = 0; k < pts.size(); ++k) P.row(static_cast<Eigen::Index>(k)) = pts[k].transpose();
  return P;
}

// Drops consecutive duplicate points (and a last point equal to the first).
Eigen::MatrixX2d dropDuplicates(const Eigen::MatrixX2d& P, double tol = 1e-9) {
  std::vector<Vec2> pts;
  for (Eigen::Index k = 0; k < P.rows(); ++k) {
    Vec2 p = row(P, k);
    if (pts.empty() || (p - pts.back()).norm() > tol) pts.push_back(p);
  }
  while (pts.size() > 1 && (pts.back() - pts.front()).norm() <= tol) pts.pop_back();
  return fromPoints(pts);
}

// Circular [1/4 1/2 1/4] smoothing passes.
Eigen::MatrixX2d smoothClosed(const Eigen::MatrixX2d& P, int passes) {
  Eigen::MatrixX2d Q = P;
  const Eigen::Index n = P.rows();
  if (n < 3) return Q;
  for (int it = 0; it < passes; ++it) {
    Eigen::MatrixX2d R(n, 2);
    for (Eigen::Index k = 0; k < n; ++k)
      R.row(k) = 0.25 * Q.row((k + n - 1) % n) + 0.5 * Q.row(k) + 0.25 * Q.row((k + 1) % n);
    Q = R;
  }
  return Q;
}

// Moves each point by `offset` along the outward normal (positive area orientation).
Eigen::MatrixX2d offsetOutward(const Eigen::MatrixX2d& P, double offset) {
  const Eigen::Index n = P.rows();
  Eigen::MatrixX2d Q = P;
  for (Eigen::Index k = 0; k < n; ++k) {
    Vec2 t = row(P, (k + 1) % n) - row(P, (k + n - 1) % n);
    double len = t.norm();
    if (len <= 0) continue;
    t /= len;
    Vec2 normal(t.y(), -t.x());
    Q.row(k) += offset * normal.transpose();
  }
  return Q;
}

// Joins the other components of bin (0/255) to the largest with thin bridges.
cv::Mat joinComponents(const cv::Mat& bin, const ContourOptions& opt, ContourResult& res) {
  cv::Mat labels, stats, centroids;
  int count = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  if (count <= 2) return bin;
  int main = 1;
  for (int l = 2; l < count; ++l)
    if (stats.at<int>(l, cv::CC_STAT_AREA) > stats.at<int>(main, cv::CC_STAT_AREA)) main = l;
  cv::Mat joined = (labels == main);
  std::vector<int> others;
  for (int l = 1; l < count; ++l) {
    if (l == main) continue;
    if (!opt.bridgeComponents || stats.at<int>(l, cv::CC_STAT_AREA) < kMinComponentArea) {
      ++res.droppedComponents;
      continue;
    }
    others.push_back(l);
  }
  std::sort(others.begin(), others.end(), [&](int a, int b) {
    return stats.at<int>(a, cv::CC_STAT_AREA) > stats.at<int>(b, cv::CC_STAT_AREA);
  });
  for (int l : others) {
    cv::Mat dist;
    cv::distanceTransform(joined == 0, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    // The component's pixel nearest to the joined mask...
    cv::Point p(-1, -1);
    float best = std::numeric_limits<float>::max();
    for (int y = 0; y < labels.rows; ++y) {
      const int* lr = labels.ptr<int>(y);
      const float* dr = dist.ptr<float>(y);
      for (int x = 0; x < labels.cols; ++x)
        if (lr[x] == l && dr[x] < best) {
          best = dr[x];
          p = {x, y};
        }
    }
    // ...and the joined mask's boundary pixel nearest to it.
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(joined.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::Point q = p;
    double bestQ = std::numeric_limits<double>::max();
    for (const auto& c : contours)
      for (const auto& pt : c) {
        double d = std::hypot(pt.x - p.x, pt.y - p.y);
        if (d < bestQ) {
          bestQ = d;
          q = pt;
        }
      }
    joined.setTo(255, labels == l);
    cv::line(joined, p, q, cv::Scalar(255), kBridgeWidth, cv::LINE_8);
    ++res.bridgedComponents;
  }
  return joined;
}

}  // namespace

double signedArea(const Eigen::MatrixX2d& P) {
  const Eigen::Index n = P.rows();
  double a = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Index m = (k + 1) % n;
    a += P(k, 0) * P(m, 1) - P(m, 0) * P(k, 1);
  }
  return 0.5 * a;
}

double perimeter(const Eigen::MatrixX2d& P) {
  const Eigen::Index n = P.rows();
  double len = 0;
  for (Eigen::Index k = 0; k < n && n > 1; ++k) len += (P.row((k + 1) % n) - P.row(k)).norm();
  return len;
}

bool pointInPolygon(const Eigen::MatrixX2d& P, const Eigen::Vector2d& p) {
  const Eigen::Index n = P.rows();
  bool inside = false;
  for (Eigen::Index i = 0, j = n - 1; i < n; j = i++) {
    double xi = P(i, 0), yi = P(i, 1), xj = P(j, 0), yj = P(j, 1);
    if ((yi > p.y()) != (yj > p.y())) {
      double x = xi + (p.y() - yi) * (xj - xi) / (yj - yi);
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

Eigen::Vector2d closestPointOnPolygon(const Eigen::MatrixX2d& P, const Eigen::Vector2d& p) {
  if (P.rows() == 0) return p;
  return closestBoundaryPoint(P, p).point;
}

double distanceToPolygon(const Eigen::MatrixX2d& P, const Eigen::Vector2d& p) {
  if (P.rows() == 0) return std::numeric_limits<double>::infinity();
  return (closestPointOnPolygon(P, p) - p).norm();
}

double signedDistanceToPolygon(const Eigen::MatrixX2d& P, const Eigen::Vector2d& p) {
  double d = distanceToPolygon(P, p);
  return pointInPolygon(P, p) ? -d : d;
}

bool isSimplePolygon(const Eigen::MatrixX2d& P) {
  const Eigen::Index n = P.rows();
  if (n < 3) return false;
  for (Eigen::Index k = 0; k < n; ++k)
    if ((P.row((k + 1) % n) - P.row(k)).norm() <= 1e-12) return false;
  return !findCrossing(P).has_value();
}

Eigen::MatrixX2d resampleClosed(const Eigen::MatrixX2d& P, double spacing) {
  const Eigen::Index n = P.rows();
  if (n < 2 || !(spacing > 0)) return P;
  std::vector<double> cum(static_cast<size_t>(n) + 1, 0.0);
  for (Eigen::Index k = 0; k < n; ++k)
    cum[static_cast<size_t>(k) + 1] = cum[static_cast<size_t>(k)] + (P.row((k + 1) % n) - P.row(k)).norm();
  double total = cum.back();
  if (total <= 0) return P.topRows(1);
  Eigen::Index m = std::max<Eigen::Index>(3, static_cast<Eigen::Index>(std::llround(total / spacing)));
  double step = total / static_cast<double>(m);
  Eigen::MatrixX2d Q(m, 2);
  size_t seg = 0;
  for (Eigen::Index k = 0; k < m; ++k) {
    double s = step * static_cast<double>(k);
    while (seg + 1 < static_cast<size_t>(n) && cum[seg + 1] <= s) ++seg;
    double len = cum[seg + 1] - cum[seg];
    double t = len > 0 ? (s - cum[seg]) / len : 0.0;
    Eigen::Index a = static_cast<Eigen::Index>(seg), b = (a + 1) % n;
    Q.row(k) = (1 - t) * P.row(a) + t * P.row(b);
  }
  return Q;
}

Eigen::MatrixX2d removeSelfIntersections(const Eigen::MatrixX2d& input, int* removed) {
  Eigen::MatrixX2d P = dropDuplicates(input);
  int cuts = 0;
  while (P.rows() >= 4) {
    auto c = findCrossing(P);
    if (!c) break;
    const Eigen::Index n = P.rows();
    std::vector<Vec2> loopA{c->point}, loopB{c->point};
    for (Eigen::Index k = c->i + 1; k <= c->j; ++k) loopA.push_back(row(P, k));
    for (Eigen::Index k = c->j + 1; k < n; ++k) loopB.push_back(row(P, k));
    for (Eigen::Index k = 0; k <= c->i; ++k) loopB.push_back(row(P, k));
    Eigen::MatrixX2d A = dropDuplicates(fromPoints(loopA));
    Eigen::MatrixX2d B = dropDuplicates(fromPoints(loopB));
    double areaA = A.rows() >= 3 ? std::abs(signedArea(A)) : -1;
    double areaB = B.rows() >= 3 ? std::abs(signedArea(B)) : -1;
    Eigen::MatrixX2d next = areaA > areaB ? A : B;
    if (next.rows() >= P.rows()) break;  // no progress (should not happen)
    P = next;
    ++cuts;
  }
  if (removed) *removed = cuts;
  return P;
}

void ContourOptions::check() const {
  if (!std::isfinite(spacing)) throwBadOption("ContourOptions", "spacing", spacing, "finite");
  if (spacing <= 0 && (targetPoints < 3 || targetPoints > 100000))
    throwBadOption("ContourOptions", "targetPoints", targetPoints, "in 3..100000");
}

ContourResult traceBoundary(const cv::Mat& maskIn, const ContourOptions& opt) {
  opt.check();
  ContourResult res;
  res.polygon.resize(0, 2);
  if (maskIn.empty()) {
    res.status = ContourStatus::EmptyMask;
    res.message = "mask is empty";
    return res;
  }
  cv::Mat gray;
  if (maskIn.channels() == 1)
    gray = maskIn;
  else
    cv::cvtColor(maskIn, gray, maskIn.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U);
  cv::Mat bin = gray > 127;
  if (cv::countNonZero(bin) == 0) {
    res.status = ContourStatus::EmptyMask;
    res.message = "mask is empty";
    return res;
  }
  bin = joinComponents(bin, opt, res);

  // Pad by one pixel so that shapes touching the image border are traced whole.
  cv::Mat padded;
  cv::copyMakeBorder(bin, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(padded, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  size_t best = 0;
  double bestArea = -1;
  for (size_t k = 0; k < contours.size(); ++k) {
    double a = std::abs(cv::contourArea(contours[k])) + static_cast<double>(contours[k].size());
    if (a > bestArea) {
      bestArea = a;
      best = k;
    }
  }
  if (contours.empty() || contours[best].size() < 3) {
    res.status = ContourStatus::TooSmall;
    res.message = "mask region is too small to trace";
    return res;
  }
  // Boundary pixel centres (pixel (x, y) covers [x, x+1] x [y, y+1]).
  const auto& c = contours[best];
  Eigen::MatrixX2d P(static_cast<Eigen::Index>(c.size()), 2);
  for (size_t k = 0; k < c.size(); ++k) {
    P(static_cast<Eigen::Index>(k), 0) = c[k].x - 1 + 0.5;
    P(static_cast<Eigen::Index>(k), 1) = c[k].y - 1 + 0.5;
  }
  if (signedArea(P) < 0) P = P.colwise().reverse().eval();
  P = smoothClosed(P, kSmoothPasses);

  double len = perimeter(P);
  double d = opt.spacing > 0 ? opt.spacing
                             : std::clamp(len / std::max(3, opt.targetPoints), kMinSpacing, kMaxSpacing);
  Eigen::MatrixX2d Q = resampleClosed(P, d);
  // Pixel centres lie half a pixel inside the region's edge.
  if (Q.rows() >= 3 && signedArea(Q) < 0) Q = Q.colwise().reverse().eval();
  Q = offsetOutward(Q, 0.5);
  Q = removeSelfIntersections(Q, &res.removedLoops);
  if (Q.rows() < 3) {
    res.status = ContourStatus::TooSmall;
    res.message = "mask region is too small to trace";
    return res;
  }
  if (signedArea(Q) < 0) Q = Q.colwise().reverse().eval();
  res.polygon = Q;
  res.spacing = perimeter(Q) / static_cast<double>(Q.rows());
  return res;
}

Eigen::MatrixX2d boundaryPolygon(const cv::Mat& mask, const ContourOptions& options) {
  return traceBoundary(mask, options).polygon;
}

}  // namespace sketchanim
