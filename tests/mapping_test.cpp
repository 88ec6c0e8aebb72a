// Skeleton mapping on a hand-made pair: a rectangle body with a head bump in
// the video, the same shape stretched (x 1.8, y 1.3) and moved in the sketch.
// MVC are linearly precise, so with a correct boundary match the joints map
// to the stretched joints. Plus warnings, failure status, pose matching and
// determinism.
#include <gtest/gtest.h>

#include <cmath>

#include "sketchanim/mapping.h"
#include "sketchanim/mvc.h"

using namespace sketchanim;

namespace {

// Outline with positive shoelace area: body [100,200] x [100,300] (y down),
// a head bump of radius 30 on top centred at x = 150. Evenly spaced, ~2 px.
Eigen::MatrixX2d bodyWithBump() {
  std::vector<Eigen::Vector2d> corners;
  // Positive area on (x, y) numbers = clockwise on screen: go top-left ->
  // top edge to the right (over the bump) -> down the right side -> ...
  // (x right, y down: (100,100) -> (200,100) -> (200,300) -> (100,300)).
  std::vector<Eigen::Vector2d> path;
  path.push_back({100, 100});
  path.push_back({120, 100});
  for (int k = 0; k <= 24; ++k) {  // semicircle above the top edge, from x=120 to x=180
    const double a = M_PI - M_PI * k / 24;
    path.push_back({150 + 30 * std::cos(a), 100 - 30 * std::sin(a)});
  }
  path.push_back({200, 100});
  path.push_back({200, 300});
  path.push_back({100, 300});
  // Resample evenly at ~2 px.
  std::vector<double> cum(path.size() + 1, 0.0);
  for (size_t i = 0; i < path.size(); ++i) cum[i + 1] = cum[i] + (path[(i + 1) % path.size()] - path[i]).norm();
  const int n = static_cast<int>(cum.back() / 3.0);
  Eigen::MatrixX2d out(n, 2);
  size_t seg = 0;
  for (int i = 0; i < n; ++i) {
    const double s = cum.back() * i / n;
    while (cum[seg + 1] < s) ++seg;
    const double f = (s - cum[seg]) / (cum[seg + 1] - cum[seg]);
    out.row(i) = ((1 - f) * path[seg] + f * path[(seg + 1) % path.size()]).transpose();
  }
  return out;
}

Eigen::Vector2d stretch(const Eigen::Vector2d& p) { return {1.8 * (p.x() - 150) + 500, 1.3 * (p.y() - 200) + 420}; }

Skeleton bodySkeleton() {
  Skeleton s;
  s.names = {"head", "neck", "pelvis", "hand"};
  s.joints.resize(4, 2);
  s.joints << 150, 85, 150, 110, 150, 260, 185, 200;
  s.bones.resize(3, 2);
  s.bones << 0, 1, 1, 2, 1, 3;
  return s;
}

double area(const Eigen::MatrixX2d& p) {
  double a = 0;
  for (int i = 0; i < p.rows(); ++i) {
    const int j = (i + 1) % p.rows();
    a += p(i, 0) * p(j, 1) - p(j, 0) * p(i, 1);
  }
  return 0.5 * a;
}

struct Pair {
  Eigen::MatrixX2d video, sketch;
};

Pair pair() {
  Pair p;
  p.video = bodyWithBump();
  const Eigen::MatrixX2d base = bodyWithBump();
  // Sketch: stretched copy, cyclically shifted start, every other point dropped
  // (different point count and spacing).
  const int n = static_cast<int>(base.rows());
  const int m = (n + 1) / 2;
  p.sketch.resize(m, 2);
  for (int i = 0; i < m; ++i) p.sketch.row(i) = stretch(base.row((2 * i + 31) % n).transpose()).transpose();
  return p;
}

}  // namespace

TEST(Mapping, PairIsPositivelyOriented) {
  const Pair p = pair();
  EXPECT_GT(area(p.video), 0);
  EXPECT_GT(area(p.sketch), 0);
}

TEST(Mapping, StretchedBodyMapsJointsToStretchedJoints) {
  const Pair p = pair();
  const Skeleton k = bodySkeleton();
  const double diag = (p.sketch.colwise().maxCoeff() - p.sketch.colwise().minCoeff()).norm();
  for (auto m : {ShapeMatchMethod::Dp, ShapeMatchMethod::Cpd}) {
    MappingOptions o;
    o.match.method = m;
    const MappingResult r = mapSkeletonToSketch(k, p.video, p.sketch, o);
    ASSERT_NE(r.status, MappingStatus::Failed) << r.message;
    ASSERT_EQ(r.mapped.jointCount(), 4);
    EXPECT_EQ(r.mapped.bones, k.bones);
    EXPECT_EQ(r.mapped.names, k.names);
    for (int j = 0; j < 4; ++j) {
      const Eigen::Vector2d want = stretch(k.joints.row(j).transpose());
      EXPECT_LT((r.mapped.joints.row(j).transpose() - want).norm(), 0.03 * diag)
          << toString(m) << " joint " << k.names[j] << " at " << r.mapped.joints.row(j) << " want " << want.transpose();
      EXPECT_TRUE(insidePolygon(p.sketch, r.mapped.joints.row(j).transpose()));
    }
    EXPECT_EQ(r.weights.rows(), 4);
    EXPECT_EQ(r.weights.cols(), p.video.rows());
    EXPECT_EQ(cyclicOrderViolations(r.match.sketchParam, static_cast<double>(p.sketch.rows())), 0);
  }
}

