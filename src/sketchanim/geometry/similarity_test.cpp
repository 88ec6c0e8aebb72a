// Tests of the similarity helpers on cases with known answers (the fits are
// tested with the camera motion that uses them, vision/camera_motion_test.cpp).
#include <gtest/gtest.h>

#include <cmath>

#include "sketchanim/geometry/similarity.h"

namespace sketchanim {
namespace {

TEST(Similarity, IdentityApplyAndOpenCvLayout) {
  const Similarity2 I = identitySimilarity();
  EXPECT_EQ(applySimilarity(I, {3.5, -2}), Eigen::Vector2d(3.5, -2));
  // Scale 2, rotation 90 degrees (x to y, y down), then (10, 20).
  Similarity2 S;
  S << 0, -2, 10, 2, 0, 20;
  EXPECT_EQ(applySimilarity(S, {1, 0}), Eigen::Vector2d(10, 22));
  EXPECT_EQ(applySimilarity(S, {0, 1}), Eigen::Vector2d(8, 20));
  EXPECT_EQ(applySimilarity(S, {0, 0}), Eigen::Vector2d(10, 20));
  const cv::Mat A = similarityToCv(S);
  ASSERT_EQ(A.type(), CV_64F);
  ASSERT_EQ(A.size(), cv::Size(3, 2));
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(A.at<double>(r, c), S(r, c));
}

}  // namespace
}  // namespace sketchanim
