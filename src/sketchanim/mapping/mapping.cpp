// Skeleton mapping video -> sketch. See mapping.h.
#include "sketchanim/mapping/mapping.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <queue>

#include "sketchanim/core/option_check.h"
#include "sketchanim/geometry/contour.h"
#include "sketchanim/geometry/segment_point.h"
#include "sketchanim/rig/motion.h"

namespace sketchanim {

namespace {

// The mapping's fixed tuning; lengths are fractions of B_s's bounding-box
// diagonal unless said.
constexpr double kVideoInsideDepth = 0.5;        // px: video joints outside B_v are moved this far inside it
constexpr double kSketchInsideDepth = 1.0;       // px: mapped joints outside B_s at least this far inside, then to the ridge ...
constexpr double kSketchRidgeMaxFraction = 0.05; // ... at most this far
constexpr double kMinProminence = 0.04;          // a protrusion rises this much (geodesic distance) above its lower saddle ...
constexpr double kMinElongation = 1.0;           // ... and at least this many times its half-width at the tip
constexpr double kLimbSkipCost = 0.75;           // a limb left out of the assignment (it keeps its MVC joints)
constexpr double kProtrusionSkipCost = 0.02;     // a protrusion left out
constexpr double kMaxLengthRatio = 2.0;          // the sketch limb within this factor of the video's times the size ratio ...
constexpr double kLengthWeight = 0.1;            // ... its |log ratio| costing this much
constexpr double kKeepWidths = 2.0;              // a leaf MVC put this many half-widths near a protrusion's limb is in it ...
constexpr double kKeepWeight = 0.1;              // ... costing its distance to the protrusion's leaf times this (ties)
constexpr double kSnapWidths = 0.5;              // in-limb elbows and knees this near the medial path (body half-widths) go onto it
constexpr double kOrderReach = 0.35;             // leafCycle's reach for the limbs' cyclic order
constexpr double kShareWidthRatio = 1.6;         // a shared protrusion's cross-section: at least this many limb half-widths ...
constexpr double kShareMinElongation = 2.0;      // ... and its prominence this many times it (a pair of legs, not a canopy)
constexpr double kShareOffset = 0.5;             // shared limbs this fraction of the way from the section's middle to its side
constexpr int kGridCells = 160;                  // raster resolution (cells on B_s's longest side) of the distance fields
constexpr double kMedialWeight = 3.0;            // the medial paths' step cost 1 + kMedialWeight / distance to the outside

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

// B_s rasterised on a grid of square cells, with its distance transform.
struct Grid {
  double s = 1;                                   // cells per pixel
  Eigen::Vector2d o = Eigen::Vector2d::Zero();    // pixel position of the grid's corner
  int W = 0, H = 0;
  cv::Mat in;  // CV_8U, 1 inside
  cv::Mat dt;  // CV_32F, distance to the outside in cells
  Eigen::Vector2d toPix(int idx) const { return o + Eigen::Vector2d(idx % W + 0.5, idx / W + 0.5) / s; }
  bool inside(int x, int y) const { return x >= 0 && y >= 0 && x < W && y < H && in.at<uchar>(y, x); }
  // Whether the cell holding pixel position x is inside.
  bool insideAt(const Eigen::Vector2d& x) const {
    const double cx = (x.x() - o.x()) * s, cy = (x.y() - o.y()) * s;
    return inside(static_cast<int>(std::floor(cx)), static_cast<int>(std::floor(cy)));
  }
  // How far (a multiple of step, at most about reach) one can go from x along
  // dir and stay inside.
  double reachInside(const Eigen::Vector2d& x, const Eigen::Vector2d& dir, double step, double reach) const {
    double d = 0;
    while (d < reach && insideAt(x + (d + step) * dir)) d += step;
    return d;
  }
  double dtAt(int c) const { return static_cast<double>(dt.at<float>(c / W, c % W)); }
  // The inside cell nearest to p among those within r cells of p's cell (-1: none).
  int nearestInside(const Eigen::Vector2d& p, int r) const {
    const double cx = (p.x() - o.x()) * s, cy = (p.y() - o.y()) * s;
    const int x0 = static_cast<int>(std::floor(cx)), y0 = static_cast<int>(std::floor(cy));
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int y = y0 - r; y <= y0 + r; ++y)
      for (int x = x0 - r; x <= x0 + r; ++x) {
        if (!inside(x, y)) continue;
        const double d = (x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy);
        if (d < bd) bd = d, best = y * W + x;
      }
    return best;
  }
};

Grid rasterise(const Eigen::MatrixX2d& bs, int cells) {
  Grid g;
  const Eigen::Vector2d lo = bs.colwise().minCoeff().transpose(), hi = bs.colwise().maxCoeff().transpose();
  const double side = std::max({hi.x() - lo.x(), hi.y() - lo.y(), 1.0});
  g.s = std::max(8, cells) / side;
  const int pad = 2;
  g.o = lo - Eigen::Vector2d::Constant(pad / g.s);
  g.W = static_cast<int>(std::ceil((hi.x() - lo.x()) * g.s)) + 2 * pad + 1;
  g.H = static_cast<int>(std::ceil((hi.y() - lo.y()) * g.s)) + 2 * pad + 1;
  g.in = cv::Mat::zeros(g.H, g.W, CV_8UC1);
  const int shift = 8;
  std::vector<cv::Point> pts(bs.rows());
  for (int i = 0; i < bs.rows(); ++i)
    pts[i] = cv::Point(static_cast<int>(std::lround(((bs(i, 0) - g.o.x()) * g.s - 0.5) * (1 << shift))),
                       static_cast<int>(std::lround(((bs(i, 1) - g.o.y()) * g.s - 0.5) * (1 << shift))));
  const cv::Point* pp = pts.data();
  const int np = static_cast<int>(pts.size());
  cv::fillPoly(g.in, &pp, &np, 1, cv::Scalar(1), cv::LINE_8, shift);
  cv::distanceTransform(g.in, g.dt, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  return g;
}

// Dijkstra (1959) over the inside cells (8-neighbours) from src; step cost = length *
// (1 + medial / dt) (medial = 0: plain geodesic distance). Distances in cells.
void geodesic(const Grid& g, int src, double medial, std::vector<double>& dist, std::vector<int>* parent) {
  const int n = g.W * g.H;
  dist.assign(n, std::numeric_limits<double>::infinity());
  if (parent) parent->assign(n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  dist[src] = 0;
  q.push({0, src});
  const int dx[8] = {1, -1, 0, 0, 1, 1, -1, -1}, dy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!q.empty()) {
    const auto [d, i] = q.top();
    q.pop();
    if (d > dist[i]) continue;
    const int x = i % g.W, y = i / g.W;
    const float di = g.dt.at<float>(y, x);
    for (int k = 0; k < 8; ++k) {
      const int nx = x + dx[k], ny = y + dy[k];
      if (!g.inside(nx, ny)) continue;
      const int j = ny * g.W + nx;
      const double len = k < 4 ? 1.0 : std::sqrt(2.0);
      const double dm = 0.5 * (di + g.dt.at<float>(ny, nx));
      const double nd = d + len * (1 + medial / std::max(dm, 0.5));
      if (nd < dist[j]) {
        dist[j] = nd;
        if (parent) (*parent)[j] = i;
        q.push({nd, j});
      }
    }
  }
}

// Prominence of the boundary's geodesic-distance peak at i: its height above
// the higher of the lowest points on each side before a higher point (one
// side only when it is the highest).
double prominence(const std::vector<double>& gb, int i) {
  const int n = static_cast<int>(gb.size());
  const double v = gb[i];
  double lowR = v, lowL = v;
  bool higher = false;
  for (int k = 1; k < n; ++k) {
    const double u = gb[(i + k) % n];
    if (u > v) { higher = true; break; }
    lowR = std::min(lowR, u);
  }
  for (int k = 1; k < n && higher; ++k) {
    const double u = gb[(i - k + n) % n];
    if (u > v) break;
    lowL = std::min(lowL, u);
  }
  return higher ? v - std::max(lowL, lowR) : v - lowR;
}

// Half-length of B_s's cross-sections across p's medial path along its limb
// part: the smaller of the section two half-widths up from the leaf (above a
// foot) and their median.
double sectionHalfWidth(const Protrusion& p, const Grid& g, double diag) {
  const int np = static_cast<int>(p.path.size());
  const double step = 0.5 / g.s, reach = 0.5 * diag;
  std::vector<double> sec;
  double arc = 0, atLeaf = -1;
  for (int m = 0; m <= std::min(p.limbEnd, np - 1); m += 2) {
    if (m > 0) arc += (p.path[m] - p.path[m - 2]).norm();
    const Eigen::Vector2d d = p.path[std::min(np - 1, m + 3)] - p.path[std::max(0, m - 3)];
    if (!(d.norm() > 0)) continue;
    const Eigen::Vector2d nrm = Eigen::Vector2d(-d.y(), d.x()).normalized();
    const double lo = g.reachInside(p.path[m], -nrm, step, reach), hi = g.reachInside(p.path[m], nrm, step, reach);
    sec.push_back(0.5 * (lo + hi));
    if (atLeaf < 0 && arc >= 2 * p.halfWidth) atLeaf = sec.back();
  }
  if (atLeaf < 0) atLeaf = sec.empty() ? p.halfWidth : sec.back();
  std::nth_element(sec.begin(), sec.begin() + sec.size() / 2, sec.end());
  return sec.empty() ? p.halfWidth : std::min(atLeaf, sec[sec.size() / 2]);
}

// The protrusion whose tip is boundary vertex `vertex` (in grid cell `tip`),
// of prominence prom: its medial path from the tip towards the root (through
// parent), the leaf where the path leaves the rounded end, and its widths;
// none when it is not elongated enough.
std::optional<Protrusion> traceProtrusion(const Grid& g, const std::vector<double>& geo, const std::vector<int>& parent,
                                          int vertex, int tip, double prom, double diag) {
  Protrusion p;
  p.vertex = vertex;
  p.prominence = prom;
  std::vector<int> chain;
  for (int c = tip; c >= 0 && chain.size() < static_cast<size_t>(g.W * g.H); c = parent[c]) chain.push_back(c);
  // March inward while the distance to the outside still grows about as
  // fast as the arc length (inside the rounded end of the limb); stop at
  // the ridge.
  std::vector<double> arcs(chain.size(), 0.0);
  for (size_t m = 1; m < chain.size(); ++m) arcs[m] = arcs[m - 1] + (g.toPix(chain[m]) - g.toPix(chain[m - 1])).norm() * g.s;
  size_t k = 0, k2 = 0;
  for (; k < chain.size(); ++k) {
    while (k2 < chain.size() && arcs[k2] < arcs[k] + 2.0) ++k2;
    if (k2 >= chain.size()) break;
    if (g.dtAt(chain[k2]) - g.dtAt(chain[k]) < 0.5 * (arcs[k2] - arcs[k])) break;
  }
  if (k >= chain.size()) k = chain.size() - 1;
  p.leaf = g.toPix(chain[k]);
  p.halfWidth = g.dt.at<float>(chain[k] / g.W, chain[k] % g.W) / g.s;
  if (prom < kMinElongation * p.halfWidth) return std::nullopt;
  const double saddle = geo[tip] - prom * g.s;
  p.limbEnd = 0;
  for (size_t m = k; m < chain.size(); ++m) {
    p.path.push_back(g.toPix(chain[m]));
    if (geo[chain[m]] > saddle) p.limbEnd = static_cast<int>(p.path.size()) - 1;
  }
  p.sectionHalfWidth = sectionHalfWidth(p, g, diag);
  // The limb's half-width: the median distance to the outside along the limb part.
  std::vector<double> w;
  for (size_t m = k; m < chain.size() && static_cast<int>(m - k) <= p.limbEnd; ++m) w.push_back(g.dtAt(chain[m]) / g.s);
  std::nth_element(w.begin(), w.begin() + w.size() / 2, w.end());
  p.bodyHalfWidth = w.empty() ? p.halfWidth : std::max(p.halfWidth, w[w.size() / 2]);
  return p;
}

std::vector<Protrusion> protrusions(const Eigen::MatrixX2d& bs, const Eigen::Vector2d& root) {
  std::vector<Protrusion> out;
  const int n = static_cast<int>(bs.rows());
  if (n < 8) return out;
  const Grid g = rasterise(bs, kGridCells);
  int src = g.nearestInside(root, 2);
  if (src < 0) {  // root far outside: the deepest cell
    double m = 0;
    cv::Point p;
    cv::minMaxLoc(g.dt, nullptr, &m, nullptr, &p);
    src = p.y * g.W + p.x;
  }
  std::vector<double> geo, med;
  std::vector<int> parent;
  geodesic(g, src, 0.0, geo, nullptr);
  geodesic(g, src, kMedialWeight, med, &parent);
  // Geodesic distance (pixels) along the boundary.
  std::vector<double> gb(n, 0.0);
  std::vector<int> cell(n, -1);
  for (int i = 0; i < n; ++i) {
    cell[i] = g.nearestInside(bs.row(i).transpose(), 2);
    if (cell[i] >= 0 && std::isfinite(geo[cell[i]])) gb[i] = geo[cell[i]] / g.s;
  }
  const double diag = (bs.colwise().maxCoeff() - bs.colwise().minCoeff()).norm();
  const double minProm = kMinProminence * diag;
  for (int i = 0; i < n; ++i) {
    const double v = gb[i];
    if (!(v > gb[(i - 1 + n) % n] && v >= gb[(i + 1) % n]) || cell[i] < 0) continue;
    const double prom = prominence(gb, i);
    if (prom < minProm) continue;
    if (std::optional<Protrusion> p = traceProtrusion(g, geo, parent, i, cell[i], prom, diag)) out.push_back(std::move(*p));
  }
  return out;
}

// Distance from x to the limb part of a protrusion's medial path (leaf to saddle).
double distanceToLimb(const Protrusion& p, const Eigen::Vector2d& x) {
  double d = std::numeric_limits<double>::infinity();
  const int end = std::min<int>(p.limbEnd, static_cast<int>(p.path.size()) - 1);
  for (int m = 0; m <= end; ++m) d = std::min(d, (p.path[m] - x).norm());
  return d;
}

// Point at arc length a along a polyline (clamped to its ends).
Eigen::Vector2d alongPath(const std::vector<Eigen::Vector2d>& path, double a) {
  for (size_t k = 1; k < path.size(); ++k) {
    const double l = (path[k] - path[k - 1]).norm();
    if (a <= l && l > 0) return path[k - 1] + (a / l) * (path[k] - path[k - 1]);
    a -= l;
  }
  return path.back();
}

}  // namespace

std::vector<Protrusion> findProtrusions(const Eigen::MatrixX2d& bs, const Eigen::Vector2d& root) {
  return protrusions(bs, root);
}

std::vector<int> leafCycle(const Skeleton& s, int root, double reach) {
  const int J = s.jointCount();
  const auto adj = adjacency(s);
  // Where a bone v -> a points: at a, or, with reach > 0, at the point that
  // fraction of the way along the unbranched chain through a (from v to the
  // chain's end: a leaf or a branching joint), but never short of a.
  const auto target = [&](int v, int a) -> Eigen::Vector2d {
    const Eigen::Vector2d pa = s.joints.row(a).transpose();
    if (!(reach > 0)) return pa;
    std::vector<Eigen::Vector2d> pts = {s.joints.row(v).transpose(), pa};
    int prev = v;
    for (int k = 0; k < J && adj[a].size() == 2; ++k) {
      const int next = adj[a][0].first == prev ? adj[a][1].first : adj[a][0].first;
      prev = a;
      a = next;
      pts.push_back(s.joints.row(a).transpose());
    }
    double total = 0;
    for (size_t k = 1; k < pts.size(); ++k) total += (pts[k] - pts[k - 1]).norm();
    double want = std::max(std::min(reach, 1.0) * total, (pts[1] - pts[0]).norm());
    for (size_t k = 1; k < pts.size(); ++k) {
      const double l = (pts[k] - pts[k - 1]).norm();
      if (want <= l && l > 0) return pts[k - 1] + (want / l) * (pts[k] - pts[k - 1]);
      want -= l;
    }
    return pts.back();
  };
  std::vector<std::vector<int>> nb(J);
  for (int v = 0; v < J; ++v) {
    std::vector<std::pair<double, int>> key;
    for (const auto& [u, b] : adj[v]) {
      const Eigen::Vector2d t = target(v, u);
      key.push_back({std::atan2(t.y() - s.joints(v, 1), t.x() - s.joints(v, 0)), u});
    }
    std::sort(key.begin(), key.end());
    for (const auto& k : key) nb[v].push_back(k.second);
  }
  std::vector<int> leaves;
  if (J < 2 || nb[root].empty()) return leaves;
  // Walk around the tree: arriving at v from u, leave by the neighbour after u
  // in increasing angle; every bone is walked twice.
  int u = root, v = nb[root][0];
  for (int step = 0; step < 2 * (J - 1); ++step) {
    if (nb[v].size() == 1 && v != root) leaves.push_back(v);
    const auto& l = nb[v];
    const int k = static_cast<int>(std::find(l.begin(), l.end(), u) - l.begin());
    const int w = l[(k + 1) % l.size()];
    u = v;
    v = w;
  }
  return leaves;
}

namespace {

// The tangent of B_s at vertex i, over a 60th of the boundary each way (not normalised).
Eigen::Vector2d tipTangent(const Eigen::MatrixX2d& bs, int i) {
  const int nb = static_cast<int>(bs.rows()), dv = std::max(1, nb / 60);
  return (bs.row((i + dv) % nb) - bs.row((i - dv + nb) % nb)).transpose();
}

// Segments p0-p1 and q0-q1 cross (inside both).
bool segmentsCross(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, const Eigen::Vector2d& q0, const Eigen::Vector2d& q1) {
  const auto cr = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); };
  const Eigen::Vector2d r = p1 - p0, t = q1 - q0;
  const double den = cr(r, t);
  if (std::abs(den) < 1e-12) return false;
  const double u = cr(q0 - p0, t) / den, w = cr(q0 - p0, r) / den;
  return u > 0 && u < 1 && w > 0 && w < 1;
}

