#include "sketchanim/io/gif.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

#include "sketchanim/core/error.h"

namespace sketchanim::gif {

// ---------------------------------------------------------------- decoder --

namespace {

struct FrameRec {
  int left = 0, top = 0, w = 0, h = 0;
  bool interlaced = false;
  int disposal = 0;
  int transparent = -1;
  int delayCs = 0;
  std::size_t paletteOff = 0;  ///< offset of the colour table in the file
  int paletteSize = 0;         ///< 0: no table at all
  int minCodeSize = 0;
  std::size_t dataOff = 0;  ///< first data sub-block
};

/// Reads LZW codes across GIF data sub-blocks.
class SubBlockBits {
 public:
  SubBlockBits(const std::uint8_t* data, std::size_t size, std::size_t off) : d_(data), n_(size), pos_(off) {}
  /// Returns -1 when the data ends.
  int read(int width) {
    while (nbits_ < width) {
      if (left_ == 0) {
        if (pos_ >= n_) return -1;
        left_ = d_[pos_++];
        if (left_ == 0) {
          pos_ = n_;  // block terminator
          return -1;
        }
      }
      if (pos_ >= n_) return -1;
      acc_ |= std::uint32_t(d_[pos_++]) << nbits_;
      nbits_ += 8;
      --left_;
    }
    int code = int(acc_ & ((1u << width) - 1));
    acc_ >>= width;
    nbits_ -= width;
    return code;
  }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
  std::size_t pos_;
  int left_ = 0;
  std::uint32_t acc_ = 0;
  int nbits_ = 0;
};

}  // namespace

struct GifDecoder::Impl {
  std::string bytes;
  std::string name;
  int width = 0, height = 0;
  std::size_t gctOff = 0;
  int gctSize = 0;
  std::vector<FrameRec> frames;
  std::vector<int> delays;

  int pos = 0;
  cv::Mat canvas;  // CV_8UC4
  cv::Mat saved;   // for disposal 3
  int prevDisposal = 0;
  cv::Rect prevRect;
  std::vector<std::uint8_t> indices;
  std::vector<std::uint16_t> prefix = std::vector<std::uint16_t>(4096);
  std::vector<std::uint8_t> suffix = std::vector<std::uint8_t>(4096);
  std::vector<std::uint8_t> stack = std::vector<std::uint8_t>(4097);

  const std::uint8_t* d() const { return reinterpret_cast<const std::uint8_t*>(bytes.data()); }
  int le16(std::size_t i) const { return d()[i] | (d()[i + 1] << 8); }

  [[noreturn]] void fail(const std::string& problem) const { throw inputError(name, problem); }

  std::size_t skipSubBlocks(std::size_t p, const char* what) const {
    while (true) {
      if (p >= bytes.size()) fail(std::string("truncated GIF (file ends inside ") + what + ")");
      std::size_t len = d()[p];
      if (len == 0) return p + 1;
      p += 1 + len;
    }
  }

