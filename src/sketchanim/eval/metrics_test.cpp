// Metrics on hand-made cases with known answers.
#include "sketchanim/eval/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace sketchanim {
namespace {

TEST(Metrics, IoUOfTwoRectangles) {
  cv::Mat a = cv::Mat::zeros(20, 20, CV_8UC1), b = cv::Mat::zeros(20, 20, CV_8UC1);
  a(cv::Rect(0, 0, 10, 10)).setTo(255);
  b(cv::Rect(5, 0, 10, 10)).setTo(255);
  EXPECT_NEAR(maskIoU(a, b), 50.0 / 150.0, 1e-12);
  EXPECT_NEAR(maskIoU(a, a), 1.0, 1e-12);
  cv::Mat e = cv::Mat::zeros(20, 20, CV_8UC1);
  EXPECT_EQ(maskIoU(e, e), 1.0);
  EXPECT_EQ(maskIoU(a, e), 0.0);
  EXPECT_THROW(maskIoU(a, cv::Mat::zeros(10, 10, CV_8UC1)), std::invalid_argument);
}

Tracks makeTracks(int w, int h, int frames, int joints) {
  Tracks t;
  t.width = w;
  t.height = h;
  t.fps = 10;
  for (int j = 0; j < joints; ++j) t.joints.push_back("j" + std::to_string(j));
  for (int f = 0; f < frames; ++f) {
    Eigen::MatrixX2d p(joints, 2);
    for (int j = 0; j < joints; ++j) p.row(j) << 10.0 + 7 * j + f, 20.0 + 3 * j;
    t.positions.push_back(p);
    t.visible.push_back(std::vector<bool>(joints, true));
  }
  return t;
}

TEST(Metrics, TapVidOffsetOf3PixelsGives06) {
  // 512 x 512 video: an offset of 6 px is 3 px at 256 x 256; within 4, 8, 16.
  Tracks truth = makeTracks(512, 512, 5, 4), pred = truth;
  for (int f = 1; f < 5; ++f) pred.positions[f].col(0).array() += 6.0;
  TapVidMetrics m = tapVidMetrics(truth, pred);
  EXPECT_NEAR(m.positionAccuracy, 0.6, 1e-12);
  EXPECT_NEAR(m.averageJaccard, 0.6, 1e-12);
  EXPECT_NEAR(m.occlusionAccuracy, 1.0, 1e-12);
  EXPECT_EQ(m.pointsEvaluated, 16);  // frame 0 left out
  ASSERT_EQ(m.accuracyPerThreshold.size(), 5u);
  EXPECT_EQ(m.accuracyPerThreshold[1], 0.0);
  EXPECT_EQ(m.accuracyPerThreshold[2], 1.0);
  // Non-square: x scaled by 256/512, y by 256/128.
  Tracks t2 = makeTracks(512, 128, 3, 2), p2 = t2;
  for (int f = 1; f < 3; ++f) p2.positions[f].col(1).array() += 1.5;  // 3 px at 256
  EXPECT_NEAR(tapVidMetrics(t2, p2).positionAccuracy, 0.6, 1e-12);
}

TEST(Metrics, TapVidQueryFrameExcluded) {
  Tracks truth = makeTracks(256, 256, 4, 3), pred = truth;
  pred.positions[0].array() += 100;  // only the query frame is wrong
  pred.visible[0] = {false, false, false};
  TapVidMetrics m = tapVidMetrics(truth, pred);
  EXPECT_EQ(m.positionAccuracy, 1.0);
  EXPECT_EQ(m.averageJaccard, 1.0);
  EXPECT_EQ(m.occlusionAccuracy, 1.0);
  TapVidOptions all;
  all.excludeQueryFrame = false;
  TapVidMetrics m2 = tapVidMetrics(truth, pred, all);
  EXPECT_NEAR(m2.positionAccuracy, 0.75, 1e-12);
  EXPECT_NEAR(m2.occlusionAccuracy, 0.75, 1e-12);
}

TEST(Metrics, TapVidOcclusionCounts) {
  // 2 frames x 2 joints, frame 1 evaluated only. Joint 0: truth visible,
  // predicted exactly but hidden (FN at every threshold). Joint 1: truth
  // hidden, predicted visible (FP). So TP = 0, AJ = 0, OA = 0, and the
  // position accuracy counts joint 0 only (exact): 1.
  Tracks truth = makeTracks(256, 256, 2, 2), pred = truth;
  truth.visible[1] = {true, false};
  pred.visible[1] = {false, true};
  TapVidMetrics m = tapVidMetrics(truth, pred);
  EXPECT_EQ(m.averageJaccard, 0.0);
  EXPECT_EQ(m.occlusionAccuracy, 0.0);
  EXPECT_EQ(m.positionAccuracy, 1.0);
  EXPECT_EQ(m.pointsVisible, 1);
  // Joint 1 now hidden in both: Jaccard = 1/(1+0+0) for joint 0 predicted visible.
  pred.visible[1] = {true, false};
  m = tapVidMetrics(truth, pred);
  EXPECT_EQ(m.averageJaccard, 1.0);
  EXPECT_EQ(m.occlusionAccuracy, 1.0);
  Tracks shorter = makeTracks(256, 256, 1, 2);
  EXPECT_THROW(tapVidMetrics(truth, shorter), std::invalid_argument);
}

TEST(Metrics, SkeletonMappingErrorPercentOfMaskDiagonal) {
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  mask(cv::Rect(10, 20, 30, 40)).setTo(255);  // diagonal 50
  EXPECT_NEAR(maskBoxDiagonal(mask), 50.0, 1e-12);
  Eigen::MatrixX2d t(2, 2), p(2, 2);
  t << 0, 0, 10, 10;
  p << 3, 4, 10, 10;  // errors 5 and 0
  JointError e = skeletonMappingError(t, p, mask);
  EXPECT_NEAR(e.meanPercent, 5.0, 1e-12);
  EXPECT_NEAR(e.maxPercent, 10.0, 1e-12);
  EXPECT_NEAR(e.maxPixels, 5.0, 1e-12);
  EXPECT_THROW(skeletonMappingError(t, p, cv::Mat::zeros(5, 5, CV_8UC1)), std::invalid_argument);
}

}  // namespace
}  // namespace sketchanim