// Step 4 of mapping.h: the limbs of K_v placed in the protrusions of B_s,
// moving `joints` (the MVC joints, inside B_s). The phases share the limbs,
// their sizes and the assignment costs.
class LimbPlacer {
 public:
  LimbPlacer(const Skeleton& video, const Eigen::MatrixX2d& bv, const Eigen::MatrixX2d& bs, int root,
             const MappingOptions::Limbs& o, Eigen::MatrixX2d& joints, MappingResult& res)
      : video_(video), bv_(bv), bs_(bs), root_(root), o_(o), joints_(joints), res_(res) {}

  void run() {
    res_.leafProtrusion.assign(video_.jointCount(), -1);
    res_.protrusions = protrusions(bs_, joints_.row(root_).transpose());
    grid_ = rasterise(bs_, kGridCells);
    leaves_ = leafCycle(video_, root_, kOrderReach);
    nL_ = static_cast<int>(leaves_.size());
    nP_ = static_cast<int>(res_.protrusions.size());
    if (nL_ == 0 || nP_ == 0) return;
    diag_ = (bs_.colwise().maxCoeff() - bs_.colwise().minCoeff()).norm();
    traceLimbs();
    measureSizes();
    assignmentCosts();
    Match match = assign();
    if (o_.uncross) uncross(match);
    sideOfSharedPairs(match);
    for (int l = 0; l < nL_; ++l) {
      const int pi = match.protrusion[l];
      if (pi < 0) continue;
      res_.leafProtrusion[leaves_[l]] = pi;
      if (match.side[l] == 0 && inLimb_(l, pi))  // MVC already put the leaf in this limb
        snapInterior(l, res_.protrusions[pi]);
      else
        placeAlongPath(l, match.side[l], res_.protrusions[pi]);
    }
    if (o_.fusedAlongSide)
      for (int l = 0; l < nL_; ++l)
        if (match.protrusion[l] < 0 && chains_[l].size() >= 3) placeFused(l, match);
  }