  void parse(int maxSide, int maxFrames) {
    const std::size_t n = bytes.size();
    if (n == 0) fail("file is empty");
    if (n < 13 || (bytes.compare(0, 6, "GIF87a") != 0 && bytes.compare(0, 6, "GIF89a") != 0))
      fail(n < 13 ? "truncated GIF header" : "not a GIF file");
    width = le16(6);
    height = le16(8);
    int packed = d()[10];
    std::size_t p = 13;
    if (packed & 0x80) {
      gctOff = p;
      gctSize = 2 << (packed & 7);
      p += 3 * std::size_t(gctSize);
      if (p > n) fail("truncated GIF (global colour table)");
    }
    FrameRec pending;
    bool trailer = false;
    while (p < n) {
      int b = d()[p++];
      if (b == 0x3B) {
        trailer = true;
        break;
      }
      if (b == 0x21) {
        if (p >= n) fail("truncated GIF (extension)");
        int label = d()[p++];
        if (label == 0xF9 && p + 5 < n && d()[p] >= 4) {
          int pk = d()[p + 1];
          pending.disposal = (pk >> 2) & 7;
          pending.delayCs = le16(p + 2);
          pending.transparent = (pk & 1) ? d()[p + 4] : -1;
        }
        p = skipSubBlocks(p, "an extension block");
      } else if (b == 0x2C) {
        if (p + 9 > n) fail("truncated GIF (image descriptor of frame " + std::to_string(frames.size()) + ")");
        FrameRec f = pending;
        f.left = le16(p);
        f.top = le16(p + 2);
        f.w = le16(p + 4);
        f.h = le16(p + 6);
        int pk = d()[p + 8];
        p += 9;
        f.interlaced = (pk & 0x40) != 0;
        if (pk & 0x80) {
          f.paletteOff = p;
          f.paletteSize = 2 << (pk & 7);
          p += 3 * std::size_t(f.paletteSize);
          if (p > n) fail("truncated GIF (local colour table of frame " + std::to_string(frames.size()) + ")");
        } else {
          f.paletteOff = gctOff;
          f.paletteSize = gctSize;
        }
        if (p >= n) fail("truncated GIF (frame " + std::to_string(frames.size()) + ")");
        f.minCodeSize = d()[p++];
        if (f.minCodeSize < 1 || f.minCodeSize > 11)
          fail("corrupt GIF (LZW code size " + std::to_string(f.minCodeSize) + " in frame " +
               std::to_string(frames.size()) + ")");
        f.dataOff = p;
        std::string what = "the data of frame " + std::to_string(frames.size());
        p = skipSubBlocks(p, what.c_str());
        frames.push_back(f);
        if (int(frames.size()) > maxFrames)
          fail("GIF has more than " + std::to_string(maxFrames) + " frames (the limit; --max-video-frames raises it)");
        pending = FrameRec{};
      } else if (b == 0x00 && !frames.empty()) {
        continue;  // stray padding some encoders write
      } else {
        if (frames.empty()) fail("corrupt GIF (unexpected byte " + std::to_string(b) + " at " + std::to_string(p - 1) + ")");
        break;  // garbage after complete frames: show what we have, as browsers do
      }
    }
    (void)trailer;  // a missing trailer after complete frames is tolerated
    if (frames.empty()) fail("GIF has no frames");
    if (width == 0 || height == 0) {
      width = frames[0].left + frames[0].w;
      height = frames[0].top + frames[0].h;
    }
    if (width <= 0 || height <= 0) fail("GIF has no pixels");
    if (width > maxSide || height > maxSide)
      fail("GIF is " + std::to_string(width) + "x" + std::to_string(height) + ", larger than the limit of " +
           std::to_string(maxSide) + " pixels per side");
    // A frame's rectangle sizes its index buffer: a 65535x65535 frame on a
    // 1x1 screen would allocate 4 GB (found by fuzz/fuzz_gif). Browsers clip
    // frames to the screen; refuse any that are far larger than it.
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const FrameRec& f = frames[k];
      const std::size_t area = std::size_t(f.w) * std::size_t(f.h);
      if (f.w > maxSide || f.h > maxSide || area > 4 * std::size_t(width) * std::size_t(height) + 65536)
        fail("corrupt GIF (frame " + std::to_string(k) + " is " + std::to_string(f.w) + "x" + std::to_string(f.h) +
             ", far larger than the " + std::to_string(width) + "x" + std::to_string(height) +
             " screen; the limit is " + std::to_string(maxSide) + " pixels per side)");
    }
    for (const auto& f : frames) delays.push_back(f.delayCs);
  }

  /// LZW-decodes frame k into indices (row order of the file). Returns the
  /// number of pixels decoded.
  std::size_t decodeIndices(int k) {
    const FrameRec& f = frames[std::size_t(k)];
    std::size_t count = std::size_t(f.w) * std::size_t(f.h);
    indices.resize(count);
    if (count == 0) return 0;
    SubBlockBits bits(d(), bytes.size(), f.dataOff);
    const int clear = 1 << f.minCodeSize, eoi = clear + 1;
    int next = clear + 2, width = f.minCodeSize + 1;
    int prev = -1;
    std::uint8_t first = 0;
    std::size_t out = 0;
    while (out < count) {
      int code = bits.read(width);
      if (code < 0) break;
      if (code == clear) {
        width = f.minCodeSize + 1;
        next = clear + 2;
        prev = -1;
        continue;
      }
      if (code == eoi) break;
      if (prev < 0) {
        if (code > clear) fail("corrupt GIF (bad LZW code in frame " + std::to_string(k) + ")");
        indices[out++] = std::uint8_t(code);
        first = std::uint8_t(code);
        prev = code;
        continue;
      }
      int sp = 0;
      int c = code;
      if (code > next || (code == next && next >= 4096))
        fail("corrupt GIF (bad LZW code in frame " + std::to_string(k) + ")");
      if (code == next) {
        stack[std::size_t(sp++)] = first;
        c = prev;
      }
      while (c > eoi) {
        stack[std::size_t(sp++)] = suffix[std::size_t(c)];
        c = prefix[std::size_t(c)];
        if (sp >= 4096) fail("corrupt GIF (LZW loop in frame " + std::to_string(k) + ")");
      }
      if (c >= clear) fail("corrupt GIF (bad LZW code in frame " + std::to_string(k) + ")");
      stack[std::size_t(sp++)] = std::uint8_t(c);
      first = std::uint8_t(c);
      if (next < 4096) {
        prefix[std::size_t(next)] = std::uint16_t(prev);
        suffix[std::size_t(next)] = first;
        ++next;
        if (next == (1 << width) && width < 12) ++width;
      }
      while (sp > 0 && out < count) indices[out++] = stack[std::size_t(--sp)];
      prev = code;
    }
    return out;
  }

