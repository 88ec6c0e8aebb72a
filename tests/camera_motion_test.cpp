// Tests of the camera-motion stage: closed-form and RANSAC similarity fits on
// exact, noisy and outlier-ridden point pairs, and the estimate between a
// textured picture drawn here and the same picture moved by a known
// similarity (and not moved, and flat).
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "sketchanim/camera_motion.h"

namespace sketchanim {
namespace {

Similarity2 makeSimilarity(double scale, double degrees, double tx, double ty) {
  const double c = scale * std::cos(degrees * M_PI / 180), s = scale * std::sin(degrees * M_PI / 180);
  Similarity2 S;
  S << c, -s, tx, s, c, ty;
  return S;
}

cv::Point2f applyTo(const Similarity2& S, cv::Point2f p) {
  return {static_cast<float>(S(0, 0) * p.x + S(0, 1) * p.y + S(0, 2)),
          static_cast<float>(S(1, 0) * p.x + S(1, 1) * p.y + S(1, 2))};
}

// A smooth texture with blobs and lines (plenty of corners), CV_8UC1.
cv::Mat texture(int n, unsigned seed) {
  cv::Mat img(n, n, CV_8UC1, cv::Scalar(128));
  cv::RNG rng(seed);
  for (int k = 0; k < 160; ++k) {
    cv::Point c(rng.uniform(0, n), rng.uniform(0, n));
    int r = rng.uniform(3, 14);
    if (k % 3 == 0)
      cv::rectangle(img, cv::Rect(c.x, c.y, r * 2, r), cv::Scalar(rng.uniform(0, 255)), cv::FILLED);
    else
      cv::circle(img, c, r, cv::Scalar(rng.uniform(0, 255)), cv::FILLED, cv::LINE_AA);
  }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.2);
  return img;
}

TEST(CameraMotion, ExactPairsGiveTheSimilarity) {
  const Similarity2 S = makeSimilarity(1.07, 4, -3.5, 2.25);
  std::vector<cv::Point2f> a, b;
  for (int i = 0; i < 10; ++i) {
    a.emplace_back(float(17 * i % 90), float(31 * i % 70));
    b.push_back(applyTo(S, a.back()));
  }
  const Similarity2 F = fitSimilarity(a, b, std::vector<unsigned char>(a.size(), 1));
  EXPECT_LT((F - S).cwiseAbs().maxCoeff(), 1e-5);
  // One point used: a translation; none: the identity.
  std::vector<unsigned char> one(a.size(), 0);
  one[3] = 1;
  const Similarity2 T = fitSimilarity(a, b, one);
  EXPECT_NEAR(T(0, 0), 1, 1e-12);
  EXPECT_NEAR(T(1, 0), 0, 1e-12);
  EXPECT_NEAR(T(0, 2), b[3].x - a[3].x, 1e-4);
  EXPECT_EQ(fitSimilarity(a, b, std::vector<unsigned char>(a.size(), 0)), identitySimilarity());
}

TEST(CameraMotion, RansacIgnoresOutliersAndIsDeterministic) {
  const Similarity2 S = makeSimilarity(0.93, -6, 12, -7);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0, 300), noise(-0.3f, 0.3f), wild(-60, 60);
  std::vector<cv::Point2f> a, b;
  std::vector<bool> outlier;
  for (int i = 0; i < 120; ++i) {
    cv::Point2f p(u(rng), u(rng));
    cv::Point2f q = applyTo(S, p) + cv::Point2f(noise(rng), noise(rng));
    const bool bad = i % 10 < 4;  // 40% outliers (a second, moving object)
    if (bad) q += cv::Point2f(wild(rng) + 10, wild(rng) - 10);
    a.push_back(p);
    b.push_back(q);
    outlier.push_back(bad && std::hypot(q.x - applyTo(S, p).x, q.y - applyTo(S, p).y) > 1.5);
  }
  Similarity2 F, G;
  std::vector<unsigned char> inl, inl2;
  ASSERT_TRUE(fitSimilarityRansac(a, b, 1.5, F, inl));
  ASSERT_TRUE(fitSimilarityRansac(a, b, 1.5, G, inl2));
  EXPECT_EQ(F, G);
  EXPECT_EQ(inl, inl2);
  for (cv::Point2f c : {cv::Point2f(0, 0), cv::Point2f(300, 0), cv::Point2f(0, 300), cv::Point2f(300, 300)}) {
    cv::Point2f d = applyTo(F, c) - applyTo(S, c);
    EXPECT_LT(std::hypot(d.x, d.y), 0.25) << c;
  }
  for (size_t i = 0; i < a.size(); ++i)
    if (outlier[i]) {
      EXPECT_FALSE(inl[i]) << i;
    }
  // Too few pairs.
  Similarity2 H = identitySimilarity();
  EXPECT_FALSE(fitSimilarityRansac({a[0]}, {b[0]}, 1.5, H, inl));
}

