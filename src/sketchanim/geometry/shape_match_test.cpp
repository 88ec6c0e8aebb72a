// Shape matching: known deformations (affine + non-rigid warp, cyclic shift,
// different resampling) recovered by both matchers, order preservation,
// degenerate input, determinism, mirrored matches.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

#include "sketchanim/geometry/shape_match.h"
#include "test_util.h"

using namespace sketchanim;

namespace {

// A lopsided blob with 3 and 5 lobes (no symmetry), radius ~100 px, centred
// at (200, 200). theta runs forward, so the shoelace area is positive.
Eigen::Vector2d blob(double t) {
  const double r = 100 * (1 + 0.3 * std::cos(3 * t) + 0.15 * std::sin(5 * t + 0.4));
  return {200 + r * std::cos(t), 200 + r * std::sin(t)};
}

// Affine + smooth non-rigid warp of the plane (orientation preserving).
Eigen::Vector2d warp(const Eigen::Vector2d& p) {
  Eigen::Matrix2d A;
  A << 1.3, 0.2, -0.1, 0.9;
  Eigen::Vector2d q = A * (p - Eigen::Vector2d(200, 200)) + Eigen::Vector2d(420, 310);
  q.x() += 8 * std::sin(q.y() / 60);
  q.y() += 6 * std::cos(q.x() / 70);
  return q;
}

// n points of a closed curve, evenly spaced in arc length, starting at arc
// fraction `start`. params (optional) gets each point's curve parameter.
Eigen::MatrixX2d sampleCurve(const std::function<Eigen::Vector2d(double)>& f, int n, double start,
                             std::vector<double>* params = nullptr) {
  const int fine = 4000;
  std::vector<double> cum(fine + 1, 0.0);
  for (int k = 0; k < fine; ++k)
    cum[k + 1] = cum[k] + (f(2 * M_PI * (k + 1) / fine) - f(2 * M_PI * k / fine)).norm();
  Eigen::MatrixX2d out(n, 2);
  if (params) params->assign(n, 0.0);
  for (int i = 0; i < n; ++i) {
    double s = std::fmod(start + static_cast<double>(i) / n, 1.0) * cum[fine];
    int k = static_cast<int>(std::upper_bound(cum.begin(), cum.end(), s) - cum.begin()) - 1;
    k = std::clamp(k, 0, fine - 1);
    const double t = 2 * M_PI * (k + (s - cum[k]) / (cum[k + 1] - cum[k])) / fine;
    out.row(i) = f(t).transpose();
    if (params) (*params)[i] = t;
  }
  return out;
}

double bboxDiag(const Eigen::MatrixX2d& p) { return (p.colwise().maxCoeff() - p.colwise().minCoeff()).norm(); }

struct KnownPair {
  Eigen::MatrixX2d video, sketch, truth;  // truth: the true sketch point of each video point
};

KnownPair knownPair() {
  KnownPair k;
  std::vector<double> t;
  k.video = sampleCurve(blob, 200, 0.0, &t);
  k.sketch = sampleCurve([](double s) { return warp(blob(s)); }, 170, 0.37);
  k.truth.resize(k.video.rows(), 2);
  for (int i = 0; i < k.video.rows(); ++i) k.truth.row(i) = warp(blob(t[i])).transpose();
  return k;
}

double meanError(const ShapeMatchResult& r, const Eigen::MatrixX2d& truth) {
  return (r.matched - truth).rowwise().norm().mean();
}

}  // namespace

TEST(ShapeMatch, TestShapesArePositive) {
  const KnownPair k = knownPair();
  double a = 0;
  for (int i = 0; i < k.sketch.rows(); ++i) {
    const int j = (i + 1) % k.sketch.rows();
    a += k.sketch(i, 0) * k.sketch(j, 1) - k.sketch(j, 0) * k.sketch(i, 1);
  }
  EXPECT_GT(a, 0);
}