  void reset() {
    pos = 0;
    canvas = cv::Mat(height, width, CV_8UC4, cv::Scalar(0, 0, 0, 0));
    saved.release();
    prevDisposal = 0;
    prevRect = cv::Rect();
  }

  void composite(int k) {
    const FrameRec& f = frames[std::size_t(k)];
    // Dispose of the previous frame first.
    if (prevDisposal == 2) {
      canvas(prevRect).setTo(cv::Scalar(0, 0, 0, 0));
    } else if (prevDisposal == 3 && !saved.empty()) {
      saved.copyTo(canvas);
    }
    cv::Rect rect = cv::Rect(f.left, f.top, f.w, f.h) & cv::Rect(0, 0, width, height);
    if (f.disposal == 3) canvas.copyTo(saved);
    std::size_t decoded = decodeIndices(k);

    std::array<cv::Vec4b, 256> pal;
    for (int i = 0; i < 256; ++i) {
      if (i < f.paletteSize) {
        const std::uint8_t* c = d() + f.paletteOff + 3 * std::size_t(i);
        pal[std::size_t(i)] = cv::Vec4b(c[2], c[1], c[0], 255);
      } else {
        pal[std::size_t(i)] = cv::Vec4b(0, 0, 0, 255);
      }
    }
    // Row order: interlaced GIFs store rows in four passes.
    std::vector<int> rows(std::size_t(f.h));
    if (f.interlaced) {
      std::size_t r = 0;
      const int start[4] = {0, 4, 2, 1}, step[4] = {8, 8, 4, 2};
      for (int pass = 0; pass < 4; ++pass)
        for (int y = start[pass]; y < f.h; y += step[pass]) rows[r++] = y;
    } else {
      for (int y = 0; y < f.h; ++y) rows[std::size_t(y)] = y;
    }
    for (int i = 0; i < f.h; ++i) {
      std::size_t rowStart = std::size_t(i) * std::size_t(f.w);
      if (rowStart >= decoded) break;
      int y = f.top + rows[std::size_t(i)];
      if (y < 0 || y >= height) continue;
      cv::Vec4b* dst = canvas.ptr<cv::Vec4b>(y);
      std::size_t rowEnd = std::min(decoded, rowStart + std::size_t(f.w));
      for (std::size_t j = rowStart; j < rowEnd; ++j) {
        int x = f.left + int(j - rowStart);
        if (x >= width) break;
        int idx = indices[j];
        if (idx == f.transparent) continue;
        dst[x] = pal[std::size_t(idx)];
      }
    }
    prevDisposal = f.disposal;
    prevRect = rect;
  }
};

GifDecoder::GifDecoder(std::string bytes, std::string name, int maxSide, int maxFrames, bool validate)
    : impl_(std::make_unique<Impl>()) {
  impl_->bytes = std::move(bytes);
  impl_->name = std::move(name);
  impl_->parse(maxSide, maxFrames);
  if (validate)
    for (int k = 0; k < int(impl_->frames.size()); ++k) impl_->decodeIndices(k);
  impl_->reset();
}
GifDecoder::~GifDecoder() = default;
int GifDecoder::width() const { return impl_->width; }
int GifDecoder::height() const { return impl_->height; }
int GifDecoder::frameCount() const { return int(impl_->frames.size()); }
const std::vector<int>& GifDecoder::delaysCs() const { return impl_->delays; }
double GifDecoder::fps() const {
  long long total = 0;
  for (int dcs : impl_->delays) total += effectiveDelayCs(dcs);
  return total > 0 ? 100.0 * double(impl_->delays.size()) / double(total) : 10.0;
}
bool GifDecoder::next(cv::Mat& bgra) {
  if (impl_->pos >= frameCount()) return false;
  impl_->composite(impl_->pos++);
  impl_->canvas.copyTo(bgra);
  return true;
}
int GifDecoder::position() const { return impl_->pos; }
void GifDecoder::rewind() { impl_->reset(); }