TEST(CameraMotion, TextureMovedByAKnownSimilarityIsRecovered) {
  const int n = 320;
  const cv::Mat g0 = texture(n, 11);
  // Zoom 5%, roll 3 degrees about the centre, pan (6, -4).
  const Similarity2 about = makeSimilarity(1.05, 3, 0, 0);
  Similarity2 S = about;
  const Eigen::Vector2d c(n / 2.0, n / 2.0);
  S.col(2) = c - about.leftCols<2>() * c + Eigen::Vector2d(6, -4);
  cv::Mat g1;
  cv::warpAffine(g0, g1, similarityToCv(S), g0.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT101);
  // The character: a block in the middle that moves on its own.
  cv::Mat allowed(n, n, CV_8UC1, cv::Scalar(255));
  allowed(cv::Rect(110, 110, 100, 100)).setTo(0);
  cv::rectangle(g1, cv::Rect(130, 120, 70, 80), cv::Scalar(20), cv::FILLED);
  const std::vector<cv::Point2f> p0 = backgroundCorners(g0, allowed);
  ASSERT_GE(p0.size(), 100u);
  for (cv::Point2f p : p0) EXPECT_EQ(allowed.at<uchar>(cvRound(p.y) % n, cvRound(p.x) % n), 255);
  const CameraMotionResult m = estimateCameraMotion(g0, p0, g1);
  ASSERT_EQ(m.status, CameraMotionStatus::Moved);
  EXPECT_GE(m.inliers, 0.5 * m.tracked);
  for (cv::Point2f q : {cv::Point2f(0, 0), cv::Point2f(n, 0), cv::Point2f(0, n), cv::Point2f(n, n)}) {
    cv::Point2f d = applyTo(m.similarity, q) - applyTo(S, q);
    EXPECT_LT(std::hypot(d.x, d.y), 0.5) << q;
  }
}

TEST(CameraMotion, StillAndFlatPictures) {
  const cv::Mat g0 = texture(256, 3);
  const std::vector<cv::Point2f> p0 = backgroundCorners(g0, cv::Mat());
  // The same picture with a little noise: still, identity.
  cv::Mat noisy = g0.clone();
  cv::Mat noise(g0.size(), CV_8UC1);
  cv::RNG(4).fill(noise, cv::RNG::UNIFORM, 0, 3);
  noisy += noise;
  const CameraMotionResult still = estimateCameraMotion(g0, p0, noisy);
  EXPECT_EQ(still.status, CameraMotionStatus::Still);
  EXPECT_EQ(still.similarity, identitySimilarity());
  // A sub-threshold shift (0.4 px) is still; 2 px is a motion.
  for (double dx : {0.4, 2.0}) {
    cv::Mat moved;
    cv::warpAffine(g0, moved, similarityToCv(makeSimilarity(1, 0, dx, 0)), g0.size(), cv::INTER_LINEAR,
                   cv::BORDER_REFLECT101);
    const CameraMotionResult m = estimateCameraMotion(g0, p0, moved);
    EXPECT_EQ(m.status, dx < 0.75 ? CameraMotionStatus::Still : CameraMotionStatus::Moved) << dx;
    if (m.status == CameraMotionStatus::Moved) {
      EXPECT_NEAR(m.similarity(0, 2), dx, 0.15);
    }
  }
  // A flat picture has no corners: unreliable, never a motion.
  const cv::Mat flat(256, 256, CV_8UC1, cv::Scalar(200));
  const std::vector<cv::Point2f> none = backgroundCorners(flat, cv::Mat());
  EXPECT_LT(none.size(), 12u);
  EXPECT_EQ(estimateCameraMotion(flat, none, flat).status, CameraMotionStatus::Unreliable);
  // Mismatched sizes: unreliable.
  EXPECT_EQ(estimateCameraMotion(g0, p0, flat(cv::Rect(0, 0, 100, 100)).clone()).status,
            CameraMotionStatus::Unreliable);
}

}  // namespace
}  // namespace sketchanim
