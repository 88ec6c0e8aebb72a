// Numerical robustness (issue 8, item 5): degenerate skeletons (a zero-length
// bone, collinear joints, a joint exactly on the outline), a drawing with a
// one-pixel neck and outlines that force slivers. Each must give a clear
// warning where something is degenerate, and no NaN or infinity anywhere in
// the outputs: the skeletons, the tracks, the mesh, the weights, the depth
// values, every skinned frame and the rendered pixels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "sketchanim/rig/bbw.h"
#include "sketchanim/geometry/contour.h"
#include "sketchanim/rig/lbs.h"
#include "sketchanim/rig/mesh.h"
#include "sketchanim/rig/motion.h"
#include "sketchanim/pipeline/pipeline.h"
#include "sketchanim/segment/segment.h"
#include "sketchanim/core/skeleton.h"

using namespace sketchanim;

namespace {

// A figure on a white page: a body ellipse with a head, two arms and two legs
// (thick strokes), the same drawing for the sketch and the video.
cv::Mat figure(int w, int h, double armAngle) {
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar ink(60, 90, 200);
  cv::ellipse(img, {w / 2, h / 2}, {w / 9, h / 5}, 0, 0, 360, ink, cv::FILLED);
  cv::circle(img, {w / 2, h / 2 - h / 5 - h / 14}, h / 14, ink, cv::FILLED);
  const cv::Point shoulder(w / 2, h / 2 - h / 8);
  for (int side : {-1, 1}) {
    cv::Point hand(shoulder.x + side * int(std::cos(armAngle) * w / 4), shoulder.y + int(std::sin(armAngle) * w / 4));
    cv::line(img, shoulder, hand, ink, w / 22);
    cv::line(img, {w / 2 + side * w / 18, h / 2 + h / 6}, {w / 2 + side * w / 9, h - h / 10}, ink, w / 20);
  }
  return img;
}

Skeleton figureSkeleton(int w, int h, double armAngle) {
  const double sx = w / 2.0, sy = h / 2.0 - h / 8.0;
  std::vector<std::string> names{"hip", "neck", "head", "l_hand", "r_hand", "l_foot", "r_foot"};
  Eigen::MatrixX2d J(7, 2);
  J << w / 2.0, h / 2.0 + h / 8.0,  //
      sx, sy,                        //
      w / 2.0, h / 2.0 - h / 5.0 - h / 14.0, sx - std::cos(armAngle) * w / 4 * 0.9,
      sy + std::sin(armAngle) * w / 4 * 0.9, sx + std::cos(armAngle) * w / 4 * 0.9,
      sy + std::sin(armAngle) * w / 4 * 0.9, w / 2.0 - w / 9.0 * 0.9, h - h / 10.0 * 1.3, w / 2.0 + w / 9.0 * 0.9,
      h - h / 10.0 * 1.3;
  Eigen::MatrixX2i B(6, 2);
  B << 0, 1, 1, 2, 1, 3, 1, 4, 0, 5, 0, 6;
  Skeleton s;
  s.names = names;
  s.joints = J;
  s.bones = B;
  s.imageWidth = w;
  s.imageHeight = h;
  return s;
}

struct FigureRun {
  PipelineResult result;
  std::vector<cv::Mat> frames;
};

FigureRun animateFigure(const Skeleton& skeleton, const cv::Mat& sketchBgr, int frames = 6,
                  const cv::Mat& videoMask = {}) {
  std::vector<cv::Mat> video;
  for (int f = 0; f < frames; ++f) video.push_back(figure(160, 160, 0.25 * std::sin(f * 0.9)));
  PipelineInput in;
  cv::cvtColor(sketchBgr, in.sketch, cv::COLOR_BGR2BGRA);
  in.videoSkeleton = skeleton;
  in.videoMask = videoMask;
  MemoryFrameSource src(video, 12);
  PipelineOptions opt;
  opt.size = 128;
  opt.backgroundSamples = 0;
  FigureRun run;
  run.result = animate(in, src, opt, [](int, int, double) {}, [&](const cv::Mat& f, int) { run.frames.push_back(f.clone()); });
  return run;
}

bool finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

/// Every number the pipeline produced is finite; returns what is not.
std::string nonFinite(const FigureRun& run) {
  const PipelineResult& r = run.result;
  if (!finite(r.restSkeleton.joints)) return "rest skeleton";
  if (!finite(r.sketchSkeleton.joints)) return "pose-matched skeleton";
  for (const auto& p : r.tracks.positions)
    if (!finite(p)) return "tracks";
  for (const auto& p : r.sketchPoses)
    if (!finite(p)) return "sketch poses";
  if (!finite(r.mesh.V)) return "mesh vertices";
  if (!finite(r.weights)) return "weights";
  if (!finite(r.vertexDepth)) return "vertex depth";
  if (!std::isfinite(r.maxTriangleAreaRatio) || !std::isfinite(r.meanBoneAngleErrorDeg)) return "quality figures";
  return "";
}

bool hasWarning(const PipelineResult& r, const std::string& part) {
  return std::any_of(r.warnings.begin(), r.warnings.end(),
                     [&](const std::string& w) { return w.find(part) != std::string::npos; });
}

/// Every face counter-clockwise with a positive area.
void expectProperFaces(const Mesh& mesh) {
  for (int f = 0; f < mesh.F.rows(); ++f) {
    Eigen::Vector2d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), d = mesh.V.row(mesh.F(f, 2));
    double area2 = (b - a).x() * (d - a).y() - (b - a).y() * (d - a).x();
    EXPECT_GT(area2, 0) << "face " << f << " is degenerate or clockwise";
  }
}

