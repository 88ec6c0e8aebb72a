// Shape matching B_v -> B_s: cyclic DP over shape descriptors, and non-rigid
// CPD followed by an order-preserving snap. See shape_match.h.
#include "sketchanim/geometry/shape_match.h"

#include "sketchanim/core/option_check.h"
#include "sketchanim/geometry/contour.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace sketchanim {

namespace {

constexpr double kPi = 3.14159265358979323846;

// The DP matcher's fixed tuning: both boundaries resampled to kDpSamples
// points; a pair's cost weighs the multi-scale turning angle, the shape
// context's chi^2 (kRadialBins x kAngularBins, angles from the tangent) and
// the distance between normalised positions (the characters roughly
// upright in both pictures); a non-diagonal step (one point matched to
// several) costs kDpSkipPenalty more.
constexpr int kDpSamples = 128;
constexpr double kCurvatureWeight = 1.0;
constexpr double kShapeContextWeight = 1.0;
constexpr double kPositionWeight = 0.5;
constexpr double kDpSkipPenalty = 0.1;
constexpr int kRadialBins = 5;
constexpr int kAngularBins = 12;
// CPD's fixed tuning (normalised units: each shape centred and scaled to
// unit RMS radius): Gaussian kernel width beta, smoothness lambda, outlier
// weight w, EM iterations and stop tolerance on sigma^2, and the snap's
// penalty per non-diagonal step.
constexpr double kCpdBeta = 1.0;
constexpr double kCpdLambda = 3.0;
constexpr double kCpdOutlierWeight = 0.1;
constexpr int kCpdMaxIterations = 100;
constexpr double kCpdTolerance = 1e-5;
constexpr double kCpdSnapSkipPenalty = 0.02;
// A mirrored match must score below (1 - kMirrorMargin) times the direct one.
constexpr double kMirrorMargin = 0.15;

// Cumulative arc length: #P+1 entries, cum[0] = 0, cum[#P] = perimeter.
std::vector<double> cumulativeLength(const Eigen::MatrixX2d& poly) {
  const int n = static_cast<int>(poly.rows());
  std::vector<double> cum(n + 1, 0.0);
  for (int i = 0; i < n; ++i) cum[i + 1] = cum[i] + (poly.row((i + 1) % n) - poly.row(i)).norm();
  return cum;
}

// Fractional vertex index of the point at arc length s (taken mod perimeter).
double arcToParam(const std::vector<double>& cum, double s) {
  const int n = static_cast<int>(cum.size()) - 1;
  const double L = cum[n];
  s = std::fmod(s, L);
  if (s < 0) s += L;
  auto it = std::upper_bound(cum.begin(), cum.end(), s);
  int i = std::clamp(static_cast<int>(it - cum.begin()) - 1, 0, n - 1);
  const double len = cum[i + 1] - cum[i];
  const double f = len > 0 ? std::clamp((s - cum[i]) / len, 0.0, 1.0) : 0.0;
  double t = i + f;
  if (t >= n) t -= n;
  return t;
}

// m points evenly spaced by arc length, the first at vertex 0.
Eigen::MatrixX2d resample(const Eigen::MatrixX2d& poly, int m) {
  const auto cum = cumulativeLength(poly);
  const double L = cum.back();
  Eigen::MatrixX2d out(m, 2);
  for (int k = 0; k < m; ++k) out.row(k) = pointAtParam(poly, arcToParam(cum, L * k / m)).transpose();
  return out;
}

struct Frame {
  Eigen::RowVector2d centre;
  double scale = 1;  // RMS radius
};

Frame normalisingFrame(const Eigen::MatrixX2d& pts) {
  Frame f;
  f.centre = pts.colwise().mean();
  f.scale = std::sqrt((pts.rowwise() - f.centre).rowwise().squaredNorm().mean());
  if (!(f.scale > 0)) f.scale = 1;
  return f;
}

Eigen::MatrixX2d normalise(const Eigen::MatrixX2d& pts, const Frame& f) {
  return (pts.rowwise() - f.centre) / f.scale;
}

double wrapAngle(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

// ---------------- DP descriptors ----------------

struct Descriptors {
  Eigen::MatrixXd turning;  // #M by #scales, signed turning angle at each scale
  Eigen::MatrixXd context;  // #M by (radial*angular), normalised histogram
  Eigen::MatrixX2d pos;     // #M by 2, normalised positions
};

Descriptors describe(const Eigen::MatrixX2d& p) {
  const int m = static_cast<int>(p.rows());
  Descriptors d;
  d.pos = p;
  std::vector<int> scales;
  for (int s = 1; s < m / 2 && s <= 16; s *= 2) scales.push_back(s);
  d.turning.resize(m, static_cast<int>(scales.size()));
  for (int i = 0; i < m; ++i) {
    for (size_t k = 0; k < scales.size(); ++k) {
      const int s = scales[k];
      const Eigen::Vector2d a = (p.row(i) - p.row((i - s + m) % m)).transpose();
      const Eigen::Vector2d b = (p.row((i + s) % m) - p.row(i)).transpose();
      d.turning(i, static_cast<int>(k)) = std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
    }
  }
  // Shape context, radii relative to the mean pairwise distance.
  double meanDist = 0;
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) meanDist += (p.row(i) - p.row(j)).norm();
  meanDist /= std::max(1, m * (m - 1));
  if (!(meanDist > 0)) meanDist = 1;
  const int R = kRadialBins, A = kAngularBins;
  const double rMin = 0.125, rMax = 2.0;
  const double logMin = std::log(rMin), logSpan = std::log(rMax) - std::log(rMin);
  d.context = Eigen::MatrixXd::Zero(m, R * A);
  for (int i = 0; i < m; ++i) {
    const Eigen::Vector2d t = (p.row((i + 1) % m) - p.row((i - 1 + m) % m)).transpose();
    const double ref = std::atan2(t.y(), t.x());  // relative to the tangent: rotation invariant
    for (int j = 0; j < m; ++j) {
      if (j == i) continue;
      const Eigen::Vector2d v = (p.row(j) - p.row(i)).transpose();
      const double r = v.norm() / meanDist;
      int rb = static_cast<int>(std::floor((std::log(std::max(r, 1e-12)) - logMin) / logSpan * R));
      rb = std::clamp(rb, 0, R - 1);
      double th = std::atan2(v.y(), v.x()) - ref;
      th = std::fmod(th, 2 * kPi);
      if (th < 0) th += 2 * kPi;
      const int ab = std::clamp(static_cast<int>(th / (2 * kPi) * A), 0, A - 1);
      d.context(i, rb * A + ab) += 1.0;
    }
    d.context.row(i) /= std::max(1, m - 1);
  }
  return d;
}

Eigen::MatrixXd descriptorCost(const Descriptors& a, const Descriptors& b) {
  const int n = static_cast<int>(a.pos.rows()), m = static_cast<int>(b.pos.rows());
  const int S = static_cast<int>(std::min(a.turning.cols(), b.turning.cols()));
  Eigen::MatrixXd c(n, m);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      double turn = 0;
      for (int s = 0; s < S; ++s) turn += std::abs(wrapAngle(a.turning(i, s) - b.turning(j, s)));
      turn = S > 0 ? turn / (S * kPi) : 0.0;
      double chi = 0;
      for (int k = 0; k < a.context.cols(); ++k) {
        const double h = a.context(i, k), g = b.context(j, k);
        if (h + g > 0) chi += (h - g) * (h - g) / (h + g);
      }
      chi *= 0.5;
      const double pos = std::min(1.0, (a.pos.row(i) - b.pos.row(j)).norm() / 2.0);
      c(i, j) = kCurvatureWeight * turn + kShapeContextWeight * chi + kPositionWeight * pos;
    }
  }
  return c;
}