 private:
  struct Match {
    std::vector<int> protrusion;  // per leaf, -1: none
    std::vector<int> side;        // per leaf: 0 alone; -1 / +1 first / second of a shared pair
  };

  // Each limb: from its first joint (the child of a branching joint or of the
  // root) out to the leaf; base = the branching joint.
  void traceLimbs() {
    const TreeOrder order = bfsOrder(video_, root_);
    const auto adj = adjacency(video_);
    chains_.assign(nL_, {});
    bases_.assign(nL_, 0);
    videoLength_.assign(nL_, 0.0);
    for (int l = 0; l < nL_; ++l) {
      chains_[l] = {leaves_[l]};
      int v = order.parent[leaves_[l]];
      for (; v >= 0 && v != root_ && adj[v].size() == 2; v = order.parent[v]) chains_[l].insert(chains_[l].begin(), v);
      bases_[l] = v;
      std::vector<int> c = chains_[l];
      c.insert(c.begin(), v);
      for (size_t m = 1; m < c.size(); ++m) videoLength_[l] += (video_.joints.row(c[m]) - video_.joints.row(c[m - 1])).norm();
    }
  }

  // The video -> sketch scale (square root of the area ratio: pose-independent),
  // each video leaf's depth inside B_v (about its limb's half-width there) and
  // a single limb's half-width in the sketch (the lower quartile over the
  // protrusions: heads and fused pairs are wider).
  void measureSizes() {
    scale_ = std::sqrt(std::max(signedArea(bs_), 1e-9) / std::max(signedArea(bv_), 1e-9));
    leafDepth_.assign(nL_, 0.0);
    for (int l = 0; l < nL_; ++l)
      leafDepth_[l] = closestBoundaryPoint(bv_, res_.videoJoints.row(leaves_[l]).transpose()).distance;
    std::vector<double> w;
    for (const Protrusion& p : res_.protrusions) w.push_back(p.bodyHalfWidth);
    std::nth_element(w.begin(), w.begin() + w.size() / 4, w.end());
    sketchLimbWidth_ = w[w.size() / 4];
  }

