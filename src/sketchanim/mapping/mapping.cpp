// Skeleton mapping video -> sketch. See mapping.h.
#include "sketchanim/mapping/mapping.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <queue>

#include "sketchanim/geometry/contour.h"
#include "sketchanim/rig/motion.h"

namespace sketchanim {

namespace {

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

// Dijkstra over the inside cells (8-neighbours) from src; step cost = length *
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

constexpr double kMedialWeight = 3.0;

std::vector<Protrusion> protrusions(const Eigen::MatrixX2d& bs, const Eigen::Vector2d& root, const MappingOptions& o) {
  std::vector<Protrusion> out;
  const int n = static_cast<int>(bs.rows());
  if (n < 8) return out;
  const Grid g = rasterise(bs, o.limbGridCells);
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
  const double minProm = o.limbMinProminence * diag;
  for (int i = 0; i < n; ++i) {
    const double v = gb[i];
    if (!(v > gb[(i - 1 + n) % n] && v >= gb[(i + 1) % n]) || cell[i] < 0) continue;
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
    const double prom = higher ? v - std::max(lowL, lowR) : v - lowR;
    if (prom < minProm) continue;
    // Medial path from the tip to the root.
    Protrusion p;
    p.vertex = i;
    p.prominence = prom;
    std::vector<int> chain;
    for (int c = cell[i]; c >= 0 && chain.size() < static_cast<size_t>(g.W * g.H); c = parent[c]) chain.push_back(c);
    // March inward while the distance to the outside still grows about as
    // fast as the arc length (inside the rounded end of the limb); stop at
    // the ridge.
    std::vector<double> arcs(chain.size(), 0.0);
    for (size_t m = 1; m < chain.size(); ++m) arcs[m] = arcs[m - 1] + (g.toPix(chain[m]) - g.toPix(chain[m - 1])).norm() * g.s;
    const auto dtAt = [&](int c) { return static_cast<double>(g.dt.at<float>(c / g.W, c % g.W)); };
    size_t k = 0, k2 = 0;
    for (; k < chain.size(); ++k) {
      while (k2 < chain.size() && arcs[k2] < arcs[k] + 2.0) ++k2;
      if (k2 >= chain.size()) break;
      if (dtAt(chain[k2]) - dtAt(chain[k]) < 0.5 * (arcs[k2] - arcs[k])) break;
    }
    if (k >= chain.size()) k = chain.size() - 1;
    p.leaf = g.toPix(chain[k]);
    p.halfWidth = g.dt.at<float>(chain[k] / g.W, chain[k] % g.W) / g.s;
    if (prom < o.limbMinElongation * p.halfWidth) continue;
    const double saddle = geo[cell[i]] - prom * g.s;
    p.limbEnd = 0;
    for (size_t m = k; m < chain.size(); ++m) {
      p.path.push_back(g.toPix(chain[m]));
      if (geo[chain[m]] > saddle) p.limbEnd = static_cast<int>(p.path.size()) - 1;
    }
    {
      // Cross-sections across the medial path along its limb part (median).
      const int np = static_cast<int>(p.path.size());
      const auto insideAt = [&](const Eigen::Vector2d& x) {
        return g.inside(static_cast<int>(std::floor((x.x() - g.o.x()) * g.s)), static_cast<int>(std::floor((x.y() - g.o.y()) * g.s)));
      };
      const double step = 0.5 / g.s, reach = 0.5 * diag;
      std::vector<double> sec;
      double arc = 0, atLeaf = -1;  // the section 2 half-widths up from the leaf (above a foot)
      for (int m = 0; m <= std::min(p.limbEnd, np - 1); m += 2) {
        if (m > 0) arc += (p.path[m] - p.path[m - 2]).norm();
        const Eigen::Vector2d d = p.path[std::min(np - 1, m + 3)] - p.path[std::max(0, m - 3)];
        if (!(d.norm() > 0)) continue;
        const Eigen::Vector2d nrm = Eigen::Vector2d(-d.y(), d.x()).normalized();
        double lo = 0, hi = 0;
        while (lo < reach && insideAt(p.path[m] - (lo + step) * nrm)) lo += step;
        while (hi < reach && insideAt(p.path[m] + (hi + step) * nrm)) hi += step;
        sec.push_back(0.5 * (lo + hi));
        if (atLeaf < 0 && arc >= 2 * p.halfWidth) atLeaf = sec.back();
      }
      if (atLeaf < 0) atLeaf = sec.empty() ? p.halfWidth : sec.back();
      std::nth_element(sec.begin(), sec.begin() + sec.size() / 2, sec.end());
      p.sectionHalfWidth = sec.empty() ? p.halfWidth : std::min(atLeaf, sec[sec.size() / 2]);
    }
    {
      std::vector<double> w;
      for (size_t m = k; m < chain.size() && static_cast<int>(m - k) <= p.limbEnd; ++m) w.push_back(dtAt(chain[m]) / g.s);
      std::nth_element(w.begin(), w.begin() + w.size() / 2, w.end());
      p.bodyHalfWidth = w.empty() ? p.halfWidth : std::max(p.halfWidth, w[w.size() / 2]);
    }
    out.push_back(std::move(p));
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

std::vector<Protrusion> findProtrusions(const Eigen::MatrixX2d& bs, const Eigen::Vector2d& root, const MappingOptions& o) {
  return protrusions(bs, root, o);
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

// Step 4 of mapping.h: limbs of K_v into the protrusions of B_s.
void placeLimbs(const Skeleton& video, const Eigen::MatrixX2d& bv, const Eigen::MatrixX2d& bs, int root, const MappingOptions& o,
                Eigen::MatrixX2d& joints, MappingResult& res) {
  const int J = video.jointCount();
  res.leafProtrusion.assign(J, -1);
  res.protrusions = protrusions(bs, joints.row(root).transpose(), o);
  const Grid grid = rasterise(bs, o.limbGridCells);
  const std::vector<int> leaves = leafCycle(video, root, o.limbOrderReach);
  const int nL = static_cast<int>(leaves.size()), nP = static_cast<int>(res.protrusions.size());
  if (nL == 0 || nP == 0) return;
  const double diag = (bs.colwise().maxCoeff() - bs.colwise().minCoeff()).norm();
  const TreeOrder order = bfsOrder(video, root);
  const auto adj = adjacency(video);
  // Each limb: from its first joint (the child of a branching joint or of the
  // root) out to the leaf; base = the branching joint.
  std::vector<std::vector<int>> chains(nL);
  std::vector<int> bases(nL);
  std::vector<double> videoLength(nL, 0.0);
  for (int l = 0; l < nL; ++l) {
    chains[l] = {leaves[l]};
    int v = order.parent[leaves[l]];
    for (; v >= 0 && v != root && adj[v].size() == 2; v = order.parent[v]) chains[l].insert(chains[l].begin(), v);
    bases[l] = v;
    std::vector<int> c = chains[l];
    c.insert(c.begin(), v);
    for (size_t m = 1; m < c.size(); ++m) videoLength[l] += (video.joints.row(c[m]) - video.joints.row(c[m - 1])).norm();
  }
  // Video -> sketch scale by the square root of the area ratio (pose-independent).
  const double scale = std::sqrt(std::max(signedArea(bs), 1e-9) / std::max(signedArea(bv), 1e-9));
  // Each video leaf's depth inside B_v: about its limb's half-width there.
  std::vector<double> leafDepth(nL);
  for (int l = 0; l < nL; ++l)
    leafDepth[l] = closestBoundaryPoint(bv, res.videoJoints.row(leaves[l]).transpose()).distance;
  // A single limb's half-width in the sketch: the lower quartile over the
  // protrusions (heads and fused pairs are wider).
  double sketchLimbWidth = 0;
  {
    std::vector<double> w;
    for (const Protrusion& p : res.protrusions) w.push_back(p.bodyHalfWidth);
    std::nth_element(w.begin(), w.begin() + w.size() / 4, w.end());
    sketchLimbWidth = w[w.size() / 4];
  }
  Eigen::MatrixXd cost(nL, nP);
  Eigen::MatrixXd costShared(nL, nP);  // without the in-limb discount
  Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> inLimb(nL, nP);
  for (int l = 0; l < nL; ++l)
    for (int p = 0; p < nP; ++p) {
      const Protrusion& pr = res.protrusions[p];
      // Sketch limb length: along the medial path from the placed leaf to its
      // point nearest the base joint, then straight to the base.
      const Eigen::Vector2d base = joints.row(bases[l]).transpose();
      double arc = 0, best = std::numeric_limits<double>::infinity();
      for (size_t m = 0; m < pr.path.size(); ++m) {
        if (m > 0) arc += (pr.path[m] - pr.path[m - 1]).norm();
        best = std::min(best, arc + (pr.path[m] - base).norm());
      }
      const double ratio = best / std::max(videoLength[l] * scale, 1e-9);
      const double lr = std::abs(std::log(std::max(ratio, 1e-9)));
      const Eigen::Vector2d leaf = joints.row(leaves[l]).transpose();
      inLimb(l, p) = distanceToLimb(pr, leaf) <= o.limbKeepWidths * pr.halfWidth;
      costShared(l, p) = lr > std::log(o.limbMaxLengthRatio) ? std::numeric_limits<double>::infinity()
                                                              : (leaf - pr.leaf).norm() / diag + o.limbLengthWeight * lr;
      // In its limb: nearly free, ties going to the nearer protrusion (two
      // ankles that MVC put in one of two close legs; biped seed 20 9.55 ->
      // 8.70 mean, nothing else changes beyond 0.1). A width term (the
      // protrusion's half-width against the video leaf's depth) was tried and
      // dropped: no synthetic case changed at weight 0.1, and at weight 0.3
      // or without its 1.5x free band biped seed 10's ankle went 8 -> 32 %.
      cost(l, p) = inLimb(l, p) ? o.limbKeepWeight * (leaf - pr.leaf).norm() / diag : costShared(l, p);
    }
  // Limbs that may share a protrusion (a pair of legs): as many joints, at
  // least two (hip and ankle; single bones stuck in one blob, like branches
  // in a canopy, are not split), and video lengths within a factor 1.5.
  const auto alike = [&](int a, int b) {
    return chains[a].size() == chains[b].size() && chains[a].size() >= 2 &&
           std::max(videoLength[a], videoLength[b]) <= 1.5 * std::min(videoLength[a], videoLength[b]);
  };
  // Order-preserving cyclic partial assignment: leaves in the cyclic order
  // ord (from its first), protrusions from every rotation; DP with skips.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> dp((nL + 1) * (nP + 1));
  std::vector<unsigned char> mv((nL + 1) * (nP + 1));
  const auto at = [&](int i, int j) { return i * (nP + 1) + j; };
  // Moves: 1 skip a leaf, 2 skip a protrusion, 3 leaf -> protrusion, 4 two
  // sibling leaves (same base joint, next to each other in the cycle) share
  // one protrusion (fused legs).
  struct Match {
    std::vector<int> protrusion;  // per leaf, -1: none
    std::vector<int> side;        // per leaf: 0 alone; -1 / +1 first / second of a shared pair
  };
  const auto assign = [&](const std::vector<int>& ordIn, Match& match) {
    double best = inf;
    match.protrusion.assign(nL, -1);
    match.side.assign(nL, 0);
    for (int q = 0; q < nL; ++q) {
      std::vector<int> ord(nL);
      for (int i = 0; i < nL; ++i) ord[i] = ordIn[(i + q) % nL];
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
            if (i > 0 && dp[at(i - 1, j)] + o.limbSkipCost < b) b = dp[at(i - 1, j)] + o.limbSkipCost, m = 1;
            if (j > 0 && dp[at(i, j - 1)] + o.protrusionSkipCost < b) b = dp[at(i, j - 1)] + o.protrusionSkipCost, m = 2;
            if (i > 0 && j > 0 && dp[at(i - 1, j - 1)] + cost(ord[i - 1], pj) < b)
              b = dp[at(i - 1, j - 1)] + cost(ord[i - 1], pj), m = 3;
            if (o.limbShareCost >= 0 && i > 1 && j > 0 && bases[ord[i - 2]] == bases[ord[i - 1]] && alike(ord[i - 2], ord[i - 1]) &&
                res.protrusions[pj].prominence >= o.limbShareMinElongation * res.protrusions[pj].sectionHalfWidth &&
                res.protrusions[pj].sectionHalfWidth >=
                    o.limbShareWidthRatio * std::min(sketchLimbWidth, scale * std::max(leafDepth[ord[i - 2]], leafDepth[ord[i - 1]]))) {
              const double c = dp[at(i - 2, j - 1)] + costShared(ord[i - 2], pj) + costShared(ord[i - 1], pj) + o.limbShareCost;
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
    return best;
  };
  std::vector<int> ord0(nL);
  for (int l = 0; l < nL; ++l) ord0[l] = l;
  Match bestMatch;
  assign(ord0, bestMatch);
  // Two sibling limbs whose video chains cross (legs crossing in a walking
  // side view) but which went to two separate protrusions of B_s: the
  // cyclic order and MVC follow the crossed leaves, so each limb would run
  // from its first joint (hip) across to the other side's protrusion. Which
  // limb is which follows the first joints instead: the pair swaps
  // protrusions when the segments from the MVC first joints to their
  // protrusions' leaves cross. (Swapping when that brings the first joints
  // nearer the protrusions' saddles was worse: side views have the hips
  // nearly on top of each other, biped seeds 1-10 2.93/7.70 -> 3.32/8.58.)
  // Measured: biped seeds 21-30 4.88/13.09 -> 3.04/9.30 mean / max % (seeds
  // 21, 26, 27, 29: ankles 14-23 % -> 5-9 %); seeds 1-20 and the real cases
  // unchanged.
  if (o.limbUncross) {
    const auto cr = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); };
    // Segments p0-p1 and q0-q1 cross (inside both).
    const auto cross = [&](const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, const Eigen::Vector2d& q0, const Eigen::Vector2d& q1) {
      const Eigen::Vector2d r = p1 - p0, t = q1 - q0;
      const double den = cr(r, t);
      if (std::abs(den) < 1e-12) return false;
      const double u = cr(q0 - p0, t) / den, w = cr(q0 - p0, r) / den;
      return u > 0 && u < 1 && w > 0 && w < 1;
    };
    const auto videoChainsCross = [&](int a, int b) {
      std::vector<int> ca = chains[a], cb = chains[b];
      ca.insert(ca.begin(), bases[a]);
      cb.insert(cb.begin(), bases[b]);
      for (size_t i = 1; i < ca.size(); ++i)
        for (size_t k = 1; k < cb.size(); ++k)
          if (!(i == 1 && k == 1) &&  // both start at the base joint
              cross(video.joints.row(ca[i - 1]).transpose(), video.joints.row(ca[i]).transpose(), video.joints.row(cb[k - 1]).transpose(),
                    video.joints.row(cb[k]).transpose()))
            return true;
      return false;
    };
    for (int a = 0; a < nL; ++a)
      for (int b = a + 1; b < nL; ++b) {
        const int pa = bestMatch.protrusion[a], pb = bestMatch.protrusion[b];
        if (pa < 0 || pb < 0 || pa == pb || bases[a] != bases[b] || chains[a].size() < 2 || chains[b].size() < 2) continue;
        if (!videoChainsCross(a, b)) continue;
        // The MVC first joints to the protrusions' leaves: crossing segments
        // say the assignment crosses the limbs over.
        const Eigen::Vector2d ha = joints.row(chains[a][0]).transpose(), hb = joints.row(chains[b][0]).transpose();
        if (cross(ha, res.protrusions[pa].leaf, hb, res.protrusions[pb].leaf)) {
          std::swap(bestMatch.protrusion[a], bestMatch.protrusion[b]);
          inLimb(a, pb) = inLimb(b, pa) = false;
        }
      }
  }
  // Two limbs sharing a protrusion take the sides their first joints (hips)
  // have in the MVC mapping along the tip's tangent; the leaves' cyclic
  // order says less when the video's legs cross. When the hips are within a
  // quarter of the protrusion's half-width of each other along it, the MVC
  // leaves' sides.
  for (int l = 0; l < nL; ++l) {
    if (bestMatch.side[l] != -1) continue;
    int l2 = -1;
    for (int m = 0; m < nL; ++m)
      if (m != l && bestMatch.side[m] == 1 && bestMatch.protrusion[m] == bestMatch.protrusion[l]) l2 = m;
    if (l2 < 0 || chains[l].size() < 2 || chains[l2].size() < 2) continue;
    const Protrusion& pr = res.protrusions[bestMatch.protrusion[l]];
    const int nb = static_cast<int>(bs.rows()), dv = std::max(1, nb / 60);
    Eigen::Vector2d t = (bs.row((pr.vertex + dv) % nb) - bs.row((pr.vertex - dv + nb) % nb)).transpose();
    if (!(t.norm() > 0)) continue;
    t.normalize();
    const double d = (joints.row(chains[l][0]) - joints.row(chains[l2][0])).dot(t.transpose());
    // Hips about on top of each other (a side view): the MVC leaves decide.
    const double dl = (joints.row(leaves[l]) - joints.row(leaves[l2])).dot(t.transpose());
    if (std::abs(d) > 0.25 * pr.sectionHalfWidth ? d > 0 : dl > 0) bestMatch.side[l] = 1, bestMatch.side[l2] = -1;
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
  // times the size ratio). Measured (mean / max %, biped): seeds 21-30
  // 3.04/9.30 -> 2.81/7.38 with the video lengths (seed 28 wrist 25 -> 15,
  // seed 29 18 -> 9), -> 2.70/6.84 with the sibling's length; seeds 1-10
  // 2.93/7.70 -> 2.85/6.84 (seed 10 wrist 17 -> 8).
  const auto placeFused = [&](int l) {
    const std::vector<int>& chain = chains[l];
    const int nb = static_cast<int>(bs.rows());
    const Eigen::Vector2d first = joints.row(chain[0]).transpose(), base = joints.row(bases[l]).transpose();
    const BoundaryPoint bp = closestBoundaryPoint(bs, first);
    std::vector<double> along(chain.size(), 0.0);  // arc from the first joint
    for (size_t m = 1; m < chain.size(); ++m)
      along[m] = along[m - 1] + scale * (video.joints.row(chain[m]) - video.joints.row(chain[m - 1])).norm();
    // A sibling limb placed in a protrusion (the other arm) gives the
    // sketch's own limb length.
    for (int s2 = 0; s2 < nL; ++s2) {
      if (s2 == l || bestMatch.protrusion[s2] < 0 || bases[s2] != bases[l] || chains[s2].size() != chain.size()) continue;
      double len = 0;
      for (size_t m = 1; m < chain.size(); ++m) len += (joints.row(chains[s2][m]) - joints.row(chains[s2][m - 1])).norm();
      if (len > 0 && along.back() > 0 && o.limbFusedSiblingLength)
        for (double& a : along) a *= len / along.back();
      break;
    }
    const double half = std::min(sketchLimbWidth, scale * leafDepth[l]);
    // Walk B_s from bp by arc length a in direction dir (+1: increasing index).
    const auto walk = [&](int dir, double a) -> std::pair<Eigen::Vector2d, Eigen::Vector2d> {
      int i = dir > 0 ? (bp.edge + 1) % nb : bp.edge;
      Eigen::Vector2d cur = bp.point;
      for (int steps = 0; steps < nb; ++steps) {
        const Eigen::Vector2d nxt = bs.row(i).transpose();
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
      if (!insidePolygon(bs, b + half * nrm)) nrm = -nrm;
      Eigen::Vector2d x = b + half * nrm;
      if (!insidePolygon(bs, x)) x = moveInside(bs, x, MoveInsideOptions{}).point;  // thinner than a limb here
      joints.row(chain[m]) = x.transpose();
    }
  };
  for (int l = 0; l < nL; ++l) {
    const int pi = bestMatch.protrusion[l];
    if (pi < 0) continue;
    const Protrusion& p0 = res.protrusions[pi];
    const std::vector<int>& chain = chains[l];
    res.leafProtrusion[leaves[l]] = pi;
    const int side = bestMatch.side[l];
    if (side == 0 && inLimb(l, pi)) {  // MVC already put the leaf in this limb
      if (o.limbSnapInterior && chains[l].size() >= 3 && p0.path.size() >= 2) {
        // its joints between the first and the leaf go onto the medial path
        const int end = std::min<int>(p0.limbEnd, static_cast<int>(p0.path.size()) - 1);
        for (size_t m = 1; m + 1 < chains[l].size(); ++m) {
          const Eigen::Vector2d x = joints.row(chains[l][m]).transpose();
          Eigen::Vector2d best = x;
          double bd = std::numeric_limits<double>::infinity();
          for (int q = 0; q < end; ++q) {
            const Eigen::Vector2d a = p0.path[q], b = p0.path[q + 1];
            const double len2 = (b - a).squaredNorm();
            const double u = len2 > 0 ? std::clamp((x - a).dot(b - a) / len2, 0.0, 1.0) : 0.0;
            const Eigen::Vector2d y = a + u * (b - a);
            if ((y - x).norm() < bd) bd = (y - x).norm(), best = y;
          }
          if (bd <= o.limbSnapWidths * p0.bodyHalfWidth) joints.row(chains[l][m]) = best.transpose();
        }
      }
      continue;
    }
    Protrusion p = p0;
    if (side != 0 && p.path.size() >= 2) {
      // Two limbs in one protrusion (legs drawn fused): each takes one half
      // of the protrusion's cross-section (across the medial path, the first
      // in the cycle on the side B_s reaches first), at the middle of its
      // half; the leaf then moves out towards the end until the outside is
      // that half's half-width ahead (the centre of its rounded end).
      const int nb = static_cast<int>(bs.rows()), dv = std::max(1, nb / 60);
      Eigen::Vector2d t = (bs.row((p.vertex + dv) % nb) - bs.row((p.vertex - dv + nb) % nb)).transpose();
      if (t.norm() > 0) t.normalize();
      Eigen::Vector2d out = bs.row(p.vertex).transpose() - p.leaf;
      if (out.norm() > 0) out.normalize();
      const double step = 0.5 / grid.s;
      const auto insideAt = [&](const Eigen::Vector2d& x) {
        const double cx = (x.x() - grid.o.x()) * grid.s, cy = (x.y() - grid.o.y()) * grid.s;
        return grid.inside(static_cast<int>(std::floor(cx)), static_cast<int>(std::floor(cy)));
      };
      const double maxReach = 4.0 * p.bodyHalfWidth + 2.0 / grid.s;
      double quarter = 0.5 * p.bodyHalfWidth;
      const int np = static_cast<int>(p.path.size());
      std::vector<Eigen::Vector2d> shifted(np);
      for (int m = 0; m < np; ++m) {
        const int a = std::max(0, m - 3), b = std::min(np - 1, m + 3);
        Eigen::Vector2d d = p.path[b] - p.path[a];
        Eigen::Vector2d nrm = d.norm() > 0 ? Eigen::Vector2d(-d.y(), d.x()).normalized() : t;
        if (nrm.dot(t) < 0) nrm = -nrm;
        double lo = 0, hi = 0;
        while (lo < maxReach && insideAt(p.path[m] - (lo + step) * nrm)) lo += step;
        while (hi < maxReach && insideAt(p.path[m] + (hi + step) * nrm)) hi += step;
        // centre of this limb's half of the section [-lo, hi]
        const double mid = 0.5 * (hi - lo);
        const double c = mid + 2 * o.limbShareOffset * (side < 0 ? 0.5 * (-lo - mid) : 0.5 * (hi - mid));
        if (m == 0) quarter = 0.25 * (lo + hi);
        shifted[m] = p.path[m] + c * nrm;
      }
      p.path = shifted;
      Eigen::Vector2d leaf = p.path[0];
      for (double a = 0; a < maxReach && insideAt(leaf + (quarter + step) * out); a += step) leaf += step * out;
      p.path.insert(p.path.begin(), leaf);
      p.leaf = leaf;
    }
    const int k = static_cast<int>(chain.size());
    joints.row(leaves[l]) = p.leaf.transpose();
    const bool moveFirst = o.limbMoveFirst && (side == 0 || o.limbShareMoveFirst);
    if (k < (moveFirst ? 2 : 3) || p.path.size() < 2) continue;
    // The joints between the leaf and the base joint go along the medial
    // path, up to its point nearest the base (or the first limb joint, which
    // then keeps its MVC place), spaced by the video bone lengths.
    std::vector<int> full = chain;
    if (moveFirst) full.insert(full.begin(), bases[l]);
    const int kf = static_cast<int>(full.size());
    const Eigen::Vector2d anchor = joints.row(full[0]).transpose();
    double arc = 0, arcAnchor = 0, bd = inf;
    for (size_t m = 0; m < p.path.size(); ++m) {
      if (m > 0) arc += (p.path[m] - p.path[m - 1]).norm();
      const double d = (p.path[m] - anchor).norm();
      if (d < bd) bd = d, arcAnchor = arc;
    }
    std::vector<double> fromLeaf(kf, 0.0);
    for (int m = kf - 2; m >= 0; --m)
      fromLeaf[m] = fromLeaf[m + 1] + (video.joints.row(full[m]) - video.joints.row(full[m + 1])).norm();
    if (!(fromLeaf[0] > 0)) continue;
    for (int m = 1; m < kf - 1; ++m)
      joints.row(full[m]) = alongPath(p.path, arcAnchor * fromLeaf[m] / fromLeaf[0]).transpose();
  }
  if (o.limbFusedAlongSide)
    for (int l = 0; l < nL; ++l)
      if (bestMatch.protrusion[l] < 0 && chains[l].size() >= 3) placeFused(l);
}

}  // namespace

MappingResult mapSkeletonToSketch(const Skeleton& video, const Eigen::MatrixX2d& bv, const Eigen::MatrixX2d& bs,
                                  const MappingOptions& o) {
  MappingResult res;
  auto fail = [&](const std::string& msg) {
    res.status = MappingStatus::Failed;
    res.message = msg;
    return res;
  };
  if (const std::string p = skeletonProblem(video); !p.empty()) return fail("video skeleton: " + p);

  res.match = matchShapes(bv, bs, o.match);
  if (res.match.status != ShapeMatchStatus::Ok) return fail("shape matching: " + res.match.message);

  const int J = video.jointCount();
  const auto name = [&](int j) {
    return j < static_cast<int>(video.names.size()) ? video.names[j] : "j" + std::to_string(j);
  };
  // Eq. 1 with the joints moved inside B_v first.
  res.videoJoints = video.joints;
  MoveInsideOptions vin;
  vin.depth = o.videoInsideDepth;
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

  // Keep the mapped joints inside the sketch silhouette.
  const double diag = (bs.colwise().maxCoeff() - bs.colwise().minCoeff()).norm();
  MoveInsideOptions sin;
  sin.depth = o.sketchInsideDepth;
  sin.toRidge = o.sketchToRidge;
  sin.maxDepth = o.sketchRidgeMaxFraction * diag;
  for (int j = 0; j < J; ++j) {
    const MovedPoint mp = moveInside(bs, joints.row(j).transpose(), sin);
    if (mp.moved) {
      res.warnings.push_back("mapped joint " + std::to_string(j) + " (" + name(j) + ") fell outside the sketch boundary; moved " +
                             fmt(mp.distance) + " px inside");
      joints.row(j) = mp.point.transpose();
    }
  }
  res.root = chooseRoot(video);
  if (o.limbPlacement && J >= 3) placeLimbs(video, bv, bs, res.root, o, joints, res);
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
