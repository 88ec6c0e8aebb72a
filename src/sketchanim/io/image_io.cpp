#include "sketchanim/io/image_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"

namespace sketchanim {
namespace {

constexpr std::size_t kMaxImageFileBytes = 1024u << 20;  // 1 GiB

using Bytes = std::string;

std::uint32_t be32(const Bytes& b, std::size_t i) {
  return (std::uint32_t(std::uint8_t(b[i])) << 24) | (std::uint32_t(std::uint8_t(b[i + 1])) << 16) |
         (std::uint32_t(std::uint8_t(b[i + 2])) << 8) | std::uint32_t(std::uint8_t(b[i + 3]));
}
std::uint32_t be16(const Bytes& b, std::size_t i) {
  return (std::uint32_t(std::uint8_t(b[i])) << 8) | std::uint32_t(std::uint8_t(b[i + 1]));
}
std::uint32_t le16(const Bytes& b, std::size_t i) {
  return std::uint32_t(std::uint8_t(b[i])) | (std::uint32_t(std::uint8_t(b[i + 1])) << 8);
}
std::uint32_t le24(const Bytes& b, std::size_t i) {
  return le16(b, i) | (std::uint32_t(std::uint8_t(b[i + 2])) << 16);
}
std::uint32_t le32(const Bytes& b, std::size_t i) {
  return le16(b, i) | (le16(b, i + 2) << 16);
}
std::uint8_t u8(const Bytes& b, std::size_t i) { return std::uint8_t(b[i]); }


/// Catches what the codec libraries print on stderr while decoding (libpng's
/// "libpng error: ...", libjpeg's "Corrupt JPEG data: ..."), so that a bad file
/// gives our one-line error instead of extra lines. The capture goes to a
/// non-blocking pipe (never blocks, drops what does not fit) and is process
/// wide, so decodes are serialised by a mutex.
class StderrCapture {
 public:
  StderrCapture() : lock_(mutex()) {
    int p[2];
    if (::pipe2(p, O_CLOEXEC | O_NONBLOCK) != 0) return;
    std::fflush(stderr);
    saved_ = ::dup(STDERR_FILENO);
    if (saved_ < 0 || ::dup2(p[1], STDERR_FILENO) < 0) {
      ::close(p[0]);
      ::close(p[1]);
      if (saved_ >= 0) ::close(saved_);
      saved_ = -1;
      return;
    }
    ::close(p[1]);
    read_ = p[0];
  }
  ~StderrCapture() { finish(); }
  /// Restores stderr and returns what was printed (first line, trimmed).
  std::string finish() {
    if (saved_ >= 0) {
      std::fflush(stderr);
      ::dup2(saved_, STDERR_FILENO);
      ::close(saved_);
      saved_ = -1;
      std::clearerr(stderr);
      char buf[4096];
      ssize_t k;
      while ((k = ::read(read_, buf, sizeof buf)) > 0) text_.append(buf, std::size_t(k));
      ::close(read_);
      read_ = -1;
    }
    return text_;
  }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  int saved_ = -1;
  int read_ = -1;
  std::string text_;
};

/// The first line of a decoder's message, for "(libpng: ...)" in our error.
std::string firstLine(std::string s) {
  if (auto nl = s.find('\n'); nl != std::string::npos) s.resize(nl);
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '.')) s.pop_back();
  if (s.size() > 160) s = s.substr(0, 160) + "...";
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 32) c = ' ';
  return s;
}

ImageHeader parsePng(const std::string& path, const Bytes& b) {
  ImageHeader h{"png", 0, 0};
  if (b.size() < 8 + 8 + 13 + 4 || b.compare(12, 4, "IHDR") != 0)
    throw inputError(path, "truncated or corrupt PNG (no IHDR header)");
  h.width = int(std::min<std::uint32_t>(be32(b, 16), 0x7fffffff));
  h.height = int(std::min<std::uint32_t>(be32(b, 20), 0x7fffffff));
  // Walk the chunk chain up to IEND: a cut-off file stops inside a chunk.
  std::size_t pos = 8;
  bool sawData = false;
  while (true) {
    if (pos + 12 > b.size())
      throw inputError(path, "truncated PNG (file ends at byte " + std::to_string(b.size()) +
                                 " before the IEND chunk)");
    std::uint32_t len = be32(b, pos);
    if (len > 0x7fffffffu) throw inputError(path, "corrupt PNG (bad chunk length)");
    std::string type = b.substr(pos + 4, 4);
    for (char& c : type)
      if (!std::isalpha(static_cast<unsigned char>(c))) c = '?';
    if (pos + 12 + std::size_t(len) > b.size())
      throw inputError(path, "truncated PNG (chunk " + type + " at byte " + std::to_string(pos) +
                                 " runs past the end of the file)");
    if (type == "IDAT") sawData = true;
    if (type == "IEND") break;
    pos += 12 + std::size_t(len);
  }
  if (!sawData) throw inputError(path, "corrupt PNG (no image data)");
  return h;
}

