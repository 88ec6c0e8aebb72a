// Fuzz target: the image loader (our PNG/JPEG/BMP/WebP header and structure
// checks, then OpenCV's decoders). Limits are lowered so that a header may
// not make the decoder allocate more than a few MB.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "sketchanim/core/error.h"
#include "sketchanim/io/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sketchanim;
  ImageLimits limits;
  limits.maxSide = 1024;
  limits.maxPixels = 1 << 20;
  try {
    LoadedImage img = loadImageFromMemory(std::string(reinterpret_cast<const char*>(data), size), "fuzz.img", limits);
    if (img.bgra.type() != CV_8UC4 || img.bgra.empty() || img.bgra.cols > limits.maxSide ||
        img.bgra.rows > limits.maxSide)
      std::abort();
  } catch (const InputError&) {
  }
  return 0;
}