  // A limb matched to a protrusion costs the distance from its MVC leaf to
  // the placed leaf plus a length term (the sketch limb along the medial path
  // against the video limb times the size ratio, infinite beyond
  // kMaxLengthRatio); a leaf MVC already put in the protrusion's limb is
  // nearly free (ties going to the nearer protrusion).
  void assignmentCosts() {
    cost_.resize(nL_, nP_);
    costShared_.resize(nL_, nP_);
    inLimb_.resize(nL_, nP_);
    for (int l = 0; l < nL_; ++l)
      for (int p = 0; p < nP_; ++p) {
        const Protrusion& pr = res_.protrusions[p];
        // Sketch limb length: along the medial path from the placed leaf to its
        // point nearest the base joint, then straight to the base.
        const Eigen::Vector2d base = joints_.row(bases_[l]).transpose();
        double arc = 0, best = std::numeric_limits<double>::infinity();
        for (size_t m = 0; m < pr.path.size(); ++m) {
          if (m > 0) arc += (pr.path[m] - pr.path[m - 1]).norm();
          best = std::min(best, arc + (pr.path[m] - base).norm());
        }
        const double ratio = best / std::max(videoLength_[l] * scale_, 1e-9);
        const double lr = std::abs(std::log(std::max(ratio, 1e-9)));
        const Eigen::Vector2d leaf = joints_.row(leaves_[l]).transpose();
        inLimb_(l, p) = distanceToLimb(pr, leaf) <= kKeepWidths * pr.halfWidth;
        costShared_(l, p) = lr > std::log(kMaxLengthRatio) ? std::numeric_limits<double>::infinity()
                                                           : (leaf - pr.leaf).norm() / diag_ + kLengthWeight * lr;
        cost_(l, p) = inLimb_(l, p) ? kKeepWeight * (leaf - pr.leaf).norm() / diag_ : costShared_(l, p);
      }
  }