/// Checks every chunk's CRC (after the structure and the limits were checked,
/// so those messages come first); libpng would fail on a bad critical chunk
/// anyway, but printing its own line.
void checkPngChecksums(const std::string& path, const Bytes& b) {
  std::size_t pos = 8;
  while (pos + 12 <= b.size()) {
    std::uint32_t len = be32(b, pos);
    if (pos + 12 + std::size_t(len) > b.size()) return;
    std::string type = b.substr(pos + 4, 4);
    for (char& c : type)
      if (!std::isalpha(static_cast<unsigned char>(c))) c = '?';
    if (crc32(b.data() + pos + 4, 4 + std::size_t(len)) != be32(b, pos + 8 + std::size_t(len)))
      throw inputError(path, "cannot decode the corrupt PNG (chunk " + type + " at byte " + std::to_string(pos) +
                                 " fails its checksum)");
    if (type == "IEND") return;
    pos += 12 + std::size_t(len);
  }
}

ImageHeader parseJpeg(const std::string& path, const Bytes& b) {
  ImageHeader h{"jpeg", 0, 0};
  std::size_t pos = 2;
  bool haveSof = false;
  std::size_t sosPos = 0;
  while (pos + 4 <= b.size()) {
    if (u8(b, pos) != 0xFF) throw inputError(path, "corrupt JPEG (bad marker at byte " + std::to_string(pos) + ")");
    std::uint8_t m = u8(b, pos + 1);
    if (m == 0xFF) {  // fill byte
      ++pos;
      continue;
    }
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD7)) {  // markers without a length
      pos += 2;
      continue;
    }
    if (m == 0xD9) break;
    std::uint32_t len = be16(b, pos + 2);
    if (len < 2 || pos + 2 + len > b.size())
      throw inputError(path, "truncated JPEG (segment at byte " + std::to_string(pos) + " runs past the end)");
    bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof && !haveSof) {
      if (len < 7) throw inputError(path, "corrupt JPEG (short frame header)");
      h.height = int(be16(b, pos + 5));
      h.width = int(be16(b, pos + 7));
      haveSof = true;
    }
    if (m == 0xDA) {
      sosPos = pos + 2 + len;
      break;
    }
    pos += 2 + len;
  }
  if (!haveSof) throw inputError(path, "truncated or corrupt JPEG (no frame header before the image data)");
  if (sosPos == 0) throw inputError(path, "truncated JPEG (no image data)");
  // The entropy-coded data cannot contain FF D9 (FF is stuffed), so an EOI
  // after the first scan means the file was not cut off.
  bool eoi = false;
  for (std::size_t i = b.size() - 1; i > sosPos; --i) {
    if (u8(b, i) == 0xD9 && u8(b, i - 1) == 0xFF) {
      eoi = true;
      break;
    }
  }
  if (!eoi) throw inputError(path, "truncated JPEG (no end-of-image marker)");
  return h;
}

ImageHeader parseBmp(const std::string& path, const Bytes& b) {
  ImageHeader h{"bmp", 0, 0};
  if (b.size() < 26) throw inputError(path, "truncated BMP header");
  std::uint32_t dataOff = le32(b, 10);
  std::uint32_t dib = le32(b, 14);
  if (dib == 12) {
    h.width = int(le16(b, 18));
    h.height = int(le16(b, 20));
  } else if (dib >= 40 && b.size() >= 26 + 4) {
    auto w = std::int32_t(le32(b, 18));
    auto hh = std::int32_t(le32(b, 22));
    if (w <= 0 || hh == 0 || hh == INT32_MIN) throw inputError(path, "corrupt BMP (bad size)");
    h.width = w;
    h.height = hh < 0 ? -hh : hh;
    std::uint32_t bpp = le16(b, 28);
    std::uint32_t compression = b.size() >= 34 ? le32(b, 30) : 0;
    if (compression == 0 && (bpp == 1 || bpp == 4 || bpp == 8 || bpp == 16 || bpp == 24 || bpp == 32)) {
      std::uint64_t row = ((std::uint64_t(h.width) * bpp + 31) / 32) * 4;
      if (std::uint64_t(dataOff) + row * std::uint64_t(h.height) > b.size())
        throw inputError(path, "truncated BMP (pixel data runs past the end of the file)");
    }
  } else {
    throw inputError(path, "corrupt or unsupported BMP header");
  }
  if (dataOff > b.size()) throw inputError(path, "truncated BMP (no pixel data)");
  return h;
}