// One matcher's answer on one candidate B_v: a param on B_s per B_v point.
struct CoreResult {
  Eigen::VectorXd param;
  Eigen::MatrixX2d deformed;
  double score = std::numeric_limits<double>::infinity();
  std::string start;
};

CoreResult runDp(const Eigen::MatrixX2d& bv, const Eigen::MatrixX2d& bs) {
  const int M = kDpSamples;
  const Eigen::MatrixX2d rv = resample(bv, M), rs = resample(bs, M);
  const Eigen::MatrixX2d nv = normalise(rv, normalisingFrame(rv));
  const Eigen::MatrixX2d ns = normalise(rs, normalisingFrame(rs));
  const Eigen::MatrixXd cost = descriptorCost(describe(nv), describe(ns));
  double total = 0;
  std::vector<double> a = alignCyclic(cost, kDpSkipPenalty, {}, &total);
  a.push_back(a[0] + M);

  const auto cumV = cumulativeLength(bv), cumS = cumulativeLength(bs);
  const double Lv = cumV.back(), Ls = cumS.back();
  const int n = static_cast<int>(bv.rows());
  CoreResult r;
  r.param.resize(n);
  for (int i = 0; i < n; ++i) {
    const double u = cumV[i] / Lv * M;
    const int k = std::clamp(static_cast<int>(std::floor(u)), 0, M - 1);
    const double f = u - k;
    const double idx = a[k] * (1 - f) + a[k + 1] * f;
    r.param(i) = arcToParam(cumS, idx / M * Ls);
  }
  r.score = total;
  r.start = "offset " + std::to_string(static_cast<int>(std::lround(a[0])) % M);
  return r;
}