  // Limbs that may share a protrusion (a pair of legs): as many joints, at
  // least two (hip and ankle; single bones stuck in one blob, like branches
  // in a canopy, are not split), and video lengths within a factor 1.5.
  bool alike(int a, int b) const {
    return chains_[a].size() == chains_[b].size() && chains_[a].size() >= 2 &&
           std::max(videoLength_[a], videoLength_[b]) <= 1.5 * std::min(videoLength_[a], videoLength_[b]);
  }

  // Whether the sibling leaves a, b may share protrusion p: a protrusion
  // elongated like a pair of legs and as wide as two limbs.
  bool mayShare(int a, int b, int p) const {
    const Protrusion& pr = res_.protrusions[p];
    return bases_[a] == bases_[b] && alike(a, b) && pr.prominence >= kShareMinElongation * pr.sectionHalfWidth &&
           pr.sectionHalfWidth >= kShareWidthRatio * std::min(sketchLimbWidth_, scale_ * std::max(leafDepth_[a], leafDepth_[b]));
  }

  // Order-preserving cyclic partial assignment of the leaves (in their cyclic
  // order, from every start) to the protrusions (from every rotation), by
  // dynamic programming with skips. Moves: 1 skip a leaf, 2 skip a
  // protrusion, 3 leaf -> protrusion, 4 two sibling leaves (next to each
  // other in the cycle) share one protrusion (fused legs).
  Match assign() const {
    const double inf = std::numeric_limits<double>::infinity();
    const int nL = nL_, nP = nP_;
    std::vector<double> dp((nL + 1) * (nP + 1));
    std::vector<unsigned char> mv((nL + 1) * (nP + 1));
    const auto at = [&](int i, int j) { return i * (nP + 1) + j; };
    double best = inf;
    Match match;
    match.protrusion.assign(nL, -1);
    match.side.assign(nL, 0);
    for (int q = 0; q < nL; ++q) {
      std::vector<int> ord(nL);
      for (int i = 0; i < nL; ++i) ord[i] = (i + q) % nL;
      for (int r = 0; r < nP; ++r) {
        for (int i = 0; i <= nL; ++i)
          for (int j = 0; j <= nP; ++j) {
            if (i == 0 && j == 0) {
              dp[0] = 0;
              continue;
            }
            double b = inf;
            unsigned char m = 0;
            const int pj = (j - 1 + r) % nP;
            if (i > 0 && dp[at(i - 1, j)] + kLimbSkipCost < b) b = dp[at(i - 1, j)] + kLimbSkipCost, m = 1;
            if (j > 0 && dp[at(i, j - 1)] + kProtrusionSkipCost < b) b = dp[at(i, j - 1)] + kProtrusionSkipCost, m = 2;
            if (i > 0 && j > 0 && dp[at(i - 1, j - 1)] + cost_(ord[i - 1], pj) < b)
              b = dp[at(i - 1, j - 1)] + cost_(ord[i - 1], pj), m = 3;
            if (o_.shareCost >= 0 && i > 1 && j > 0 && mayShare(ord[i - 2], ord[i - 1], pj)) {
              const double c = dp[at(i - 2, j - 1)] + costShared_(ord[i - 2], pj) + costShared_(ord[i - 1], pj) + o_.shareCost;
              if (c < b) b = c, m = 4;
            }
            dp[at(i, j)] = b;
            mv[at(i, j)] = m;
          }
        if (dp[at(nL, nP)] < best - 1e-12) {
          best = dp[at(nL, nP)];
          std::fill(match.protrusion.begin(), match.protrusion.end(), -1);
          std::fill(match.side.begin(), match.side.end(), 0);
          for (int i = nL, j = nP; i > 0 || j > 0;) {
            const unsigned char m = mv[at(i, j)];
            const int pj = (j - 1 + r) % nP;
            if (m == 3) {
              match.protrusion[ord[i - 1]] = pj, --i, --j;
            } else if (m == 4) {
              match.protrusion[ord[i - 1]] = match.protrusion[ord[i - 2]] = pj;
              match.side[ord[i - 2]] = -1, match.side[ord[i - 1]] = 1;
              i -= 2, --j;
            } else if (m == 1) {
              --i;
            } else {
              --j;
            }
          }
        }
      }
    }
    return match;
  }

