// Skeleton mapping on a hand-made pair: a rectangle body with a head bump in
// the video, the same shape stretched (x 1.8, y 1.3) and moved in the sketch.
// MVC are linearly precise, so with a correct boundary match the joints map
// to the stretched joints. Plus warnings, failure status, pose matching and
// determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sketchanim/mapping/mapping.h"
#include "sketchanim/geometry/mvc.h"
#include "test_util.h"

using namespace sketchanim;

namespace {

// Closed polyline through the corners, resampled evenly at about `step` px.
Eigen::MatrixX2d resampled(const std::vector<Eigen::Vector2d>& path, double step) {
  std::vector<double> cum(path.size() + 1, 0.0);
  for (size_t i = 0; i < path.size(); ++i) cum[i + 1] = cum[i] + (path[(i + 1) % path.size()] - path[i]).norm();
  const int n = static_cast<int>(cum.back() / step);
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
  return resampled(path, 3.0);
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

// ---- limb placement ----

namespace {


// The video body (bodyWithBump) with, in the sketch, a right arm sticking out
// horizontally: x in [200, 300], y in [110, 140] (half-width 15).
Eigen::MatrixX2d bodyWithArm() {
  std::vector<Eigen::Vector2d> path = {{100, 100}, {120, 100}};
  for (int k = 0; k <= 24; ++k) {
    const double a = M_PI - M_PI * k / 24;
    path.push_back({150 + 30 * std::cos(a), 100 - 30 * std::sin(a)});
  }
  for (Eigen::Vector2d q : {Eigen::Vector2d(200, 100), Eigen::Vector2d(200, 110), Eigen::Vector2d(300, 110),
                            Eigen::Vector2d(300, 140), Eigen::Vector2d(200, 140), Eigen::Vector2d(200, 300),
                            Eigen::Vector2d(100, 300)})
    path.push_back(q);
  return resampled(path, 2.5);
}

// A plus sign: arms of half-width 10 reaching 100 px from (200, 200).
Eigen::MatrixX2d plus() {
  std::vector<Eigen::Vector2d> c = {{190, 100}, {210, 100}, {210, 190}, {300, 190}, {300, 210}, {210, 210},
                                    {210, 300}, {190, 300}, {190, 210}, {100, 210}, {100, 190}, {190, 190}};
  return resampled(c, 2.0);
}

// The video body's skeleton with the arm folded down inside the body.
Skeleton foldedArmSkeleton() {
  Skeleton s;
  s.names = {"head", "neck", "pelvis", "elbow", "hand"};
  s.joints.resize(5, 2);
  s.joints << 150, 85, 150, 110, 150, 260, 185, 160, 185, 215;
  s.bones.resize(4, 2);
  s.bones << 0, 1, 1, 2, 1, 3, 3, 4;
  return s;
}

}  // namespace

TEST(Mapping, LimbTestShapesArePositivelyOriented) {
  EXPECT_GT(area(bodyWithArm()), 0);
  EXPECT_GT(area(plus()), 0);
}

TEST(Mapping, LeafCycleFollowsTheAnglesAroundTheTree) {
  // A star centred at 0 with leaves at angles 0, 90, 180, 270 degrees
  // (atan2(y, x) on the numbers), listed in scrambled order.
  Skeleton s;
  s.joints.resize(5, 2);
  s.joints << 0, 0, -10, 0, 0, 10, 0, -10, 10, 0;  // 1: 180, 2: 90, 3: -90, 4: 0
  s.bones.resize(4, 2);
  s.bones << 0, 1, 0, 2, 0, 3, 0, 4;
  std::vector<int> c = leafCycle(s, 0);
  ASSERT_EQ(c.size(), 4u);
  // Increasing angle, cyclically: 3 (-90), 4 (0), 2 (90), 1 (180).
  const auto it = std::find(c.begin(), c.end(), 3);
  std::rotate(c.begin(), it, c.end());
  EXPECT_EQ(c, (std::vector<int>{3, 4, 2, 1}));
  // Chains: a leaf behind a degree-2 joint is still found once; the root is never a leaf.
  const Skeleton f = foldedArmSkeleton();
  std::vector<int> fc = leafCycle(f, 1);
  std::sort(fc.begin(), fc.end());
  EXPECT_EQ(fc, (std::vector<int>{0, 2, 4}));
}

TEST(Mapping, ProtrusionsOfAPlusAreItsFourArms) {
  const Eigen::MatrixX2d p = plus();
  const std::vector<Protrusion> pr = findProtrusions(p, Eigen::Vector2d(200, 200));
  ASSERT_EQ(pr.size(), 4u);
  const std::vector<Eigen::Vector2d> tips = {{200, 100}, {300, 200}, {200, 300}, {100, 200}};
  for (const Protrusion& q : pr) {
    // The leaf sits on the arm's axis, about a half-width (10) in from the tip.
    double best = 1e9;
    for (const auto& t : tips) best = std::min(best, (q.leaf - t).norm());
    EXPECT_GT(best, 4.0);
    EXPECT_LT(best, 16.0);
    EXPECT_NEAR(q.halfWidth, 10.0, 3.0);
    EXPECT_GT(q.prominence, 50.0);
    EXPECT_TRUE(insidePolygon(p, q.leaf));
    ASSERT_GE(q.path.size(), 2u);
    EXPECT_LT((q.path.back() - Eigen::Vector2d(200, 200)).norm(), 5.0);  // the path ends at the root
  }
  for (size_t k = 1; k < pr.size(); ++k) EXPECT_LT(pr[k - 1].vertex, pr[k].vertex);
  // A disc has none.
  Eigen::MatrixX2d disc(200, 2);
  for (int i = 0; i < 200; ++i) disc.row(i) << 200 + 80 * std::cos(2 * M_PI * i / 200), 200 + 80 * std::sin(2 * M_PI * i / 200);
  EXPECT_TRUE(findProtrusions(disc, Eigen::Vector2d(200, 200)).empty());
}

TEST(Mapping, FoldedVideoArmGoesIntoTheSketchArm) {
  // The video arm lies along the body (no protrusion in B_v); the sketch's arm
  // sticks out. MVC alone keeps the hand inside the body; limb placement puts
  // it at the arm's end and the elbow along the arm.
  const Eigen::MatrixX2d bv = bodyWithBump(), bs = bodyWithArm();
  const Skeleton k = foldedArmSkeleton();
  MappingOptions off;
  off.limbs.place = false;
  const MappingResult a = mapSkeletonToSketch(k, bv, bs, off);
  ASSERT_NE(a.status, MappingStatus::Failed) << a.message;
  EXPECT_LT(a.mapped.joints(4, 0), 200.0);
  EXPECT_TRUE(a.leafProtrusion.empty());

  const MappingResult r = mapSkeletonToSketch(k, bv, bs);
  ASSERT_NE(r.status, MappingStatus::Failed) << r.message;
  ASSERT_EQ(r.leafProtrusion.size(), 5u);
  ASSERT_GE(r.leafProtrusion[4], 0);
  EXPECT_LT((r.mapped.joints.row(4).transpose() - Eigen::Vector2d(285, 125)).norm(), 8.0) << r.mapped.joints.row(4);
  EXPECT_GT(r.mapped.joints(3, 0), 200.0);  // the elbow is out in the arm too
  EXPECT_NEAR(r.mapped.joints(3, 1), 125.0, 8.0);
  for (int j = 0; j < 5; ++j) EXPECT_TRUE(insidePolygon(bs, r.mapped.joints.row(j).transpose())) << j;
  // The other joints are where MVC put them.
  for (int j : {0, 1, 2}) EXPECT_LT((r.mapped.joints.row(j) - a.mapped.joints.row(j)).norm(), 1e-9) << j;
  // Deterministic.
  const MappingResult r2 = mapSkeletonToSketch(k, bv, bs);
  EXPECT_EQ(r.mapped.joints, r2.mapped.joints);
}

TEST(Mapping, LimbAlreadyInPlaceKeepsItsMvcJoints) {
  // Same shape on both sides (the arm out in the video too): MVC is right and
  // limb placement must not move anything.
  Eigen::MatrixX2d bv = bodyWithArm();
  const Eigen::MatrixX2d bs = bodyWithArm();
  Skeleton k = foldedArmSkeleton();
  k.joints.row(3) << 240, 125;
  k.joints.row(4) << 285, 125;
  MappingOptions off;
  off.limbs.place = false;
  const MappingResult a = mapSkeletonToSketch(k, bv, bs, off);
  const MappingResult r = mapSkeletonToSketch(k, bv, bs);
  ASSERT_NE(r.status, MappingStatus::Failed);
  EXPECT_LT((r.mapped.joints - a.mapped.joints).cwiseAbs().maxCoeff(), 1e-9);
}

namespace {

// Body [100,200] x [40,250]; legs below it down to y = 350: two separate
// legs x in [105,140] and [160,195] (video), or one fused block x in
// [105,195] with a rounded end (sketch).
Eigen::MatrixX2d twoLegs() {
  return resampled({{100, 40}, {200, 40}, {200, 250}, {195, 250}, {195, 350}, {160, 350}, {160, 250},
                    {140, 250}, {140, 350}, {105, 350}, {105, 250}, {100, 250}},
                   2.0);
}
Eigen::MatrixX2d fusedLegs() {
  std::vector<Eigen::Vector2d> path = {{100, 40}, {200, 40}, {200, 250}, {195, 250}, {195, 320}};
  for (int k = 1; k < 24; ++k) {
    const double a = M_PI * k / 24;
    path.push_back({150 + 45 * std::cos(a), 320 + 30 * std::sin(a)});
  }
  for (Eigen::Vector2d q : {Eigen::Vector2d(105, 320), Eigen::Vector2d(105, 250), Eigen::Vector2d(100, 250)})
    path.push_back(q);
  return resampled(path, 2.0);
}
Skeleton legSkeleton() {
  Skeleton s;
  s.names = {"neck", "pelvis", "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle"};
  s.joints.resize(8, 2);
  s.joints << 150, 70, 150, 200, 122, 250, 122, 290, 122, 335, 178, 250, 178, 290, 178, 335;
  s.bones.resize(7, 2);
  s.bones << 0, 1, 1, 2, 2, 3, 3, 4, 1, 5, 5, 6, 6, 7;
  return s;
}

}  // namespace

TEST(Mapping, FusedSketchLegsTakeBothVideoLegsSideBySide) {
  const Eigen::MatrixX2d bv = twoLegs(), bs = fusedLegs();
  ASSERT_GT(area(bv), 0);
  ASSERT_GT(area(bs), 0);
  const Skeleton k = legSkeleton();
  const MappingResult r = mapSkeletonToSketch(k, bv, bs);
  ASSERT_NE(r.status, MappingStatus::Failed) << r.message;
  ASSERT_EQ(r.leafProtrusion.size(), 8u);
  // One protrusion (the fused legs) holds both ankles ...
  ASSERT_GE(r.leafProtrusion[4], 0);
  EXPECT_EQ(r.leafProtrusion[4], r.leafProtrusion[7]);
  // ... side by side in the video's left/right order, near the end.
  EXPECT_LT(r.mapped.joints(4, 0), 145.0);
  EXPECT_GT(r.mapped.joints(7, 0), 155.0);
  for (int j : {4, 7}) {
    EXPECT_GT(r.mapped.joints(j, 1), 300.0) << j;
    EXPECT_TRUE(insidePolygon(bs, r.mapped.joints.row(j).transpose())) << j;
  }
  // Knees between hips and ankles.
  for (int j : {3, 6}) EXPECT_GT(r.mapped.joints(j, 1), 255.0) << j;
  // Not shared when sharing is off.
  MappingOptions o;
  o.limbs.shareCost = -1;
  const MappingResult n = mapSkeletonToSketch(k, bv, bs, o);
  EXPECT_FALSE(n.leafProtrusion[4] >= 0 && n.leafProtrusion[4] == n.leafProtrusion[7]);
}

TEST(Mapping, FusedSketchLegsFollowTheHipsWhenTheVideoLegsCross) {
  // A walking pose: the legs cross just below the hips (l_knee and l_ankle
  // on the right), the hips keep their sides. The sketch's fused legs are side by side
  // uncrossed, so each leg takes its hip's side.
  const Eigen::MatrixX2d bv = twoLegs(), bs = fusedLegs();
  Skeleton k = legSkeleton();
  k.joints.row(2) << 140, 210;  // l_hip, near the pelvis
  k.joints.row(3) << 175, 290;  // l_knee
  k.joints.row(4) << 178, 335;  // l_ankle
  k.joints.row(5) << 160, 210;  // r_hip
  k.joints.row(6) << 125, 290;  // r_knee
  k.joints.row(7) << 122, 335;  // r_ankle
  const MappingResult r = mapSkeletonToSketch(k, bv, bs);
  ASSERT_NE(r.status, MappingStatus::Failed) << r.message;
  ASSERT_GE(r.leafProtrusion[4], 0);
  ASSERT_EQ(r.leafProtrusion[4], r.leafProtrusion[7]);
  EXPECT_LT(r.mapped.joints(4, 0), 145.0);
  EXPECT_GT(r.mapped.joints(7, 0), 155.0);
  for (int j : {4, 7}) EXPECT_TRUE(insidePolygon(bs, r.mapped.joints.row(j).transpose())) << j;
}

TEST(Mapping, ProtrusionCrossSectionSpansBothFusedLegs) {
  // The fused legs are 90 px wide: the cross-section's half is about 45 px,
  // about twice a separate leg's (35 px wide).
  const Eigen::MatrixX2d bs = fusedLegs(), bv = twoLegs();
  const auto fused = findProtrusions(bs, Eigen::Vector2d(150, 200));
  const auto apart = findProtrusions(bv, Eigen::Vector2d(150, 200));
  double fusedMax = 0, apartMax = 0;
  for (const auto& p : fused) if (p.leaf.y() > 250) fusedMax = std::max(fusedMax, p.sectionHalfWidth);
  for (const auto& p : apart) if (p.leaf.y() > 250) apartMax = std::max(apartMax, p.sectionHalfWidth);
  EXPECT_NEAR(fusedMax, 45.0, 6.0);
  EXPECT_NEAR(apartMax, 17.5, 4.0);
}

TEST(Mapping, CrossedVideoLegsTakeTheirHipsSidesInSeparateSketchLegs) {
  // The video's legs cross (l_hip on the left, l_knee and l_ankle in the
  // right leg); the sketch's two legs are drawn apart. MVC and the cyclic
  // order follow the ankles, which would run each leg from its hip across to
  // the other side; each leg goes to its hip's side instead.
  const Eigen::MatrixX2d bv = twoLegs();
  Eigen::MatrixX2d bs = bv;
  for (int i = 0; i < bs.rows(); ++i) bs.row(i) = stretch(bv.row(i).transpose()).transpose();
  Skeleton k = legSkeleton();
  k.joints.row(2) << 140, 215;  // l_hip
  k.joints.row(3) << 175, 290;  // l_knee (right leg)
  k.joints.row(4) << 178, 335;  // l_ankle (right leg)
  k.joints.row(5) << 160, 215;  // r_hip
  k.joints.row(6) << 125, 290;  // r_knee (left leg)
  k.joints.row(7) << 122, 335;  // r_ankle (left leg)
  const MappingResult r = mapSkeletonToSketch(k, bv, bs);
  ASSERT_NE(r.status, MappingStatus::Failed) << r.message;
  ASSERT_GE(r.leafProtrusion[4], 0);
  ASSERT_GE(r.leafProtrusion[7], 0);
  EXPECT_NE(r.leafProtrusion[4], r.leafProtrusion[7]);
  const double mid = stretch({150, 0}).x();
  EXPECT_LT(r.mapped.joints(4, 0), mid - 20);  // l_ankle in the left leg
  EXPECT_GT(r.mapped.joints(7, 0), mid + 20);  // r_ankle in the right leg
  EXPECT_LT(r.mapped.joints(3, 0), mid);       // and the knees with them
  EXPECT_GT(r.mapped.joints(6, 0), mid);
  for (int j = 0; j < 8; ++j) EXPECT_TRUE(insidePolygon(bs, r.mapped.joints.row(j).transpose())) << j;
  // Off: the ankles stay where MVC put them, crossed over.
  MappingOptions o;
  o.limbs.uncross = false;
  const MappingResult n = mapSkeletonToSketch(k, bv, bs, o);
  EXPECT_GT(n.mapped.joints(4, 0), mid + 20);
  // Legs that do not cross in the video are left alone.
  const Skeleton straight = legSkeleton();
  const MappingResult s0 = mapSkeletonToSketch(straight, bv, bs, o), s1 = mapSkeletonToSketch(straight, bv, bs);
  EXPECT_LT((s0.mapped.joints - s1.mapped.joints).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Mapping, ArmFusedToTheSketchBodyHangsAlongItsSide) {
  // The video's arm sticks out (bodyWithArm); the sketch has no arm
  // (bodyWithBump): it is drawn against the body. MVC squeezes the arm onto
  // the body's edge at shoulder height; instead the elbow and hand go down
  // along the right side, an arm's half-width inside, at the video lengths.
  const Eigen::MatrixX2d bv = bodyWithArm(), bs = bodyWithBump();
  Skeleton k;
  k.names = {"head", "neck", "pelvis", "shoulder", "elbow", "hand"};
  k.joints.resize(6, 2);
  k.joints << 150, 85, 150, 110, 150, 260, 185, 125, 240, 125, 285, 125;
  k.bones.resize(5, 2);
  k.bones << 0, 1, 1, 2, 1, 3, 3, 4, 4, 5;
  const MappingResult r = mapSkeletonToSketch(k, bv, bs);
  ASSERT_NE(r.status, MappingStatus::Failed) << r.message;
  ASSERT_EQ(r.leafProtrusion.size(), 6u);
  EXPECT_LT(r.leafProtrusion[5], 0);  // no protrusion for the arm
  // The hand about 100 px (the video arm) down the side from the shoulder.
  EXPECT_GT(r.mapped.joints(5, 0), 175.0) << r.mapped.joints.row(5);
  EXPECT_LT(r.mapped.joints(5, 0), 200.0);
  EXPECT_GT(r.mapped.joints(5, 1), 180.0);
  EXPECT_GT(r.mapped.joints(4, 1), r.mapped.joints(3, 1) + 20);  // the elbow between
  EXPECT_LT(r.mapped.joints(4, 1), r.mapped.joints(5, 1) - 20);
  for (int j = 0; j < 6; ++j) EXPECT_TRUE(insidePolygon(bs, r.mapped.joints.row(j).transpose())) << j;
  // Off: MVC leaves the hand at shoulder height.
  MappingOptions o;
  o.limbs.fusedAlongSide = false;
  const MappingResult n = mapSkeletonToSketch(k, bv, bs, o);
  EXPECT_LT(n.mapped.joints(5, 1), 160.0) << n.mapped.joints.row(5);
}

TEST(MappingOptions, CheckNamesTheFieldAndTheValue) {
  using sketchanim::testing::invalidArgumentMessage;
  EXPECT_EQ(invalidArgumentMessage([] { MappingOptions{}.check(); }), "");
  MappingOptions o;
  o.limbs.shareCost = -1;  // never shared
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "");
  o.limbs.shareCost = std::numeric_limits<double>::infinity();
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }),
            "MappingOptions::limbs.shareCost must be finite and at most 10 (< 0: never) (got inf)");
  o = {};
  o.match.cpd.maxPoints = 4;  // the matcher's options are checked too
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "ShapeMatchOptions::cpd.maxPoints must be in 16..2000 (got 4)");
  const Pair p = pair();
  EXPECT_THROW(mapSkeletonToSketch(bodySkeleton(), p.video, p.sketch, o), std::invalid_argument);
}