// ---------------- CPD ----------------

Eigen::MatrixXd gaussianKernel(const Eigen::MatrixX2d& a, const Eigen::MatrixX2d& b, double beta) {
  Eigen::MatrixXd g(a.rows(), b.rows());
  const double k = 1.0 / (2 * beta * beta);
  for (int i = 0; i < a.rows(); ++i)
    for (int j = 0; j < b.rows(); ++j) g(i, j) = std::exp(-k * (a.row(i) - b.row(j)).squaredNorm());
  return g;
}

// Non-rigid CPD (Myronenko & Song 2010, Fig. 4): moves Y (#M by 2) onto X
// (#N by 2). Returns the kernel coefficients W (#M by 2); the field is
// T(y) = y + sum_k g(y, Y_k) W_k.
Eigen::MatrixX2d cpdNonRigid(const Eigen::MatrixX2d& X, const Eigen::MatrixX2d& Y) {
  const int N = static_cast<int>(X.rows()), M = static_cast<int>(Y.rows());
  const double D = 2.0;
  const Eigen::MatrixXd G = gaussianKernel(Y, Y, kCpdBeta);
  Eigen::MatrixX2d W = Eigen::MatrixX2d::Zero(M, 2);
  double sigma2 = 0;
  for (int m = 0; m < M; ++m) sigma2 += (X.rowwise() - Y.row(m)).rowwise().squaredNorm().sum();
  sigma2 /= D * M * N;
  const double w = kCpdOutlierWeight;
  Eigen::MatrixX2d T = Y;
  Eigen::MatrixXd P(M, N);
  for (int it = 0; it < kCpdMaxIterations; ++it) {
    const double c = std::pow(2 * kPi * sigma2, D / 2) * w / (1 - w) * M / N;
    for (int n = 0; n < N; ++n) {
      double den = c;
      for (int m = 0; m < M; ++m) {
        P(m, n) = std::exp(-(X.row(n) - T.row(m)).squaredNorm() / (2 * sigma2));
        den += P(m, n);
      }
      P.col(n) /= std::max(den, 1e-300);
    }
    const Eigen::VectorXd P1 = P.rowwise().sum();
    const Eigen::VectorXd Pt1 = P.colwise().sum().transpose();
    const double Np = P1.sum();
    const Eigen::MatrixX2d PX = P * X;
    // (d(P1) G + lambda sigma2 I) W = P X - d(P1) Y
    Eigen::MatrixXd A = P1.asDiagonal() * G;
    A.diagonal().array() += kCpdLambda * sigma2;
    W = A.partialPivLu().solve(PX - P1.asDiagonal() * Y);
    T = Y + G * W;
    const double old = sigma2;
    double num = 0;
    for (int n = 0; n < N; ++n) num += Pt1(n) * X.row(n).squaredNorm();
    num -= 2 * (PX.array() * T.array()).sum();
    for (int m = 0; m < M; ++m) num += P1(m) * T.row(m).squaredNorm();
    sigma2 = std::max(num / (Np * D), 1e-10);
    if (std::abs(old - sigma2) / sigma2 < kCpdTolerance || sigma2 <= 1e-10) break;
  }
  return W;
}