ImageHeader parseWebp(const std::string& path, const Bytes& b) {
  ImageHeader h{"webp", 0, 0};
  if (b.size() < 30) throw inputError(path, "truncated WebP header");
  std::uint64_t riff = std::uint64_t(le32(b, 4)) + 8;
  if (riff > b.size())
    throw inputError(path, "truncated WebP (file is " + std::to_string(b.size()) + " bytes, header says " +
                               std::to_string(riff) + ")");
  std::string chunk = b.substr(12, 4);
  if (chunk == "VP8 ") {
    if (u8(b, 23) != 0x9d || u8(b, 24) != 0x01 || u8(b, 25) != 0x2a) throw inputError(path, "corrupt WebP (VP8)");
    h.width = int(le16(b, 26) & 0x3fff);
    h.height = int(le16(b, 28) & 0x3fff);
  } else if (chunk == "VP8L") {
    if (u8(b, 20) != 0x2f) throw inputError(path, "corrupt WebP (VP8L)");
    std::uint32_t v = le32(b, 21);
    h.width = int((v & 0x3fff) + 1);
    h.height = int(((v >> 14) & 0x3fff) + 1);
  } else if (chunk == "VP8X") {
    if (u8(b, 20) & 0x02) throw inputError(path, "animated WebP is not supported; use MP4, GIF or WebM video");
    h.width = int(le24(b, 24) + 1);
    h.height = int(le24(b, 27) + 1);
  } else {
    throw inputError(path, "corrupt WebP (unknown chunk '" + chunk + "')");
  }
  return h;
}

ImageHeader parseHeader(const std::string& path, const Bytes& b) {
  if (b.empty()) throw inputError(path, "file is empty");
  if (b.size() >= 8 && b.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) return parsePng(path, b);
  if (b.size() >= 3 && u8(b, 0) == 0xFF && u8(b, 1) == 0xD8 && u8(b, 2) == 0xFF) return parseJpeg(path, b);
  if (b.size() >= 2 && b.compare(0, 2, "BM") == 0) return parseBmp(path, b);
  if (b.size() >= 12 && b.compare(0, 4, "RIFF") == 0 && b.compare(8, 4, "WEBP") == 0) return parseWebp(path, b);
  if (b.size() >= 6 && (b.compare(0, 6, "GIF87a") == 0 || b.compare(0, 6, "GIF89a") == 0))
    throw inputError(path, "is a GIF; images must be PNG, JPEG, WebP or BMP (GIF is read as a video)");
  throw inputError(path, "not a PNG, JPEG, WebP or BMP image (unrecognised file content)");
}

void checkLimits(const std::string& path, const ImageHeader& h, const ImageLimits& limits) {
  if (h.width <= 0 || h.height <= 0)
    throw inputError(path, "image has no pixels (" + std::to_string(h.width) + "x" + std::to_string(h.height) + ")");
  std::string size = std::to_string(h.width) + "x" + std::to_string(h.height);
  if (h.width > limits.maxSide || h.height > limits.maxSide)
    throw inputError(path, "image is " + size + ", larger than the limit of " + std::to_string(limits.maxSide) +
                               " pixels per side (--max-image-side raises it)");
  if ((long long)h.width * h.height > limits.maxPixels)
    throw inputError(path, "image is " + size + ", more than the limit of " + std::to_string(limits.maxPixels) +
                               " pixels (--max-image-megapixels raises it)");
}

}  // namespace

ImageHeader readImageHeader(const std::string& path) {
  Bytes b = readTextFile(path, kMaxImageFileBytes);
  return parseHeader(path, b);
}

LoadedImage loadImage(const std::string& path, const ImageLimits& limits) {
  return loadImageFromMemory(readTextFile(path, kMaxImageFileBytes), path, limits);
}