void expectMovingFrames(const FigureRun& run, int frames) {
  ASSERT_EQ(static_cast<int>(run.frames.size()), frames);
  cv::Mat alpha;
  cv::extractChannel(run.frames.back(), alpha, 3);
  EXPECT_GT(cv::countNonZero(alpha), 500) << "the last frame is blank";
}

}  // namespace

TEST(Numerics, ZeroLengthBoneIsWarnedAndGivesFiniteOutput) {
  Skeleton s = figureSkeleton(160, 160, 0);
  s.joints.row(2) = s.joints.row(1);  // the head joint on the neck: bone 1 has zero length
  FigureRun run = animateFigure(s, figure(200, 200, 0.1));
  EXPECT_EQ(nonFinite(run), "");
  EXPECT_TRUE(hasWarning(run.result, "zero length")) << "no warning for the zero-length bone";
  expectMovingFrames(run, 6);
}

TEST(Numerics, CollinearJointsGiveFiniteOutput) {
  // Every joint on one vertical line: a chain hip-neck-head plus arms and
  // legs folded onto the spine's line.
  Skeleton s = figureSkeleton(160, 160, 0);
  for (int j = 0; j < s.jointCount(); ++j) s.joints(j, 0) = 80;
  s.joints(3, 1) = s.joints(1, 1) + 12;
  s.joints(4, 1) = s.joints(1, 1) + 24;
  s.joints(5, 1) = s.joints(0, 1) + 20;
  s.joints(6, 1) = s.joints(0, 1) + 34;
  FigureRun run = animateFigure(s, figure(200, 200, 0.1));
  EXPECT_EQ(nonFinite(run), "");
  expectMovingFrames(run, 6);
}

TEST(Numerics, JointExactlyOnTheOutlineGivesFiniteOutput) {
  // A user mask for frame 0 whose edge runs exactly through the head joint.
  Skeleton s = figureSkeleton(160, 160, 0);
  cv::Mat mask(160, 160, CV_8UC1, cv::Scalar(0));
  cv::Mat frame0 = figure(160, 160, 0);
  cv::Mat grey;
  cv::cvtColor(frame0, grey, cv::COLOR_BGR2GRAY);
  mask = grey < 200;
  const int headRow = static_cast<int>(s.joints(2, 1));
  mask.rowRange(0, headRow).setTo(0);
  s.joints(2, 1) = headRow;  // on the cut edge
  FigureRun run = animateFigure(s, figure(200, 200, 0.1), 6, mask);
  EXPECT_EQ(nonFinite(run), "");
  expectMovingFrames(run, 6);
  for (int j = 0; j < run.result.restSkeleton.jointCount(); ++j) {
    Eigen::Vector2d p = run.result.restSkeleton.joints.row(j).transpose();
    EXPECT_LE(signedDistanceToPolygon(run.result.sketchBoundary, p), 1.0) << "joint " << j << " outside the sketch";
  }
}

