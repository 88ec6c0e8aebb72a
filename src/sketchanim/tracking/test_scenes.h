// Pictures made in memory for the tests of the tracking parts.
#pragma once
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "sketchanim/core/skeleton.h"

namespace sketchanim::testing {

/// Smoothed uniform noise stretched to grey levels 20..235, deterministic for
/// a seed: texture for Lucas-Kanade everywhere. type CV_8UC1 or CV_8UC3.
inline cv::Mat noiseTexture(cv::Size size, int seed, int type = CV_8UC1, double blur = 2.0) {
  cv::RNG rng(seed);
  cv::Mat t(size, type);
  rng.fill(t, cv::RNG::UNIFORM, cv::Scalar::all(20), cv::Scalar::all(235));
  cv::GaussianBlur(t, t, cv::Size(0, 0), blur);
  cv::normalize(t, t, 20, 235, cv::NORM_MINMAX);
  return t;
}

/// `image` moved by the 2x3 affine m (BORDER_REPLICATE outside).
inline cv::Mat moved(const cv::Mat& image, const cv::Mat& m) {
  cv::Mat out;
  cv::warpAffine(image, out, m, image.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

/// The translation by (dx, dy) as a 2x3 affine.
inline cv::Mat shiftBy(double dx, double dy) { return (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy); }

/// A chain of bones 0-1, 1-2, .. through the given joints, on a w x h image.
inline Skeleton chainSkeleton(const std::vector<cv::Point2d>& joints, int w, int h) {
  Skeleton s;
  s.joints.resize(int(joints.size()), 2);
  for (int j = 0; j < int(joints.size()); ++j) {
    s.joints.row(j) << joints[j].x, joints[j].y;
    s.names.push_back("j" + std::to_string(j));
  }
  s.bones.resize(int(joints.size()) - 1, 2);
  for (int k = 0; k + 1 < int(joints.size()); ++k) s.bones.row(k) << k, k + 1;
  s.imageWidth = w;
  s.imageHeight = h;
  s.depth.assign(joints.size(), std::nullopt);
  return s;
}

}  // namespace sketchanim::testing
