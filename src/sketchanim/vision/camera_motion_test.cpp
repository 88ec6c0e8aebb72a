// Tests of the camera-motion stage: closed-form and RANSAC similarity fits on
// exact, noisy and outlier-ridden point pairs, and the estimate between a
// textured picture drawn here and the same picture moved by a known
// similarity (and not moved, and flat).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <random>

#include "sketchanim/vision/camera_motion.h"
#include "test_util.h"

namespace sketchanim {
namespace {

Similarity2 makeSimilarity(double scale, double degrees, double tx, double ty) {
  const double c = scale * std::cos(degrees * M_PI / 180), s = scale * std::sin(degrees * M_PI / 180);
  Similarity2 S;
  S << c, -s, tx, s, c, ty;
  return S;
}

// Zoom and roll about the centre of an n x n picture, then a pan.
Similarity2 aboutCentre(int n, double scale, double degrees, const Eigen::Vector2d& pan) {
  Similarity2 S = makeSimilarity(scale, degrees, 0, 0);
  const Eigen::Vector2d c(n / 2.0, n / 2.0);
  S.col(2) = c - S.leftCols<2>() * c + pan;
  return S;
}

// The picture g seen by a camera that moved by S.
cv::Mat warpedBy(const cv::Mat& g, const Similarity2& S) {
  cv::Mat out;
  cv::warpAffine(g, out, similarityToCv(S), g.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT101);
  return out;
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

// The RANSAC as first written (a hypot per pair, the two-pair samples fitted
// by fitSimilarity with flags, all iterations): the fast one gives its bits.
bool plainRansac(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b, double tolerance,
                 Similarity2& S, std::vector<unsigned char>& inliers, int iterations = 500) {
  const size_t n = a.size();
  inliers.assign(n, 0);
  if (n < 2) return false;
  auto count = [&](const Similarity2& M, std::vector<unsigned char>& flags) {
    int c = 0;
    for (size_t i = 0; i < n; ++i) {
      Eigen::Vector2d p = M.leftCols<2>() * Eigen::Vector2d(a[i].x, a[i].y) + M.col(2);
      flags[i] = std::hypot(p.x() - b[i].x, p.y() - b[i].y) <= tolerance;
      c += flags[i];
    }
    return c;
  };
  std::uint64_t state = 0x9E3779B97F4A7C15ULL;
  int best = -1;
  std::vector<unsigned char> flags(n), pair(n, 0);
  for (int it = 0; it < iterations; ++it) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    size_t i = static_cast<size_t>((state >> 33) % n), j = static_cast<size_t>((state >> 13) % n);
    if (i == j || std::hypot(a[i].x - a[j].x, a[i].y - a[j].y) < 4) continue;
    pair[i] = pair[j] = 1;
    Similarity2 M = fitSimilarity(a, b, pair);
    pair[i] = pair[j] = 0;
    int c = count(M, flags);
    if (c > best) best = c, inliers = flags;
  }
  if (best < 2) return false;
  S = fitSimilarity(a, b, inliers);
  count(S, inliers);
  return true;
}

TEST(CameraMotion, RansacGivesThePlainRansacsBits) {
  std::mt19937 rng(9);
  for (int trial = 0; trial < 20; ++trial) {
    const Similarity2 S = makeSimilarity(0.95 + 0.005 * trial, trial - 10, trial, -trial);
    std::uniform_real_distribution<float> u(0, 300), noise(-1.2f, 1.2f), wild(-40, 40);
    std::vector<cv::Point2f> a, b;
    const int n = 30 + 7 * trial;
    for (int i = 0; i < n; ++i) {
      cv::Point2f p(u(rng), u(rng));
      cv::Point2f q = applyTo(S, p);
      // Still (trial % 4 == 0: every pair agrees, the early stop) or noisy
      // with outliers, some right at the tolerance.
      if (trial % 4 != 0) q += cv::Point2f(noise(rng), noise(rng));
      if (trial % 4 != 0 && i % 5 == 0) q += cv::Point2f(wild(rng), wild(rng));
      if (i % 11 == 0) q = applyTo(S, p) + cv::Point2f(1.5f, 0);
      a.push_back(p);
      b.push_back(q);
    }
    Similarity2 F, G;
    std::vector<unsigned char> inl, inl2;
    const bool ok = fitSimilarityRansac(a, b, 1.5, F, inl), ok2 = plainRansac(a, b, 1.5, G, inl2);
    ASSERT_EQ(ok, ok2) << trial;
    EXPECT_EQ(F, G) << trial;
    EXPECT_EQ(inl, inl2) << trial;
  }
}

TEST(CameraMotion, TextureMovedByAKnownSimilarityIsRecovered) {
  const int n = 320;
  const cv::Mat g0 = texture(n, 11);
  // Zoom 5%, roll 3 degrees about the centre, pan (6, -4).
  const Similarity2 S = aboutCentre(n, 1.05, 3, Eigen::Vector2d(6, -4));
  cv::Mat g1 = warpedBy(g0, S);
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

TEST(CameraMotion, AGuessReachesALargeMotionAndPyramidsGiveTheSameBits) {
  const int n = 320;
  const cv::Mat g0 = texture(n, 11);
  // A fast pan (45, -30) px with zoom 4% and roll 2 degrees about the centre:
  // beyond what LK on two levels reaches from the corners themselves.
  const Similarity2 S = aboutCentre(n, 1.04, 2, Eigen::Vector2d(45, -30));
  const cv::Mat g1 = warpedBy(g0, S);
  const std::vector<cv::Point2f> p0 = backgroundCorners(g0, cv::Mat());
  ASSERT_GE(p0.size(), 100u);
  CameraMotionOptions o;
  o.lkWindow = 15;
  o.lkLevels = 2;
  auto error = [&](const CameraMotionResult& m) {
    double worst = 0;
    for (cv::Point2f q : {cv::Point2f(0, 0), cv::Point2f(n, 0), cv::Point2f(0, n), cv::Point2f(n, n)}) {
      cv::Point2f d = applyTo(m.similarity, q) - applyTo(S, q);
      worst = std::max(worst, double(std::hypot(d.x, d.y)));
    }
    return worst;
  };
  const CameraMotionResult without = estimateCameraMotion(g0, p0, g1, o);
  EXPECT_TRUE(without.status != CameraMotionStatus::Moved || error(without) > 5) << error(without);
  // The guess: the pan off by a few pixels, no zoom or roll.
  const Similarity2 guess = makeSimilarity(1, 0, 42, -27);
  const CameraMotionResult with = estimateCameraMotion(g0, p0, g1, o, guess);
  ASSERT_EQ(with.status, CameraMotionStatus::Moved);
  EXPECT_LT(error(with), 0.5);
  ASSERT_EQ(with.inlierFlags.size(), p0.size());
  int flagged = 0;
  for (size_t i = 0; i < p0.size(); ++i) {
    flagged += with.inlierFlags[i];
    if (!with.inlierFlags[i]) continue;
    const cv::Point2f q = applyTo(S, p0[i]);
    EXPECT_TRUE(q.x >= 0 && q.y >= 0 && q.x < n && q.y < n) << "an inlier out of view";
  }
  EXPECT_EQ(flagged, with.inliers);
  // On pyramids (a larger window and more levels than used): the same bits.
  std::vector<cv::Mat> pyr0, pyr1;
  cv::buildOpticalFlowPyramid(g0, pyr0, cv::Size(21, 21), 3);
  cv::buildOpticalFlowPyramid(g1, pyr1, cv::Size(21, 21), 3, false);
  const CameraMotionResult onPyr = estimateCameraMotion(pyr0, p0, pyr1, o, guess);
  EXPECT_EQ(onPyr.status, with.status);
  EXPECT_EQ(onPyr.similarity, with.similarity);
  EXPECT_EQ(onPyr.inlierFlags, with.inlierFlags);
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
    const cv::Mat moved = warpedBy(g0, makeSimilarity(1, 0, dx, 0));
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

TEST(CameraMotionOptions, CheckNamesTheFieldAndTheValue) {
  using sketchanim::testing::invalidArgumentMessage;
  EXPECT_EQ(invalidArgumentMessage([] { CameraMotionOptions{}.check(); }), "");
  CameraMotionOptions o;
  o.lkWindow = 1;
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "CameraMotionOptions::lkWindow must be at least 3 (got 1)");
  o = {};
  o.minInlierFraction = 2;
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "CameraMotionOptions::minInlierFraction must be in [0, 1] (got 2)");
  o = {};
  o.minMotion = 0;  // every fit counts as motion
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "");
  o.inlierTolerance = 0;
  const cv::Mat g = texture(64, 3);
  EXPECT_THROW(estimateCameraMotion(g, backgroundCorners(g, cv::Mat()), g, o), std::invalid_argument);
  EXPECT_THROW(backgroundCorners(g, cv::Mat(), o), std::invalid_argument);
}

}  // namespace
}  // namespace sketchanim