TEST(Numerics, OnePixelNeckMeshesAndSkinsFinitely) {
  // Two discs joined by a one-pixel line: the traced outline runs along the
  // neck and back. The boundary must stay simple, the mesh valid, the weights
  // and a skinned pose finite.
  cv::Mat mask(200, 300, CV_8UC1, cv::Scalar(0));
  cv::circle(mask, {70, 100}, 50, 255, cv::FILLED);
  cv::circle(mask, {230, 100}, 50, 255, cv::FILLED);
  mask.row(100).colRange(110, 190).setTo(255);
  ContourResult c = traceBoundary(mask);
  ASSERT_EQ(c.status, ContourStatus::Ok) << c.message;
  EXPECT_TRUE(isSimplePolygon(c.polygon));
  EXPECT_GT(signedArea(c.polygon), 0);
  EXPECT_TRUE(c.polygon.allFinite());

  Skeleton s;
  s.names = {"a", "b", "c"};
  s.joints.resize(3, 2);
  s.joints << 70, 100, 150, 100, 230, 100;
  s.bones.resize(2, 2);
  s.bones << 0, 1, 1, 2;
  s.imageWidth = 300;
  s.imageHeight = 200;
  MeshResult m = buildMesh(c.polygon, s);
  ASSERT_NE(m.status, MeshResult::Status::Error) << m.message;
  EXPECT_GE(m.minAngleDeg, 5.0) << "the neck was meshed with slivers";
  ASSERT_GT(m.mesh.F.rows(), 0);
  EXPECT_TRUE(m.mesh.V.allFinite());
  expectProperFaces(m.mesh);
  BbwResult w = boundedBiharmonicWeights(m.mesh.V, m.mesh.F, s.joints, s.bones);
  ASSERT_NE(w.status, BbwStatus::Error) << w.message;
  EXPECT_TRUE(w.W.allFinite());
  EXPECT_LE(w.W.maxCoeff(), 1 + 1e-9);
  EXPECT_GE(w.W.minCoeff(), -1e-9);
  // A pose: the right disc turned by 90 degrees about the middle joint.
  Eigen::MatrixX2d posed = s.joints;
  posed.row(2) << 150, 180;
  TreeOrder order = bfsOrder(s, 0);
  LbsDeformer lbs(m.mesh.V, w.W);
  Eigen::MatrixX2d V;
  lbs.deform(boneTransforms(s.joints, posed, s.bones, order, BoneScaleMode::AlongBone), V);
  EXPECT_TRUE(V.allFinite());
}

TEST(Numerics, OnePixelNeckThroughThePipelineGivesFiniteOutput) {
  // The same kind of drawing as a sketch: ink discs joined by a hairline.
  cv::Mat sketch(200, 300, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::circle(sketch, {70, 100}, 50, cv::Scalar(40, 120, 40), cv::FILLED);
  cv::circle(sketch, {230, 100}, 50, cv::Scalar(40, 120, 40), cv::FILLED);
  cv::line(sketch, {110, 100}, {190, 100}, cv::Scalar(40, 120, 40), 1);
  FigureRun run = animateFigure(figureSkeleton(160, 160, 0), sketch);
  EXPECT_EQ(nonFinite(run), "");
  expectMovingFrames(run, 6);
}

TEST(Numerics, SliverForcingOutlineMeshesValidly) {
  // A square with a needle: a spike 60 px long and 0.4 px wide, and three
  // nearly collinear outline points. The mesh may have small angles where the
  // outline forces them, but no zero-area or flipped face, and finite weights.
  Eigen::MatrixX2d P(8, 2);
  P << 0, 0, 100, 0, 100, 49.8, 160, 50, 100, 50.2, 100, 100, 50, 100.0004, 0, 100;
  Skeleton s;
  s.names = {"a", "b"};
  s.joints.resize(2, 2);
  s.joints << 20, 50, 80, 50;
  s.bones.resize(1, 2);
  s.bones << 0, 1;
  s.imageWidth = 200;
  s.imageHeight = 120;
  MeshResult m = buildMesh(P, s);
  ASSERT_NE(m.status, MeshResult::Status::Error) << m.message;
  EXPECT_EQ(m.status, MeshResult::Status::Warning);
  EXPECT_NE(m.message.find("thin triangles"), std::string::npos) << m.message;
  ASSERT_GT(m.mesh.F.rows(), 0);
  EXPECT_TRUE(m.mesh.V.allFinite());
  expectProperFaces(m.mesh);
  BbwResult w = boundedBiharmonicWeights(m.mesh.V, m.mesh.F, s.joints, s.bones);
  ASSERT_NE(w.status, BbwStatus::Error) << w.message;
  EXPECT_TRUE(w.W.allFinite());
}
