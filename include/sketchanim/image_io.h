// Image input/output: PNG, JPEG, WebP, BMP with alpha kept. Images are
// OpenCV matrices, 8-bit BGRA (CV_8UC4) unless said otherwise; pixel (x, y)
// is mat.at<cv::Vec4b>(y, x).
#pragma once
#include <opencv2/core.hpp>
#include <string>

namespace sketchanim {

struct ImageLimits {
  int maxSide = 16384;                 ///< refuse images wider or taller than this
  long long maxPixels = 64LL << 20;    ///< refuse images with more pixels than this (64 Mpx)
};

struct LoadedImage {
  cv::Mat bgra;           ///< CV_8UC4; alpha 255 everywhere when the file had none
  bool hasAlpha = false;  ///< the file had an alpha channel that is not all opaque
};

/// Reads an image. The size in the header is checked against limits before
/// any pixel is decoded. Throws InputError("<path>: <problem>") for a missing,
/// empty, truncated, corrupt or too-large file, or one with no pixels.
LoadedImage loadImage(const std::string& path, const ImageLimits& limits = {});

/// Reads an image as a single-channel 8-bit mask (CV_8UC1, >127 means inside)
/// and checks it is width x height when those are > 0. Throws InputError.
cv::Mat loadMask(const std::string& path, int width = 0, int height = 0);

/// Writes a PNG (1, 3 or 4 channels, 8 bit) atomically. Throws InputError.
void writePng(const std::string& path, const cv::Mat& image);

}  // namespace sketchanim
