// Image input/output: PNG, JPEG, WebP, BMP with alpha kept. Images are
// OpenCV matrices, 8-bit BGRA (CV_8UC4) unless said otherwise; pixel (x, y)
// is mat.at<cv::Vec4b>(y, x).
//
// Safety: the width and height are read from the file header by our own
// parser (PNG IHDR, JPEG SOFn, BMP info header, WebP VP8/VP8L/VP8X) and
// checked against ImageLimits before OpenCV decodes (or allocates) anything.
// Truncation is detected from the file structure (PNG: chunk chain up to
// IEND; JPEG: an EOI marker after the scan; BMP: pixel array inside the file;
// WebP: RIFF size), not left to the decoder, which may silently pad.
#pragma once
#include <opencv2/core.hpp>
#include <string>

namespace sketchanim {

struct ImageLimits {
  int maxSide = 16384;                 ///< refuse images wider or taller than this
  long long maxPixels = 64LL << 20;    ///< refuse images with more pixels than this (64 Mpx)
};

/// The limits loadImage uses when none are passed: ImageLimits{} unless the
/// program changed them (the CLI's --max-image-side / --max-image-megapixels).
/// Change them before loading, not while another thread loads.
ImageLimits& imageLimitDefaults();

struct LoadedImage {
  cv::Mat bgra;           ///< CV_8UC4; alpha 255 everywhere when the file had none
  bool hasAlpha = false;  ///< the file had an alpha channel that is not all opaque
};

/// What the header of an image file says, read without decoding pixels.
struct ImageHeader {
  std::string format;  ///< "png", "jpeg", "webp", "bmp"
  int width = 0;
  int height = 0;
};

/// Parses only the header of an image (reads the file, decodes no pixels).
/// Throws InputError("<path>: <problem>") for a missing, empty, truncated or
/// unrecognised file. Does not check limits.
ImageHeader readImageHeader(const std::string& path);

/// Reads an image. The size in the header is checked against limits before
/// any pixel is decoded. Throws InputError("<path>: <problem>") for a missing,
/// empty, truncated, corrupt or too-large file, or one with no pixels.
/// 16-bit images are scaled to 8 bit; grey and grey+alpha become BGRA. JPEG
/// EXIF orientation is applied. A 1x1 image is accepted (stages that need
/// more refuse it themselves).
LoadedImage loadImage(const std::string& path, const ImageLimits& limits = imageLimitDefaults());

/// loadImage on the bytes of a file already in memory; name is the file name
/// used in messages ("<name>: <problem>").
LoadedImage loadImageFromMemory(std::string bytes, const std::string& name,
                                const ImageLimits& limits = imageLimitDefaults());

/// Reads an image as a single-channel 8-bit mask (CV_8UC1, 255 inside, 0
/// outside) and checks it is width x height when those are > 0. A pixel is
/// inside when its grey level times its alpha (0..1) is > 127, so white on
/// black, and white on transparent both work. Throws InputError.
cv::Mat loadMask(const std::string& path, int width = 0, int height = 0);

/// Writes a PNG (1, 3 or 4 channels, 8 bit) atomically: under a temporary
/// name in the target folder, renamed when complete. Same pixels give the
/// same bytes. Throws InputError (missing folder, wrong type, write failure).
void writePng(const std::string& path, const cv::Mat& image);

}  // namespace sketchanim