CoreResult runCpd(const Eigen::MatrixX2d& bv, const Eigen::MatrixX2d& bs, const CpdOptions& o) {
  const int nv = static_cast<int>(bv.rows()), ns = static_cast<int>(bs.rows());
  const Eigen::MatrixX2d subV = resample(bv, std::min(nv, std::max(16, o.maxPoints)));
  const Eigen::MatrixX2d subS = resample(bs, std::min(ns, std::max(16, o.maxPoints)));
  const Frame fv = normalisingFrame(subV), fs = normalisingFrame(subS);
  const Eigen::MatrixX2d X = normalise(subS, fs);
  const Eigen::MatrixX2d Xfull = normalise(bs, fs);
  std::vector<double> rotations = o.startRotationsDeg;
  if (rotations.empty()) rotations.push_back(0.0);
  CoreResult best;
  for (double deg : rotations) {
    const double th = deg * kPi / 180.0;
    Eigen::Matrix2d R;
    R << std::cos(th), -std::sin(th), std::sin(th), std::cos(th);
    const Eigen::MatrixX2d Y = normalise(subV, fv) * R.transpose();
    const Eigen::MatrixX2d Yfull = normalise(bv, fv) * R.transpose();
    const Eigen::MatrixX2d W = cpdNonRigid(X, Y);
    const Eigen::MatrixX2d T = Yfull + gaussianKernel(Yfull, Y, kCpdBeta) * W;
    // Order-preserving snap of the deformed points onto B_s.
    Eigen::MatrixXd cost(nv, ns);
    for (int i = 0; i < nv; ++i) cost.row(i) = (Xfull.rowwise() - T.row(i)).rowwise().norm().transpose();
    int j0 = 0;
    cost.row(0).minCoeff(&j0);
    std::vector<int> starts;
    const int win = std::max(2, ns / 6);
    for (int d = -win; d <= win; ++d) starts.push_back(((j0 + d) % ns + ns) % ns);
    std::sort(starts.begin(), starts.end());
    starts.erase(std::unique(starts.begin(), starts.end()), starts.end());
    double snap = 0;
    const std::vector<double> a = alignCyclic(cost, kCpdSnapSkipPenalty, starts, &snap);
    const double bend = (T - Yfull).rowwise().norm().mean();
    const double score = snap + 0.5 * bend;
    if (score < best.score) {
      best.score = score;
      best.param.resize(nv);
      for (int i = 0; i < nv; ++i) best.param(i) = std::fmod(a[i], static_cast<double>(ns));
      best.deformed = (T * fs.scale).rowwise() + fs.centre;
      char buf[64];
      std::snprintf(buf, sizeof buf, "rot %g", deg);
      best.start = buf;
    }
  }
  return best;
}

}  // namespace

std::string toString(ShapeMatchMethod m) { return m == ShapeMatchMethod::Cpd ? "cpd" : "dp"; }

Eigen::Vector2d pointAtParam(const Eigen::MatrixX2d& poly, double t) {
  const int n = static_cast<int>(poly.rows());
  t = std::fmod(t, static_cast<double>(n));
  if (t < 0) t += n;
  int i = static_cast<int>(std::floor(t));
  if (i >= n) i = n - 1;
  const double f = t - i;
  return ((1 - f) * poly.row(i) + f * poly.row((i + 1) % n)).transpose();
}

int cyclicOrderViolations(const Eigen::VectorXd& param, double n, double tolerance) {
  // Forward steps (mod n, closing step included) of a closed sequence sum to a
  // whole number of turns; a monotone cyclic map makes exactly one (or zero
  // when constant). Every step backwards adds an extra turn.
  const int k = static_cast<int>(param.size());
  if (k < 2) return 0;
  double turn = 0;
  for (int i = 0; i < k; ++i) {
    double d = std::fmod(param((i + 1) % k) - param(i), n);
    if (d < 0) d += n;
    if (d > n - tolerance) d = 0;  // a tiny step backwards
    turn += d;
  }
  const int turns = static_cast<int>(std::lround(turn / n));
  return std::max(0, turns - 1);
}