LoadedImage loadImageFromMemory(std::string b, const std::string& path, const ImageLimits& limits) {
  ImageHeader h = parseHeader(path, b);
  checkLimits(path, h, limits);
  if (h.format == "png") checkPngChecksums(path, b);
  // OpenCV picks its decoder by signature, not by the format we identified,
  // and its DICOM decoder (GDCM) claims any file with "DICM" at byte 128 and
  // aborts the process on a malformed one (found by fuzz_image): refuse such
  // a file instead of handing it over.
  if (b.size() >= 132 && b.compare(128, 4, "DICM") == 0)
    throw inputError(path, "not a " + h.format + " image that can be read safely (it also carries a DICOM signature)");

  cv::Mat buf(1, int(b.size()), CV_8UC1, b.data());
  // JPEG has no alpha: decode as colour so that EXIF orientation is applied.
  int flags = h.format == "jpeg" ? cv::IMREAD_COLOR : cv::IMREAD_UNCHANGED;
  cv::Mat img;
  std::string said, all;
  {
    StderrCapture capture;
    try {
      img = cv::imdecode(buf, flags);
    } catch (const cv::Exception&) {
      img.release();
    }
    all = capture.finish();
    said = firstLine(all);
  }
  const std::string detail = said.empty() ? "" : ": " + said;
  if (img.empty())
    throw inputError(path, "cannot decode the " + h.format + " image (corrupt or truncated file" + detail + ")");
  // libjpeg pads a damaged scan with grey and only warns; refuse it (but not
  // the harmless "extraneous bytes before marker" that many cameras write).
  if (h.format == "jpeg") {
    for (std::size_t at = 0; at < all.size();) {
      std::size_t nl = all.find('\n', at);
      std::string line = firstLine(all.substr(at, nl == std::string::npos ? std::string::npos : nl - at));
      at = nl == std::string::npos ? all.size() : nl + 1;
      if (line.find("Premature end of JPEG") != std::string::npos)
        throw inputError(path, "truncated JPEG (" + line + ")");
      if (line.find("Corrupt JPEG data") != std::string::npos && line.find("extraneous bytes") == std::string::npos)
        throw inputError(path, "corrupt JPEG (" + line + ")");
    }
  }

  if (img.depth() == CV_16U) {
    img.convertTo(img, CV_8U, 1.0 / 257.0);
  } else if (img.depth() == CV_32F || img.depth() == CV_64F) {
    img.convertTo(img, CV_8U, 255.0);
  } else if (img.depth() != CV_8U) {
    img.convertTo(img, CV_8U);
  }
  LoadedImage out;
  switch (img.channels()) {
    case 1: cv::cvtColor(img, out.bgra, cv::COLOR_GRAY2BGRA); break;
    case 2: {  // grey + alpha
      std::vector<cv::Mat> ch;
      cv::split(img, ch);
      cv::merge(std::vector<cv::Mat>{ch[0], ch[0], ch[0], ch[1]}, out.bgra);
      break;
    }
    case 3: cv::cvtColor(img, out.bgra, cv::COLOR_BGR2BGRA); break;
    case 4: out.bgra = img; break;
    default: throw inputError(path, "unsupported number of channels (" + std::to_string(img.channels()) + ")");
  }
  if (img.channels() == 4 || img.channels() == 2) {
    double minA = 255;
    cv::Mat a;
    cv::extractChannel(out.bgra, a, 3);
    cv::minMaxLoc(a, &minA);
    out.hasAlpha = minA < 255;
  }
  return out;
}

cv::Mat loadMask(const std::string& path, int width, int height) {
  LoadedImage img = loadImage(path);
  cv::Mat grey, alpha;
  cv::cvtColor(img.bgra, grey, cv::COLOR_BGRA2GRAY);
  cv::extractChannel(img.bgra, alpha, 3);
  cv::Mat mask(grey.size(), CV_8UC1);
  for (int y = 0; y < grey.rows; ++y) {
    const std::uint8_t* g = grey.ptr<std::uint8_t>(y);
    const std::uint8_t* a = alpha.ptr<std::uint8_t>(y);
    std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < grey.cols; ++x) m[x] = (int(g[x]) * int(a[x]) > 127 * 255) ? 255 : 0;
  }
  if ((width > 0 && mask.cols != width) || (height > 0 && mask.rows != height))
    throw inputError(path, "mask is " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows) +
                               " but the image it belongs to is " + std::to_string(width) + "x" +
                               std::to_string(height));
  return mask;
}

void writePng(const std::string& path, const cv::Mat& image) {
  if (image.empty()) throw inputError(path, "cannot write an empty image");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3 && image.channels() != 4))
    throw inputError(path, "writePng needs an 8-bit image with 1, 3 or 4 channels");
  checkOutputPath(path, {});
  std::vector<uchar> bytes;
  try {
    if (!cv::imencode(".png", image, bytes, {cv::IMWRITE_PNG_COMPRESSION, 3}))
      throw inputError(path, "PNG encoding failed");
  } catch (const cv::Exception& e) {
    throw inputError(path, std::string("PNG encoding failed: ") + e.what());
  }
  AtomicOutput out(path);
  std::FILE* f = std::fopen(out.tempPath().c_str(), "wb");
  if (!f) throw inputError(path, std::string("cannot write: ") + std::strerror(errno));
  std::size_t n = std::fwrite(bytes.data(), 1, bytes.size(), f);
  bool ok = n == bytes.size() && std::fflush(f) == 0;
  int err = errno;
  ok = (std::fclose(f) == 0) && ok;
  if (!ok) throw inputError(path, std::string("write failed: ") + std::strerror(err ? err : EIO));
  out.commit();
}

ImageLimits& imageLimitDefaults() {
  static ImageLimits limits;
  return limits;
}

}  // namespace sketchanim