// ---------------------------------------------------------------- encoder --

std::vector<int> delaysForFps(int n, double fps) {
  std::vector<int> out;
  if (!(fps > 0)) fps = 10;
  long long prevT = 0;
  for (int i = 0; i < n; ++i) {
    long long t = std::llround(double(i + 1) * 100.0 / fps);
    int dcs = int(std::max<long long>(2, t - prevT));
    out.push_back(dcs);
    prevT += dcs;
  }
  return out;
}

namespace {

/// Writes LZW codes into GIF sub-blocks of <= 255 bytes.
class CodeWriter {
 public:
  explicit CodeWriter(std::string& out) : out_(out) {}
  void put(int code, int width) {
    acc_ |= std::uint32_t(code) << nbits_;
    nbits_ += width;
    while (nbits_ >= 8) {
      byte(std::uint8_t(acc_ & 0xFF));
      acc_ >>= 8;
      nbits_ -= 8;
    }
  }
  void finish() {
    if (nbits_ > 0) byte(std::uint8_t(acc_ & 0xFF));
    acc_ = 0;
    nbits_ = 0;
    flushBlock();
    out_.push_back('\0');
  }

 private:
  void byte(std::uint8_t b) {
    block_[len_++] = b;
    if (len_ == 255) flushBlock();
  }
  void flushBlock() {
    if (len_ == 0) return;
    out_.push_back(char(len_));
    out_.append(reinterpret_cast<const char*>(block_), len_);
    len_ = 0;
  }
  std::string& out_;
  std::uint32_t acc_ = 0;
  int nbits_ = 0;
  std::uint8_t block_[255];
  std::size_t len_ = 0;
};

void lzwEncode(const std::uint8_t* px, std::size_t count, int minCodeSize, std::string& out) {
  out.push_back(char(minCodeSize));
  CodeWriter w(out);
  const int clear = 1 << minCodeSize;
  // Dictionary as an open-addressing hash: key = prefix << 8 | byte.
  constexpr std::size_t kHash = 8192;
  std::vector<std::int32_t> keys(kHash, -1);
  std::vector<std::int16_t> vals(kHash, 0);
  int width = minCodeSize + 1;
  int maxCode = clear + 1;
  w.put(clear, width);
  if (count == 0) {
    w.put(clear + 1, width);
    w.finish();
    return;
  }
  int cur = px[0];
  for (std::size_t i = 1; i < count; ++i) {
    int k = px[i];
    std::int32_t key = (cur << 8) | k;
    std::size_t h = (std::size_t(key) * 2654435761u) & (kHash - 1);
    while (keys[h] != -1 && keys[h] != key) h = (h + 1) & (kHash - 1);
    if (keys[h] == key) {
      cur = vals[h];
      continue;
    }
    w.put(cur, width);
    ++maxCode;
    keys[h] = key;
    vals[h] = std::int16_t(maxCode);
    if (maxCode >= (1 << width)) ++width;
    if (maxCode == 4095) {
      w.put(clear, width > 12 ? 12 : width);
      std::fill(keys.begin(), keys.end(), -1);
      width = minCodeSize + 1;
      maxCode = clear + 1;
    }
    cur = k;
  }
  w.put(cur, width);
  w.put(clear + 1, width);
  w.finish();
}

struct Bin {
  double b, g, r;
  double count;
};

/// Median cut over weighted colour points; returns up to maxColors BGR colours.
std::vector<cv::Vec3b> medianCut(std::vector<Bin> pts, int maxColors) {
  struct Box {
    std::size_t lo, hi;
  };
  std::vector<Box> boxes{{0, pts.size()}};
  auto axisRange = [&](const Box& bx, int& axis) {
    double mn[3] = {1e9, 1e9, 1e9}, mx[3] = {-1e9, -1e9, -1e9};
    for (std::size_t i = bx.lo; i < bx.hi; ++i) {
      const double v[3] = {pts[i].b, pts[i].g, pts[i].r};
      for (int a = 0; a < 3; ++a) {
        mn[a] = std::min(mn[a], v[a]);
        mx[a] = std::max(mx[a], v[a]);
      }
    }
    // Weights: the eye is most sensitive to green, least to blue.
    const double wgt[3] = {0.7, 1.2, 1.0};
    axis = 0;
    double best = -1;
    for (int a = 0; a < 3; ++a) {
      double r = (mx[a] - mn[a]) * wgt[a];
      if (r > best) {
        best = r;
        axis = a;
      }
    }
    return best;
  };
  while (int(boxes.size()) < maxColors) {
    int bestBox = -1, bestAxis = 0;
    double bestScore = 0;
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      if (boxes[i].hi - boxes[i].lo < 2) continue;
      int axis;
      double range = axisRange(boxes[i], axis);
      double cnt = 0;
      for (std::size_t j = boxes[i].lo; j < boxes[i].hi; ++j) cnt += pts[j].count;
      double score = range * std::sqrt(cnt);
      if (score > bestScore) {
        bestScore = score;
        bestBox = int(i);
        bestAxis = axis;
      }
    }
    if (bestBox < 0) break;
    Box bx = boxes[std::size_t(bestBox)];
    auto key = [bestAxis](const Bin& p) { return bestAxis == 0 ? p.b : bestAxis == 1 ? p.g : p.r; };
    std::sort(pts.begin() + long(bx.lo), pts.begin() + long(bx.hi), [&](const Bin& a, const Bin& b) {
      double ka = key(a), kb = key(b);
      if (ka != kb) return ka < kb;
      if (a.b != b.b) return a.b < b.b;
      if (a.g != b.g) return a.g < b.g;
      return a.r < b.r;
    });
    double total = 0;
    for (std::size_t j = bx.lo; j < bx.hi; ++j) total += pts[j].count;
    double acc = 0;
    std::size_t split = bx.lo + 1;
    for (std::size_t j = bx.lo; j < bx.hi - 1; ++j) {
      acc += pts[j].count;
      split = j + 1;
      if (acc >= total / 2) break;
    }
    boxes[std::size_t(bestBox)] = {bx.lo, split};
    boxes.push_back({split, bx.hi});
  }
  std::vector<cv::Vec3b> pal;
  for (const Box& bx : boxes) {
    double s[3] = {0, 0, 0}, c = 0;
    for (std::size_t j = bx.lo; j < bx.hi; ++j) {
      s[0] += pts[j].b * pts[j].count;
      s[1] += pts[j].g * pts[j].count;
      s[2] += pts[j].r * pts[j].count;
      c += pts[j].count;
    }
    if (c <= 0) continue;
    pal.push_back(cv::Vec3b(cv::saturate_cast<uchar>(s[0] / c), cv::saturate_cast<uchar>(s[1] / c),
                            cv::saturate_cast<uchar>(s[2] / c)));
  }
  return pal;
}

