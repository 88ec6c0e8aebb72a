// sketchanim convert --image IN --out OUT.png: decodes an image we accept
// (PNG, JPEG, BMP, WebP, or a GIF's first frame) and writes it as an 8-bit
// BGRA PNG. The studio runs this in a child process on every sketch upload,
// so that no decoder bug on a hostile file can take the server down.
#include <fstream>
#include <memory>
#include <string>

#include "cli/command.h"
#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"
#include "sketchanim/io/gif.h"
#include "sketchanim/io/image_io.h"

namespace sketchanim::app {
namespace {

bool isGif(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[3] = {};
  return in.read(magic, 3) && std::string(magic, 3) == "GIF";
}

struct ConvertArgs {
  std::string image, out;
};

int runConvert(const ConvertArgs& a, Context& ctx) {
  ctx.guardOutputs({a.image}, {a.out});
  const ImageLimits& limits = imageLimitDefaults();
  cv::Mat bgra;
  if (isGif(a.image)) {
    gif::GifDecoder d(readTextFile(a.image, std::size_t(1) << 30), a.image, limits.maxSide, 100000, false);
    if (static_cast<long long>(d.width()) * d.height() > limits.maxPixels)
      throw inputError(a.image, "the image is too large (" + std::to_string(d.width()) + "x" +
                                    std::to_string(d.height()) + "; --max-image-megapixels raises the limit)");
    if (!d.next(bgra)) throw inputError(a.image, "the GIF has no frames");
  } else {
    bgra = loadImage(a.image).bgra;
  }
  writePng(a.out, bgra);
  ctx.info("wrote " + a.out + " (" + std::to_string(bgra.cols) + "x" + std::to_string(bgra.rows) + ")");
  return 0;
}

Registrar reg("convert", "Decode an image (PNG/JPEG/BMP/WebP, a GIF's first frame) and write it as a PNG", 76,
              [](CLI::App& sub, Context& ctx) -> Action {
                auto a = std::make_shared<ConvertArgs>();
                sub.add_option("--image", a->image, "The image to decode")->required();
                sub.add_option("--out", a->out, "The PNG to write (8-bit, with alpha)")->required();
                return [a, &ctx] { return runConvert(*a, ctx); };
              });

}  // namespace
}  // namespace sketchanim::app