TEST(Mapping, PoseMatchingKeepsLengthsAndTakesVideoDirections) {
  const Pair p = pair();
  const Skeleton k = bodySkeleton();
  const MappingResult r = mapSkeletonToSketch(k, p.video, p.sketch);
  ASSERT_NE(r.status, MappingStatus::Failed);
  EXPECT_EQ(r.root, 1);  // neck: the only non-leaf joint
  EXPECT_EQ(r.poseMatched.joints.row(r.root), r.mapped.joints.row(r.root));
  for (int b = 0; b < k.boneCount(); ++b) {
    const int i = k.bones(b, 0), j = k.bones(b, 1);
    const Eigen::Vector2d em = (r.mapped.joints.row(j) - r.mapped.joints.row(i)).transpose();
    const Eigen::Vector2d ep = (r.poseMatched.joints.row(j) - r.poseMatched.joints.row(i)).transpose();
    const Eigen::Vector2d ev = (k.joints.row(j) - k.joints.row(i)).transpose();
    EXPECT_NEAR(ep.norm(), em.norm(), 1e-9);
    EXPECT_NEAR(ep.normalized().dot(ev.normalized()), 1.0, 1e-9);
  }
  MappingOptions o;
  o.poseMatch = false;
  const MappingResult q = mapSkeletonToSketch(k, p.video, p.sketch, o);
  EXPECT_EQ(q.poseMatched.joints, q.mapped.joints);
}

TEST(Mapping, JointOutsideVideoBoundaryWarnsAndStaysInside) {
  const Pair p = pair();
  Skeleton k = bodySkeleton();
  k.joints.row(3) << 215, 200;  // hand 15 px right of the body
  const MappingResult r = mapSkeletonToSketch(k, p.video, p.sketch);
  ASSERT_EQ(r.status, MappingStatus::Warnings);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings[0].find("hand"), std::string::npos);
  EXPECT_TRUE(insidePolygon(p.video, r.videoJoints.row(3).transpose()));
  EXPECT_NEAR(r.videoJoints(3, 0), 199.5, 1e-6);
  for (int j = 0; j < 4; ++j) EXPECT_TRUE(insidePolygon(p.sketch, r.mapped.joints.row(j).transpose()));
}

TEST(Mapping, MappedJointOutsideSketchMovedToRidge) {
  // Sketch = the video body with its right part cut off: the hand maps outside.
  const Pair p = pair();
  Eigen::MatrixX2d narrow = p.video;
  for (int i = 0; i < narrow.rows(); ++i) narrow(i, 0) = std::min(narrow(i, 0), 170.0);
  Skeleton k = bodySkeleton();
  k.joints.row(3) << 195, 200;
  MappingOptions o;
  o.match.method = ShapeMatchMethod::Dp;
  const MappingResult r = mapSkeletonToSketch(k, p.video, narrow, o);
  ASSERT_NE(r.status, MappingStatus::Failed);
  for (int j = 0; j < 4; ++j) EXPECT_TRUE(insidePolygon(narrow, r.mapped.joints.row(j).transpose())) << j;
}

TEST(Mapping, FailsOnBadInput) {
  const Pair p = pair();
  Skeleton k = bodySkeleton();
  k.bones(2, 1) = 1;  // duplicate bone -> not a tree
  MappingResult r = mapSkeletonToSketch(k, p.video, p.sketch);
  EXPECT_EQ(r.status, MappingStatus::Failed);
  EXPECT_NE(r.message.find("video skeleton"), std::string::npos);
  r = mapSkeletonToSketch(bodySkeleton(), p.video.topRows(5), p.sketch);
  EXPECT_EQ(r.status, MappingStatus::Failed);
  EXPECT_NE(r.message.find("shape matching"), std::string::npos);
}

TEST(Mapping, Deterministic) {
  const Pair p = pair();
  const Skeleton k = bodySkeleton();
  for (auto m : {ShapeMatchMethod::Dp, ShapeMatchMethod::Cpd}) {
    MappingOptions o;
    o.match.method = m;
    o.match.cpd.startRotationsDeg = {0.0, 180.0};
    const MappingResult a = mapSkeletonToSketch(k, p.video, p.sketch, o);
    const MappingResult b = mapSkeletonToSketch(k, p.video, p.sketch, o);
    EXPECT_EQ(a.mapped.joints, b.mapped.joints);
    EXPECT_EQ(a.poseMatched.joints, b.poseMatched.joints);
  }
}