constexpr int kBayer8[8][8] = {{0, 32, 8, 40, 2, 34, 10, 42},  {48, 16, 56, 24, 50, 18, 58, 26},
                               {12, 44, 4, 36, 14, 46, 6, 38},  {60, 28, 52, 20, 62, 30, 54, 22},
                               {3, 35, 11, 43, 1, 33, 9, 41},   {51, 19, 59, 27, 49, 17, 57, 25},
                               {15, 47, 7, 39, 13, 45, 5, 37},  {63, 31, 55, 23, 61, 29, 53, 21}};

}  // namespace

struct GifEncoder::Impl {
  int width, height;
  EncodeOptions opt;
  std::vector<std::vector<uchar>> stored;  // PNG-compressed BGRA (alpha 0 or 255)
  std::vector<int> delays;
  std::vector<double> hist;  // 32768 bins x (count, b, g, r)
  std::unordered_map<std::uint32_t, std::uint32_t> exact;  // colour -> count, while <= 256 colours
  bool exactOverflow = false;

  // Palette lookup.
  std::vector<cv::Vec3b> palette;
  int transparentIndex = 0;
  std::vector<std::int16_t> cache;  // 6 bits per channel
  double orderedStrength = 0;
  cv::Mat prevSrc;                  // previous flattened frame (Floyd-Steinberg stability)
  std::vector<std::uint8_t> prevIdx;