TEST(ShapeMatch, DpRecoversKnownDeformation) {
  const KnownPair k = knownPair();
  ShapeMatchOptions o;
  o.method = ShapeMatchMethod::Dp;
  const ShapeMatchResult r = matchShapes(k.video, k.sketch, o);
  ASSERT_EQ(r.status, ShapeMatchStatus::Ok) << r.message;
  ASSERT_EQ(r.matched.rows(), k.video.rows());
  EXPECT_LT(meanError(r, k.truth), 0.02 * bboxDiag(k.sketch));
  EXPECT_EQ(cyclicOrderViolations(r.sketchParam, static_cast<double>(k.sketch.rows())), 0);
  EXPECT_FALSE(r.mirrored);
}

TEST(ShapeMatch, CpdRecoversKnownDeformation) {
  const KnownPair k = knownPair();
  ShapeMatchOptions o;
  o.method = ShapeMatchMethod::Cpd;
  o.cpd.startRotationsDeg = {0.0, 180.0};
  const ShapeMatchResult r = matchShapes(k.video, k.sketch, o);
  ASSERT_EQ(r.status, ShapeMatchStatus::Ok) << r.message;
  // CPD's smooth field does not follow the shear exactly: looser than DP.
  EXPECT_LT(meanError(r, k.truth), 0.03 * bboxDiag(k.sketch));
  EXPECT_EQ(cyclicOrderViolations(r.sketchParam, static_cast<double>(k.sketch.rows())), 0);
  EXPECT_EQ(r.startUsed, "rot 0");
  ASSERT_EQ(r.deformed.rows(), k.video.rows());
  // The deformed boundary lies near B_s.
  EXPECT_LT((r.deformed - k.truth).rowwise().norm().mean(), 0.05 * bboxDiag(k.sketch));
}

TEST(ShapeMatch, MatchedPointsLieOnSketchBoundary) {
  const KnownPair k = knownPair();
  const ShapeMatchResult r = matchShapes(k.video, k.sketch);
  for (int i = 0; i < r.matched.rows(); ++i) {
    EXPECT_GE(r.sketchParam(i), 0.0);
    EXPECT_LT(r.sketchParam(i), static_cast<double>(k.sketch.rows()));
    EXPECT_LT((r.matched.row(i).transpose() - pointAtParam(k.sketch, r.sketchParam(i))).norm(), 1e-9);
  }
}

TEST(ShapeMatch, OrderPreservedOnUnrelatedShapes) {
  // A star vs a rounded rectangle: no good match exists, order must still hold.
  const Eigen::MatrixX2d star = sampleCurve(
      [](double t) {
        const double r = 60 * (1 + 0.5 * std::cos(5 * t));
        return Eigen::Vector2d(100 + r * std::cos(t), 100 + r * std::sin(t));
      },
      150, 0.1);
  const Eigen::MatrixX2d rect = sampleCurve(
      [](double t) {
        const double c = std::cos(t), s = std::sin(t);
        return Eigen::Vector2d(300 + 120 * std::copysign(std::pow(std::abs(c), 0.3), c),
                               200 + 50 * std::copysign(std::pow(std::abs(s), 0.3), s));
      },
      230, 0.6);
  for (auto m : {ShapeMatchMethod::Dp, ShapeMatchMethod::Cpd}) {
    ShapeMatchOptions o;
    o.method = m;
    o.cpd.startRotationsDeg = {0.0};  // one start keeps the sanitizer job fast
    o.cpd.maxPoints = 80;
    const ShapeMatchResult r = matchShapes(star, rect, o);
    ASSERT_EQ(r.status, ShapeMatchStatus::Ok);
    EXPECT_EQ(cyclicOrderViolations(r.sketchParam, static_cast<double>(rect.rows())), 0) << toString(m);
  }
}

TEST(ShapeMatch, OrderViolationsDetected) {
  Eigen::VectorXd p(6);
  p << 0, 1, 2, 3, 4, 5;
  EXPECT_EQ(cyclicOrderViolations(p, 10), 0);
  p << 7, 8, 9, 0.5, 2, 3;  // wraps once: fine
  EXPECT_EQ(cyclicOrderViolations(p, 10), 0);
  p << 0, 1, 3, 2, 4, 5;  // one step back
  EXPECT_EQ(cyclicOrderViolations(p, 10), 1);
  p << 0, 4, 8, 2, 6, 9;  // two turns
  EXPECT_EQ(cyclicOrderViolations(p, 10), 1);
}