std::vector<double> alignCyclic(const Eigen::MatrixXd& cost, double skipPenalty,
                                const std::vector<int>& startsIn, double* totalCost) {
  const int n = static_cast<int>(cost.rows()), m = static_cast<int>(cost.cols());
  assert(n > 0 && m > 0);
  std::vector<int> starts = startsIn;
  if (starts.empty()) {
    starts.resize(m);
    for (int k = 0; k < m; ++k) starts[k] = k;
  }
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> prev(m), cur(m);
  // Pass 1: the best start by the DP cost alone.
  auto run = [&](int k, std::vector<unsigned char>* moves) {
    for (int i = 0; i < n; ++i) {
      for (int c = 0; c < m; ++c) {
        const double here = cost(i, (k + c) % m);
        double best = inf;
        unsigned char mv = 0;
        if (i == 0 && c == 0) {
          best = 0;
        } else {
          if (i > 0 && c > 0 && prev[c - 1] < best) best = prev[c - 1], mv = 1;        // diagonal
          if (i > 0 && prev[c] + skipPenalty < best) best = prev[c] + skipPenalty, mv = 2;  // next a, same b
          if (c > 0 && cur[c - 1] + skipPenalty < best) best = cur[c - 1] + skipPenalty, mv = 3;  // same a, next b
        }
        cur[c] = best + here;
        if (moves) (*moves)[static_cast<size_t>(i) * m + c] = mv;
      }
      std::swap(prev, cur);
    }
    return prev[m - 1];
  };
  int bestK = starts[0];
  double bestCost = inf;
  for (int k : starts) {
    const double c = run(k, nullptr);
    if (c < bestCost) bestCost = c, bestK = k;
  }
  std::vector<unsigned char> moves(static_cast<size_t>(n) * m);
  run(bestK, &moves);
  std::vector<double> sum(n, 0.0), count(n, 0.0);
  int i = n - 1, c = m - 1, steps = 0;
  while (true) {
    sum[i] += c;
    count[i] += 1;
    ++steps;
    const unsigned char mv = moves[static_cast<size_t>(i) * m + c];
    if (mv == 0) break;
    if (mv == 1) --i, --c;
    else if (mv == 2) --i;
    else --c;
  }
  std::vector<double> out(n);
  for (int a = 0; a < n; ++a) out[a] = bestK + sum[a] / count[a];
  if (totalCost) *totalCost = bestCost / steps;
  return out;
}

void ShapeMatchOptions::check() const {
  if (cpd.maxPoints < 16 || cpd.maxPoints > 2000) throwBadOption("ShapeMatchOptions", "cpd.maxPoints", cpd.maxPoints, "in 16..2000");
  for (double deg : cpd.startRotationsDeg)
    if (!std::isfinite(deg)) throwBadOption("ShapeMatchOptions", "cpd.startRotationsDeg", deg, "finite");
}

ShapeMatchResult matchShapes(const Eigen::MatrixX2d& bv, const Eigen::MatrixX2d& bs,
                             const ShapeMatchOptions& options) {
  options.check();
  ShapeMatchResult res;
  auto fail = [&](const std::string& msg) {
    res.status = ShapeMatchStatus::DegenerateInput;
    res.message = msg;
    return res;
  };
  if (bv.rows() < 8) return fail("video boundary has fewer than 8 points");
  if (bs.rows() < 8) return fail("sketch boundary has fewer than 8 points");
  if (!bv.allFinite() || !bs.allFinite()) return fail("boundary has non-finite coordinates");
  const double av = signedArea(bv), as = signedArea(bs);
  if (!(av > 0)) return fail("video boundary has zero or negative signed area (must be positive)");
  if (!(as > 0)) return fail("sketch boundary has zero or negative signed area (must be positive)");

  const int n = static_cast<int>(bv.rows());
  auto run = [&](const Eigen::MatrixX2d& v) {
    return options.method == ShapeMatchMethod::Cpd ? runCpd(v, bs, options.cpd) : runDp(v, bs);
  };
  CoreResult best = run(bv);
  bool mirrored = false;
  if (options.allowMirror) {
    // Mirror left-right about the centroid x and reverse the order, so the
    // candidate has positive area again; candidate point r is original n-1-r.
    const double cx = bv.col(0).mean();
    Eigen::MatrixX2d m(n, 2);
    for (int r = 0; r < n; ++r) m.row(r) << 2 * cx - bv(n - 1 - r, 0), bv(n - 1 - r, 1);
    CoreResult alt = run(m);
    if (alt.score < (1.0 - kMirrorMargin) * best.score) {
      CoreResult back = alt;
      for (int r = 0; r < n; ++r) {
        back.param(n - 1 - r) = alt.param(r);
        if (alt.deformed.rows() == n) back.deformed.row(n - 1 - r) = alt.deformed.row(r);
      }
      back.start = "mirrored " + alt.start;
      best = back;
      mirrored = true;
    }
  }
  res.sketchParam = best.param;
  res.matched.resize(n, 2);
  for (int i = 0; i < n; ++i) res.matched.row(i) = pointAtParam(bs, best.param(i)).transpose();
  res.deformed = best.deformed.rows() == n ? best.deformed : res.matched;
  res.mirrored = mirrored;
  res.score = best.score;
  res.startUsed = best.start;
  return res;
}

}  // namespace sketchanim