  // Two sibling limbs whose video chains cross (legs crossing in a walking
  // side view) but which went to two separate protrusions of B_s: the cyclic
  // order and MVC follow the crossed leaves, so each limb would run from its
  // first joint (hip) across to the other side's protrusion. Which limb is
  // which follows the first joints instead: the pair swaps protrusions when
  // the segments from the MVC first joints to their protrusions' leaves
  // cross; the swapped limbs are then placed.
  void uncross(Match& match) {
    const auto videoChainsCross = [&](int a, int b) {
      std::vector<int> ca = chains_[a], cb = chains_[b];
      ca.insert(ca.begin(), bases_[a]);
      cb.insert(cb.begin(), bases_[b]);
      for (size_t i = 1; i < ca.size(); ++i)
        for (size_t k = 1; k < cb.size(); ++k)
          if (!(i == 1 && k == 1) &&  // both start at the base joint
              segmentsCross(video_.joints.row(ca[i - 1]).transpose(), video_.joints.row(ca[i]).transpose(),
                            video_.joints.row(cb[k - 1]).transpose(), video_.joints.row(cb[k]).transpose()))
            return true;
      return false;
    };
    for (int a = 0; a < nL_; ++a)
      for (int b = a + 1; b < nL_; ++b) {
        const int pa = match.protrusion[a], pb = match.protrusion[b];
        if (pa < 0 || pb < 0 || pa == pb || bases_[a] != bases_[b] || chains_[a].size() < 2 || chains_[b].size() < 2) continue;
        if (!videoChainsCross(a, b)) continue;
        const Eigen::Vector2d ha = joints_.row(chains_[a][0]).transpose(), hb = joints_.row(chains_[b][0]).transpose();
        if (segmentsCross(ha, res_.protrusions[pa].leaf, hb, res_.protrusions[pb].leaf)) {
          std::swap(match.protrusion[a], match.protrusion[b]);
          inLimb_(a, pb) = inLimb_(b, pa) = false;
        }
      }
  }

  // Two limbs sharing a protrusion take the sides their first joints (hips)
  // have in the MVC mapping along the tip's tangent; the leaves' cyclic
  // order says less when the video's legs cross. When the hips are within a
  // quarter of the protrusion's half-width of each other along it (a side
  // view), the MVC leaves' sides.
  void sideOfSharedPairs(Match& match) const {
    for (int l = 0; l < nL_; ++l) {
      if (match.side[l] != -1) continue;
      int l2 = -1;
      for (int m = 0; m < nL_; ++m)
        if (m != l && match.side[m] == 1 && match.protrusion[m] == match.protrusion[l]) l2 = m;
      if (l2 < 0 || chains_[l].size() < 2 || chains_[l2].size() < 2) continue;
      const Protrusion& pr = res_.protrusions[match.protrusion[l]];
      Eigen::Vector2d t = tipTangent(bs_, pr.vertex);
      if (!(t.norm() > 0)) continue;
      t.normalize();
      const double d = (joints_.row(chains_[l][0]) - joints_.row(chains_[l2][0])).dot(t.transpose());
      const double dl = (joints_.row(leaves_[l]) - joints_.row(leaves_[l2])).dot(t.transpose());
      if (std::abs(d) > 0.25 * pr.sectionHalfWidth ? d > 0 : dl > 0) match.side[l] = 1, match.side[l2] = -1;
    }
  }

  // A limb that keeps its MVC joints: its joints between the first and the
  // leaf (elbow, knee) go onto the protrusion's medial path (limb part) when
  // within kSnapWidths body half-widths of it.
  void snapInterior(int l, const Protrusion& p) {
    const std::vector<int>& chain = chains_[l];
    if (chain.size() < 3 || p.path.size() < 2) return;
    const int end = std::min<int>(p.limbEnd, static_cast<int>(p.path.size()) - 1);
    for (size_t m = 1; m + 1 < chain.size(); ++m) {
      const Eigen::Vector2d x = joints_.row(chain[m]).transpose();
      Eigen::Vector2d best = x;
      double bd = std::numeric_limits<double>::infinity();
      for (int q = 0; q < end; ++q) {
        const Eigen::Vector2d y = nearestOnSegment(x, p.path[q], p.path[q + 1]).point;
        if ((y - x).norm() < bd) bd = (y - x).norm(), best = y;
      }
      if (bd <= kSnapWidths * p.bodyHalfWidth) joints_.row(chain[m]) = best.transpose();
    }
  }