TEST(ShapeMatch, AlignCyclicFindsShift) {
  // cost(a, b) = cyclic distance between a and b - 13: the best alignment is the shift.
  const int n = 40;
  Eigen::MatrixXd cost(n, n);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      const int d = ((b - 13 - a) % n + n) % n;
      cost(a, b) = std::min(d, n - d);
    }
  double total = -1;
  const std::vector<double> f = alignCyclic(cost, 0.5, {}, &total);
  ASSERT_EQ(static_cast<int>(f.size()), n);
  for (int a = 0; a < n; ++a) EXPECT_DOUBLE_EQ(f[a], 13 + a);
  EXPECT_DOUBLE_EQ(total, 0.0);
}

TEST(ShapeMatch, DegenerateInput) {
  Eigen::MatrixX2d tiny(4, 2);
  tiny << 0, 0, 0, 1, 1, 1, 1, 0;
  const KnownPair k = knownPair();
  EXPECT_EQ(matchShapes(tiny, k.sketch).status, ShapeMatchStatus::DegenerateInput);
  EXPECT_EQ(matchShapes(k.video, tiny).status, ShapeMatchStatus::DegenerateInput);
  const Eigen::MatrixX2d reversed = k.video.colwise().reverse();  // negative area
  const ShapeMatchResult r = matchShapes(reversed, k.sketch);
  EXPECT_EQ(r.status, ShapeMatchStatus::DegenerateInput);
  EXPECT_NE(r.message.find("area"), std::string::npos);
}

TEST(ShapeMatch, Deterministic) {
  const KnownPair k = knownPair();
  for (auto m : {ShapeMatchMethod::Dp, ShapeMatchMethod::Cpd}) {
    ShapeMatchOptions o;
    o.method = m;
    o.cpd.startRotationsDeg = {0.0};
    const ShapeMatchResult a = matchShapes(k.video, k.sketch, o), b = matchShapes(k.video, k.sketch, o);
    EXPECT_EQ(a.matched, b.matched);
    EXPECT_EQ(a.sketchParam, b.sketchParam);
  }
}

TEST(ShapeMatch, MirroredCharacterMatchedWhenAllowed) {
  // The sketch is the video shape mirrored left-right (and re-oriented).
  const KnownPair k = knownPair();
  const int n = static_cast<int>(k.video.rows());
  Eigen::MatrixX2d mirrored(n, 2);
  for (int i = 0; i < n; ++i) mirrored.row(i) << 600 - k.video(n - 1 - i, 0), k.video(n - 1 - i, 1);
  ShapeMatchOptions o;
  o.allowMirror = true;
  const ShapeMatchResult r = matchShapes(k.video, mirrored, o);
  ASSERT_EQ(r.status, ShapeMatchStatus::Ok);
  EXPECT_TRUE(r.mirrored);
  // Video point i is mirrored point n-1-i.
  double err = 0;
  for (int i = 0; i < n; ++i) err += (r.matched.row(i) - mirrored.row(n - 1 - i)).norm();
  EXPECT_LT(err / n, 0.02 * bboxDiag(mirrored));
  // The map runs backwards along B_s: forwards after reversing.
  EXPECT_EQ(cyclicOrderViolations(r.sketchParam.reverse(), static_cast<double>(n)), 0);
}

TEST(ShapeMatchOptions, CheckNamesTheFieldAndTheValue) {
  using sketchanim::testing::invalidArgumentMessage;
  EXPECT_EQ(invalidArgumentMessage([] { ShapeMatchOptions{}.check(); }), "");
  ShapeMatchOptions o;
  o.cpd.maxPoints = 5000;
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "ShapeMatchOptions::cpd.maxPoints must be in 16..2000 (got 5000)");
  o = {};
  o.cpd.startRotationsDeg = {0.0, std::numeric_limits<double>::quiet_NaN()};
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "ShapeMatchOptions::cpd.startRotationsDeg must be finite (got nan)");
  Eigen::MatrixX2d square(8, 2);
  square << 0, 0, 1, 0, 2, 0, 2, 1, 2, 2, 1, 2, 0, 2, 0, 1;
  EXPECT_THROW(matchShapes(square, square, o), std::invalid_argument);
}