  cv::Mat flatten(const cv::Mat& in) const {
    cv::Mat f(height, width, CV_8UC4);
    const double bg[3] = {opt.background[0], opt.background[1], opt.background[2]};
    for (int y = 0; y < height; ++y) {
      cv::Vec4b* o = f.ptr<cv::Vec4b>(y);
      if (in.channels() == 3) {
        const cv::Vec3b* s = in.ptr<cv::Vec3b>(y);
        for (int x = 0; x < width; ++x) o[x] = cv::Vec4b(s[x][0], s[x][1], s[x][2], 255);
        continue;
      }
      const cv::Vec4b* s = in.ptr<cv::Vec4b>(y);
      for (int x = 0; x < width; ++x) {
        int a = s[x][3];
        if (opt.transparent && a < 128) {
          o[x] = cv::Vec4b(0, 0, 0, 0);
        } else if (a == 255) {
          o[x] = s[x];
        } else {
          cv::Vec4b v;
          for (int c = 0; c < 3; ++c) v[c] = uchar((s[x][c] * a + bg[c] * (255 - a) + 127) / 255);
          v[3] = 255;
          o[x] = v;
        }
      }
    }
    return f;
  }

  void accumulate(const cv::Mat& f) {
    std::uint32_t last = 0xFFFFFFFFu;
    for (int y = 0; y < height; ++y) {
      const cv::Vec4b* s = f.ptr<cv::Vec4b>(y);
      for (int x = 0; x < width; ++x) {
        if (s[x][3] == 0) continue;
        std::size_t bin = (std::size_t(s[x][0] >> 3) << 10) | (std::size_t(s[x][1] >> 3) << 5) | (s[x][2] >> 3);
        double* h = &hist[bin * 4];
        h[0] += 1;
        h[1] += s[x][0];
        h[2] += s[x][1];
        h[3] += s[x][2];
        if (!exactOverflow) {
          std::uint32_t key = std::uint32_t(s[x][0]) | (std::uint32_t(s[x][1]) << 8) | (std::uint32_t(s[x][2]) << 16);
          if (key == last) continue;
          last = key;
          exact[key] += 1;
          if (exact.size() > 255) {
            exactOverflow = true;
            exact.clear();
          }
        }
      }
    }
  }

  void buildPalette() {
    if (!exactOverflow) {
      std::vector<std::uint32_t> keys;
      for (auto& kv : exact) keys.push_back(kv.first);
      std::sort(keys.begin(), keys.end());
      for (auto k : keys) palette.push_back(cv::Vec3b(uchar(k & 0xFF), uchar((k >> 8) & 0xFF), uchar(k >> 16)));
    } else {
      std::vector<Bin> pts;
      for (std::size_t i = 0; i < 32768; ++i) {
        const double* h = &hist[i * 4];
        if (h[0] > 0) pts.push_back({h[1] / h[0], h[2] / h[0], h[3] / h[0], h[0]});
      }
      palette = medianCut(std::move(pts), 255);
    }
    if (palette.empty()) palette.push_back(cv::Vec3b(0, 0, 0));
    transparentIndex = int(palette.size());
    cache.assign(1 << 18, -1);
    orderedStrength = opt.ditherStrength;
    if (orderedStrength <= 0 && palette.size() > 1) {
      std::vector<double> nn;
      for (std::size_t i = 0; i < palette.size(); ++i) {
        double best = 1e18;
        for (std::size_t j = 0; j < palette.size(); ++j) {
          if (i == j) continue;
          double d2 = 0;
          for (int c = 0; c < 3; ++c) d2 += double(palette[i][c] - palette[j][c]) * (palette[i][c] - palette[j][c]);
          best = std::min(best, d2);
        }
        nn.push_back(std::sqrt(best));
      }
      std::nth_element(nn.begin(), nn.begin() + long(nn.size() / 2), nn.end());
      orderedStrength = nn[nn.size() / 2];
    }
  }

  int nearest(int b, int g, int r) {
    int key = ((b >> 2) << 12) | ((g >> 2) << 6) | (r >> 2);
    std::int16_t& c = cache[std::size_t(key)];
    if (c >= 0 && exactOverflow) return c;
    int best = 0;
    long bestD = 1L << 40;
    for (std::size_t i = 0; i < palette.size(); ++i) {
      long db = b - palette[i][0], dg = g - palette[i][1], dr = r - palette[i][2];
      long dist = 2 * db * db + 4 * dg * dg + 3 * dr * dr;
      if (dist < bestD) {
        bestD = dist;
        best = int(i);
      }
    }
    c = std::int16_t(best);
    return best;
  }