  // Two limbs in one protrusion (legs drawn fused): each takes one half of
  // the protrusion's cross-section (across the medial path, the first in the
  // cycle on the side B_s reaches first), at kShareOffset of its half; the
  // leaf then moves out towards the end until the outside is that half's
  // half-width ahead (the centre of its rounded end). Returns p with that
  // path and leaf.
  Protrusion sharedHalf(Protrusion p, int side) const {
    Eigen::Vector2d t = tipTangent(bs_, p.vertex);
    if (t.norm() > 0) t.normalize();
    Eigen::Vector2d out = bs_.row(p.vertex).transpose() - p.leaf;
    if (out.norm() > 0) out.normalize();
    const double step = 0.5 / grid_.s;
    const double maxReach = 4.0 * p.bodyHalfWidth + 2.0 / grid_.s;
    double quarter = 0.5 * p.bodyHalfWidth;
    const int np = static_cast<int>(p.path.size());
    std::vector<Eigen::Vector2d> shifted(np);
    for (int m = 0; m < np; ++m) {
      const int a = std::max(0, m - 3), b = std::min(np - 1, m + 3);
      Eigen::Vector2d d = p.path[b] - p.path[a];
      Eigen::Vector2d nrm = d.norm() > 0 ? Eigen::Vector2d(-d.y(), d.x()).normalized() : t;
      if (nrm.dot(t) < 0) nrm = -nrm;
      const double lo = grid_.reachInside(p.path[m], -nrm, step, maxReach);
      const double hi = grid_.reachInside(p.path[m], nrm, step, maxReach);
      // centre of this limb's half of the section [-lo, hi]
      const double mid = 0.5 * (hi - lo);
      const double c = mid + 2 * kShareOffset * (side < 0 ? 0.5 * (-lo - mid) : 0.5 * (hi - mid));
      if (m == 0) quarter = 0.25 * (lo + hi);
      shifted[m] = p.path[m] + c * nrm;
    }
    p.path = shifted;
    Eigen::Vector2d leaf = p.path[0];
    for (double a = 0; a < maxReach && grid_.insideAt(leaf + (quarter + step) * out); a += step) leaf += step * out;
    p.path.insert(p.path.begin(), leaf);
    p.leaf = leaf;
    return p;
  }

  // The leaf goes to the protrusion's leaf (its half's, when shared); the
  // joints between it and the base joint go along the medial path, up to its
  // point nearest the base (or, for a shared protrusion, the first limb
  // joint, which then keeps its MVC place), spaced by the video bone lengths.
  void placeAlongPath(int l, int side, Protrusion p) {
    if (side != 0 && p.path.size() >= 2) p = sharedHalf(std::move(p), side);
    const std::vector<int>& chain = chains_[l];
    const int k = static_cast<int>(chain.size());
    joints_.row(leaves_[l]) = p.leaf.transpose();
    const bool moveFirst = side == 0;
    if (k < (moveFirst ? 2 : 3) || p.path.size() < 2) return;
    std::vector<int> full = chain;
    if (moveFirst) full.insert(full.begin(), bases_[l]);
    const int kf = static_cast<int>(full.size());
    const Eigen::Vector2d anchor = joints_.row(full[0]).transpose();
    double arc = 0, arcAnchor = 0, bd = std::numeric_limits<double>::infinity();
    for (size_t m = 0; m < p.path.size(); ++m) {
      if (m > 0) arc += (p.path[m] - p.path[m - 1]).norm();
      const double d = (p.path[m] - anchor).norm();
      if (d < bd) bd = d, arcAnchor = arc;
    }
    std::vector<double> fromLeaf(kf, 0.0);
    for (int m = kf - 2; m >= 0; --m)
      fromLeaf[m] = fromLeaf[m + 1] + (video_.joints.row(full[m]) - video_.joints.row(full[m + 1])).norm();
    if (!(fromLeaf[0] > 0)) return;
    for (int m = 1; m < kf - 1; ++m)
      joints_.row(full[m]) = alongPath(p.path, arcAnchor * fromLeaf[m] / fromLeaf[0]).transpose();
  }

  // A limb of at least three joints (shoulder, elbow, wrist) that got no
  // protrusion is drawn against the body (an arm hanging fused to the
  // torso): MVC, following B_v where the video limb sticks out, scatters its
  // joints across the body. Its first joint keeps its MVC place; the others
  // go along B_s from the first joint's nearest boundary point, away from
  // the base joint (of the two ways along B_s, the one that has moved
  // farther from it a quarter of the limb's length on), at the video bone
  // lengths times the size ratio (or scaled to a placed sibling limb's
  // sketch length), a limb half-width inside (the smaller of the lower
  // quartile of the protrusions' half-widths and the video leaf's depth
  // times the size ratio).
  void placeFused(int l, const Match& match) {
    const std::vector<int>& chain = chains_[l];
    const int nb = static_cast<int>(bs_.rows());
    const Eigen::Vector2d first = joints_.row(chain[0]).transpose(), base = joints_.row(bases_[l]).transpose();
    const BoundaryPoint bp = closestBoundaryPoint(bs_, first);
    std::vector<double> along(chain.size(), 0.0);  // arc from the first joint
    for (size_t m = 1; m < chain.size(); ++m)
      along[m] = along[m - 1] + scale_ * (video_.joints.row(chain[m]) - video_.joints.row(chain[m - 1])).norm();
    // A sibling limb placed in a protrusion (the other arm) gives the
    // sketch's own limb length.
    for (int s2 = 0; s2 < nL_; ++s2) {
      if (s2 == l || match.protrusion[s2] < 0 || bases_[s2] != bases_[l] || chains_[s2].size() != chain.size()) continue;
      double len = 0;
      for (size_t m = 1; m < chain.size(); ++m) len += (joints_.row(chains_[s2][m]) - joints_.row(chains_[s2][m - 1])).norm();
      if (len > 0 && along.back() > 0)
        for (double& a : along) a *= len / along.back();
      break;
    }
    const double half = std::min(sketchLimbWidth_, scale_ * leafDepth_[l]);
    // Walk B_s from bp by arc length a in direction dir (+1: increasing index).
    const auto walk = [&](int dir, double a) -> std::pair<Eigen::Vector2d, Eigen::Vector2d> {
      int i = dir > 0 ? (bp.edge + 1) % nb : bp.edge;
      Eigen::Vector2d cur = bp.point;
      for (int steps = 0; steps < nb; ++steps) {
        const Eigen::Vector2d nxt = bs_.row(i).transpose();
        const double l2 = (nxt - cur).norm();
        if (l2 >= a && l2 > 0) return {cur + (a / l2) * (nxt - cur), (nxt - cur) / l2};
        a -= l2;
        cur = nxt;
        i = (i + dir + nb) % nb;
      }
      return {cur, Eigen::Vector2d(1, 0)};
    };
    const double probe = 0.25 * along.back();
    const int dir = (walk(1, probe).first - base).norm() >= (walk(-1, probe).first - base).norm() ? 1 : -1;
    for (size_t m = 1; m < chain.size(); ++m) {
      const auto [b, t] = walk(dir, along[m]);
      Eigen::Vector2d nrm(-t.y(), t.x());
      if (!insidePolygon(bs_, b + half * nrm)) nrm = -nrm;
      Eigen::Vector2d x = b + half * nrm;
      if (!insidePolygon(bs_, x)) x = moveInside(bs_, x, MoveInsideOptions{}).point;  // thinner than a limb here
      joints_.row(chain[m]) = x.transpose();
    }
  }

