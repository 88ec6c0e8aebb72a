// Fuzz target: the GIF decoder (block structure, LZW, palettes, disposal).
#include <cstdint>
#include <cstdlib>
#include <string>

#include "sketchanim/core/error.h"
#include "sketchanim/io/gif.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sketchanim;
  try {
    gif::GifDecoder dec(std::string(reinterpret_cast<const char*>(data), size), "fuzz.gif", 512, 64, true);
    if (dec.width() <= 0 || dec.height() <= 0 || dec.frameCount() <= 0) std::abort();
    if (dec.width() * dec.height() > 1 << 18) return 0;  // keep iterations fast
    cv::Mat frame;
    int n = 0;
    while (dec.next(frame)) {
      if (frame.type() != CV_8UC4 || frame.cols != dec.width() || frame.rows != dec.height()) std::abort();
      ++n;
    }
    if (n != dec.frameCount()) std::abort();
  } catch (const InputError&) {
  }
  return 0;
}