  /// Maps a flattened frame to palette indices (transparent index for alpha 0).
  void quantize(const cv::Mat& f, std::vector<std::uint8_t>& idx) {
    idx.assign(std::size_t(width) * std::size_t(height), std::uint8_t(transparentIndex));
    Dither dither = exactOverflow ? opt.dither : Dither::None;
    if (!exactOverflow) {
      std::unordered_map<std::uint32_t, int> lut;
      for (std::size_t i = 0; i < palette.size(); ++i)
        lut[std::uint32_t(palette[i][0]) | (std::uint32_t(palette[i][1]) << 8) | (std::uint32_t(palette[i][2]) << 16)] =
            int(i);
      for (int y = 0; y < height; ++y) {
        const cv::Vec4b* s = f.ptr<cv::Vec4b>(y);
        for (int x = 0; x < width; ++x) {
          if (s[x][3] == 0) continue;
          std::uint32_t k = std::uint32_t(s[x][0]) | (std::uint32_t(s[x][1]) << 8) | (std::uint32_t(s[x][2]) << 16);
          auto it = lut.find(k);
          idx[std::size_t(y) * std::size_t(width) + std::size_t(x)] =
              std::uint8_t(it != lut.end() ? it->second : nearest(s[x][0], s[x][1], s[x][2]));
        }
      }
      return;
    }
    if (dither == Dither::FloydSteinberg) {
      std::vector<float> err0(std::size_t(width + 2) * 3, 0.f), err1(std::size_t(width + 2) * 3, 0.f);
      for (int y = 0; y < height; ++y) {
        std::fill(err1.begin(), err1.end(), 0.f);
        const cv::Vec4b* s = f.ptr<cv::Vec4b>(y);
        for (int x = 0; x < width; ++x) {
          if (s[x][3] == 0) continue;
          float v[3];
          for (int c = 0; c < 3; ++c) v[c] = std::clamp(s[x][c] + err0[std::size_t(x + 1) * 3 + std::size_t(c)], 0.f, 255.f);
          std::size_t at = std::size_t(y) * std::size_t(width) + std::size_t(x);
          // Temporal stability: a pixel whose colour did not change since the
          // previous frame keeps its index (no shimmer in still areas).
          int i = (!prevIdx.empty() && prevSrc.ptr<cv::Vec4b>(y)[x] == s[x] && prevIdx[at] != transparentIndex)
                      ? prevIdx[at]
                      : nearest(int(v[0] + 0.5f), int(v[1] + 0.5f), int(v[2] + 0.5f));
          idx[std::size_t(y) * std::size_t(width) + std::size_t(x)] = std::uint8_t(i);
          for (int c = 0; c < 3; ++c) {
            float e = v[c] - palette[std::size_t(i)][c];
            err0[std::size_t(x + 2) * 3 + std::size_t(c)] += e * 7 / 16;
            err1[std::size_t(x) * 3 + std::size_t(c)] += e * 3 / 16;
            err1[std::size_t(x + 1) * 3 + std::size_t(c)] += e * 5 / 16;
            err1[std::size_t(x + 2) * 3 + std::size_t(c)] += e * 1 / 16;
          }
        }
        std::swap(err0, err1);
      }
      prevSrc = f;
      prevIdx = idx;
      return;
    }
    const float strength = dither == Dither::Ordered ? float(orderedStrength) : 0.f;
    for (int y = 0; y < height; ++y) {
      const cv::Vec4b* s = f.ptr<cv::Vec4b>(y);
      for (int x = 0; x < width; ++x) {
        if (s[x][3] == 0) continue;
        float t = (float(kBayer8[y & 7][x & 7]) + 0.5f) / 64.f - 0.5f;
        int v[3];
        for (int c = 0; c < 3; ++c) v[c] = std::clamp(int(std::lround(s[x][c] + t * strength)), 0, 255);
        idx[std::size_t(y) * std::size_t(width) + std::size_t(x)] = std::uint8_t(nearest(v[0], v[1], v[2]));
      }
    }
  }
};

GifEncoder::GifEncoder(int width, int height, const EncodeOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->width = width;
  impl_->height = height;
  impl_->opt = options;
  impl_->hist.assign(32768 * 4, 0.0);
}
GifEncoder::~GifEncoder() = default;
int GifEncoder::frames() const { return int(impl_->stored.size()); }

void GifEncoder::add(const cv::Mat& frame, int delayCs) {
  CV_Assert(frame.cols == impl_->width && frame.rows == impl_->height && frame.depth() == CV_8U &&
            (frame.channels() == 3 || frame.channels() == 4));
  cv::Mat f = impl_->flatten(frame);
  impl_->accumulate(f);
  std::vector<uchar> buf;
  cv::imencode(".png", f, buf, {cv::IMWRITE_PNG_COMPRESSION, 1});
  impl_->stored.push_back(std::move(buf));
  impl_->delays.push_back(std::max(2, delayCs));
}