  const Skeleton& video_;
  const Eigen::MatrixX2d &bv_, &bs_;
  const int root_;
  const MappingOptions::Limbs& o_;
  Eigen::MatrixX2d& joints_;
  MappingResult& res_;

  Grid grid_;                 // B_s rasterised
  std::vector<int> leaves_;   // in cyclic order
  int nL_ = 0, nP_ = 0;       // leaves, protrusions
  double diag_ = 0;           // B_s's bounding-box diagonal
  std::vector<std::vector<int>> chains_;  // per leaf: first joint .. leaf
  std::vector<int> bases_;                // per leaf: the branching joint (or root) the chain hangs from
  std::vector<double> videoLength_;       // per leaf: base .. leaf in the video
  double scale_ = 1;                      // video -> sketch size ratio
  std::vector<double> leafDepth_;         // per leaf: depth inside B_v
  double sketchLimbWidth_ = 0;            // a single limb's half-width in the sketch
  Eigen::MatrixXd cost_, costShared_;     // leaf x protrusion; costShared_ without the in-limb discount
  Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> inLimb_;
};

// Eq. 1 with the video joints moved inside B_v first: the joints' mean value
// coordinates w.r.t. B_v (Floater 2003; Hormann & Floater 2006) applied to
// the matched boundary B~_s, each mapped joint outside B_s moved inside and
// on to the medial ridge.
Eigen::MatrixX2d meanValueMapping(const Skeleton& video, const Eigen::MatrixX2d& bv, const Eigen::MatrixX2d& bs,
                                  MappingResult& res) {
  const int J = video.jointCount();
  const auto name = [&](int j) {
    return j < static_cast<int>(video.names.size()) ? video.names[j] : "j" + std::to_string(j);
  };
  res.videoJoints = video.joints;
  MoveInsideOptions vin;
  vin.depth = kVideoInsideDepth;
  for (int j = 0; j < J; ++j) {
    const MovedPoint mp = moveInside(bv, video.joints.row(j).transpose(), vin);
    if (mp.moved) {
      res.warnings.push_back("video joint " + std::to_string(j) + " (" + name(j) + ") lies outside the video boundary; moved " +
                             fmt(mp.distance) + " px inside");
      res.videoJoints.row(j) = mp.point.transpose();
    }
  }
  res.weights = meanValueWeights(bv, res.videoJoints);
  Eigen::MatrixX2d joints = res.weights * res.match.matched;
  const double diag = (bs.colwise().maxCoeff() - bs.colwise().minCoeff()).norm();
  MoveInsideOptions sin;
  sin.depth = kSketchInsideDepth;
  sin.toRidge = true;
  sin.maxDepth = kSketchRidgeMaxFraction * diag;
  for (int j = 0; j < J; ++j) {
    const MovedPoint mp = moveInside(bs, joints.row(j).transpose(), sin);
    if (mp.moved) {
      res.warnings.push_back("mapped joint " + std::to_string(j) + " (" + name(j) + ") fell outside the sketch boundary; moved " +
                             fmt(mp.distance) + " px inside");
      joints.row(j) = mp.point.transpose();
    }
  }
  return joints;
}

}  // namespace

void MappingOptions::check() const {
  match.check();
  if (!(std::isfinite(limbs.shareCost) && limbs.shareCost <= 10))
    throwBadOption("MappingOptions", "limbs.shareCost", limbs.shareCost, "finite and at most 10 (< 0: never)");
}

MappingResult mapSkeletonToSketch(const Skeleton& video, const Eigen::MatrixX2d& bv, const Eigen::MatrixX2d& bs,
                                  const MappingOptions& o) {
  o.check();
  MappingResult res;
  auto fail = [&](const std::string& msg) {
    res.status = MappingStatus::Failed;
    res.message = msg;
    return res;
  };
  if (const std::string p = skeletonProblem(video); !p.empty()) return fail("video skeleton: " + p);
  res.match = matchShapes(bv, bs, o.match);
  if (res.match.status != ShapeMatchStatus::Ok) return fail("shape matching: " + res.match.message);

  Eigen::MatrixX2d joints = meanValueMapping(video, bv, bs, res);
  res.root = chooseRoot(video);
  if (o.limbs.place && video.jointCount() >= 3) LimbPlacer(video, bv, bs, res.root, o.limbs, joints, res).run();
  res.mapped.names = video.names;
  res.mapped.joints = joints;
  res.mapped.bones = video.bones;
  res.mapped.depth = video.depth;

  res.poseMatched = res.mapped;
  if (o.poseMatch) {
    const TreeOrder order = bfsOrder(video, res.root);
    res.poseMatched.joints = matchPose(res.mapped.joints, video.joints, video, order);
  }
  res.status = res.warnings.empty() ? MappingStatus::Ok : MappingStatus::Warnings;
  res.message = res.warnings.empty() ? "ok" : std::to_string(res.warnings.size()) + " warning(s)";
  return res;
}

}  // namespace sketchanim
