// A 2D similarity (scale, rotation, translation) and its fits: the camera's
// motion between two frames (vision/camera_motion.h) and the tracker's
// camera path are similarities.
//
// Coordinates: pixels, origin at the top-left pixel corner, x right, y down.
// A similarity S is a 2x3 matrix [a -b tx; b a ty] with S(p) = S.leftCols(2) p
// + S.col(2), mapping a point of the first frame to the second.
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

namespace sketchanim {

using Similarity2 = Eigen::Matrix<double, 2, 3>;

/// The identity similarity.
Similarity2 identitySimilarity();

/// S(p).
inline Eigen::Vector2d applySimilarity(const Similarity2& S, const Eigen::Vector2d& p) {
  return S.leftCols<2>() * p + S.col(2);
}

/// Least-squares similarity b ~ S(a) over the pairs with use[i] != 0
/// (closed form in complex numbers, the 2D case of Umeyama 1991,
/// "Least-squares estimation of transformation parameters between two point
/// patterns"). A translation when the used points of `a`
/// coincide; the identity when no pair is used.
Similarity2 fitSimilarity(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b,
                          const std::vector<unsigned char>& use);

/// RANSAC (Fischler & Bolles 1981, "Random sample consensus") over two-pair
/// samples drawn from a fixed sequence (deterministic:
/// the same pairs give the same fit), then a least-squares refit on the
/// pairs within `tolerance` px, whose flags end in `inliers`. Returns false
/// (and S untouched) with fewer than two usable pairs.
bool fitSimilarityRansac(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b, double tolerance,
                         Similarity2& S, std::vector<unsigned char>& inliers, int iterations = 500);

/// S as the 2x3 CV_64F matrix cv::warpAffine takes.
cv::Mat similarityToCv(const Similarity2& S);

}  // namespace sketchanim