std::string GifEncoder::finish() {
  Impl& m = *impl_;
  m.buildPalette();
  int tableSize = 2, bits = 1;
  while (tableSize < int(m.palette.size()) + 1) {
    tableSize *= 2;
    ++bits;
  }
  const int minCodeSize = std::max(2, bits);
  const int W = m.width, H = m.height;

  std::string out = "GIF89a";
  auto u16 = [&out](int v) {
    out.push_back(char(v & 0xFF));
    out.push_back(char((v >> 8) & 0xFF));
  };
  u16(W);
  u16(H);
  out.push_back(char(0x80 | 0x70 | (bits - 1)));  // global table, 8-bit colour resolution
  out.push_back(char(m.transparentIndex));       // background index: transparent
  out.push_back('\0');
  for (int i = 0; i < tableSize; ++i) {
    cv::Vec3b c = i < int(m.palette.size()) ? m.palette[std::size_t(i)] : cv::Vec3b(0, 0, 0);
    out.push_back(char(c[2]));
    out.push_back(char(c[1]));
    out.push_back(char(c[0]));
  }
  // NETSCAPE2.0 looping extension.
  out += "\x21\xFF\x0BNETSCAPE2.0";
  out.push_back('\x03');
  out.push_back('\x01');
  u16(m.opt.loopCount);
  out.push_back('\0');

  const std::uint8_t T = std::uint8_t(m.transparentIndex);
  std::vector<std::uint8_t> idx, prev, sub;
  for (std::size_t k = 0; k < m.stored.size(); ++k) {
    cv::Mat f = cv::imdecode(m.stored[k], cv::IMREAD_UNCHANGED);
    std::vector<uchar>().swap(m.stored[k]);
    m.quantize(f, idx);
    // Transparent clips: every frame disposes to transparent (disposal 2) and
    // is cropped to its opaque pixels. Opaque clips: frames stay (disposal 1)
    // and only pixels that changed are stored; the rest are transparent.
    int disposal;
    int x0 = W, y0 = H, x1 = -1, y1 = -1;
    auto grow = [&](int x, int y) {
      x0 = std::min(x0, x);
      y0 = std::min(y0, y);
      x1 = std::max(x1, x);
      y1 = std::max(y1, y);
    };
    if (m.opt.transparent) {
      disposal = 2;
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
          if (idx[std::size_t(y) * std::size_t(W) + std::size_t(x)] != T) grow(x, y);
    } else {
      disposal = 1;
      if (k == 0) {
        x0 = 0, y0 = 0, x1 = W - 1, y1 = H - 1;
      } else {
        for (int y = 0; y < H; ++y)
          for (int x = 0; x < W; ++x) {
            std::size_t i = std::size_t(y) * std::size_t(W) + std::size_t(x);
            if (idx[i] != prev[i]) grow(x, y);
          }
      }
    }
    if (x1 < 0) x0 = y0 = x1 = y1 = 0;  // nothing to draw: one transparent pixel
    int fw = x1 - x0 + 1, fh = y1 - y0 + 1;
    sub.resize(std::size_t(fw) * std::size_t(fh));
    for (int y = 0; y < fh; ++y)
      for (int x = 0; x < fw; ++x) {
        std::size_t i = std::size_t(y + y0) * std::size_t(W) + std::size_t(x + x0);
        std::uint8_t v = idx[i];
        if (!m.opt.transparent && k > 0 && v == prev[i]) v = T;
        sub[std::size_t(y) * std::size_t(fw) + std::size_t(x)] = v;
      }
    if (!m.opt.transparent) prev.swap(idx);

    // Graphic control extension: disposal, delay, transparent index.
    out += "\x21\xF9\x04";
    out.push_back(char((disposal << 2) | 1));
    u16(m.delays[k]);
    out.push_back(char(T));
    out.push_back('\0');
    // Image descriptor (no local table, not interlaced).
    out.push_back('\x2C');
    u16(x0);
    u16(y0);
    u16(fw);
    u16(fh);
    out.push_back('\0');
    lzwEncode(sub.data(), sub.size(), minCodeSize, out);
  }
  out.push_back('\x3B');
  m.stored.clear();
  return out;
}

}  // namespace sketchanim::gif
