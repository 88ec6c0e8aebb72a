#include "sketchanim/render/render.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace sketchanim {

RenderTexture prepareTexture(const cv::Mat& bgra) {
  if (bgra.empty()) throw std::invalid_argument("prepareTexture: empty texture");
  if (bgra.type() != CV_8UC4 && bgra.type() != CV_8UC3)
    throw std::invalid_argument("prepareTexture: texture must be CV_8UC4 or CV_8UC3");
  static std::atomic<uint64_t> nextId{1};
  RenderTexture t;
  t.id = nextId.fetch_add(1);
  t.width = bgra.cols;
  t.height = bgra.rows;
  const size_t w = static_cast<size_t>(t.width), h = static_cast<size_t>(t.height);
  t.bgraPremultiplied.resize(w * h * 4);
  t.alpha.resize(w * h);
  t.transparentCount.assign((w + 1) * (h + 1), 0);
  t.transparentBits.assign((w * h + 63) / 64, 0);
  uint16_t* out = t.bgraPremultiplied.data();
  const int ch = bgra.channels();
  for (size_t y = 0; y < h; ++y) {
    const uint8_t* row = bgra.ptr<uint8_t>(static_cast<int>(y));
    int32_t* sat = t.transparentCount.data() + (y + 1) * (w + 1);
    const int32_t* above = sat - (w + 1);
    int32_t rowCount = 0;
    for (size_t x = 0; x < w; ++x, out += 4) {
      const uint8_t* p = row + x * ch;
      const uint32_t a = ch == 4 ? p[3] : 255;
      // round(c * a * 257 / 255): 255 is odd, so no ties.
      for (int c = 0; c < 3; ++c) out[c] = static_cast<uint16_t>((p[c] * a * 257 + 127) / 255);
      out[3] = static_cast<uint16_t>(a * 257);
      t.alpha[y * w + x] = static_cast<uint8_t>(a);
      if (a == 0) t.transparentBits[(y * w + x) >> 6] |= uint64_t{1} << ((y * w + x) & 63);
      rowCount += a == 0 ? 1 : 0;
      sat[x + 1] = above[x + 1] + rowCount;
    }
  }
  // Mip levels: 2x2 box filter (edge texels repeated for odd sizes), rounded.
  int lw = t.width, lh = t.height;
  const uint16_t* prev = t.bgraPremultiplied.data();
  while (std::max(lw, lh) > 1 && t.levels.size() < 12) {
    RenderTexture::Level L;
    L.width = (lw + 1) / 2;
    L.height = (lh + 1) / 2;
    L.bgraPremultiplied.resize(static_cast<size_t>(L.width) * L.height * 4);
    for (int y = 0; y < L.height; ++y) {
      const size_t y0 = static_cast<size_t>(2 * y), y1 = static_cast<size_t>(std::min(2 * y + 1, lh - 1));
      for (int x = 0; x < L.width; ++x) {
        const size_t x0 = static_cast<size_t>(2 * x), x1 = static_cast<size_t>(std::min(2 * x + 1, lw - 1));
        uint16_t* o = L.bgraPremultiplied.data() + (static_cast<size_t>(y) * L.width + x) * 4;
        for (int c = 0; c < 4; ++c)
          o[c] = static_cast<uint16_t>((prev[(y0 * lw + x0) * 4 + c] + prev[(y0 * lw + x1) * 4 + c] +
                                        prev[(y1 * lw + x0) * 4 + c] + prev[(y1 * lw + x1) * 4 + c] + 2) / 4);
      }
    }
    t.levels.push_back(std::move(L));
    lw = t.levels.back().width;
    lh = t.levels.back().height;
    prev = t.levels.back().bgraPremultiplied.data();
  }
  return t;
}

namespace detail {

struct RenderTriangle {
  int64_t j0, j1;  // sample rows with covered centres (clamped to the image), j0 <= j1
  int64_t i0, i1;  // sample columns (conservative, clamped to the image)
  int32_t px0, px1, py0, py1;  // the pixels holding those sample columns and rows
  // Conservative column bounds of the covered samples in the s sample rows
  // of the pixel row starting at sample row j0 + d: max over m of
  // bx[m] + bs[m] d (m = 0, 1) from below, min over m = 2, 3 from above.
  double bx[4], bs[4];
  // Edge functions over sample indices: E_k(i, j) = ea[k] i + eb[k] j + ec[k]
  // (top-left bias folded in), sample (i, j) covered iff all three are >= 0.
  int64_t ea[3], eb[3], ec[3];
  double ua, ub, uc, va, vb, vc, za, zb, zc;  // affine attributes in sample coordinates
  bool alphaTest;  // some sample may land on a discarded texel
};

}  // namespace detail

using Tri = detail::RenderTriangle;

MeshRenderer::MeshRenderer() = default;
MeshRenderer::~MeshRenderer() = default;
MeshRenderer::MeshRenderer(const MeshRenderer&) = default;
MeshRenderer::MeshRenderer(MeshRenderer&&) noexcept = default;
MeshRenderer& MeshRenderer::operator=(const MeshRenderer&) = default;
MeshRenderer& MeshRenderer::operator=(MeshRenderer&&) noexcept = default;

namespace {

constexpr int64_t kSub = 256;          // fixed-point steps per coverage sample
constexpr double kMaxCoord = 1 << 20;  // |sample coordinate| limit (keeps int64 products exact)
constexpr double kBoundMargin = 1.0 / 64;  // samples (see RenderTriangle::bx)

int64_t floorDiv(int64_t a, int64_t b) {  // b > 0
  int64_t q = a / b;
  if ((a % b != 0) && (a < 0)) --q;
  return q;
}
int64_t ceilDiv(int64_t a, int64_t b) { return -floorDiv(-a, b); }  // b > 0

/// std::llround for |x| < 2^52, without the library call: x - trunc(x) is exact.
inline int64_t roundHalfAway(double x) {
  const int64_t t = static_cast<int64_t>(x);  // truncates
  const double f = x - static_cast<double>(t);
  return t + (f >= 0.5 ? 1 : 0) - (f <= -0.5 ? 1 : 0);
}

/// f(p) = a*x + b*y + c through (p_i, f_i).
void affine(const double px[3], const double py[3], const double f[3], double invArea2, double& a, double& b,
            double& c) {
  const double d1x = px[1] - px[0], d1y = py[1] - py[0], d2x = px[2] - px[0], d2y = py[2] - py[0];
  const double df1 = f[1] - f[0], df2 = f[2] - f[0];
  a = (df1 * d2y - df2 * d1y) * invArea2;
  b = (-df1 * d2x + df2 * d1x) * invArea2;
  c = f[0] - a * px[0] - b * py[0];
}

// ---- 4 floats (one premultiplied BGRA value, 0..65535 scale) -------------------
#if defined(__SSE2__)
struct F4 {
  __m128 v;
};
inline F4 splat(float a) { return {_mm_set1_ps(a)}; }
inline F4 operator+(F4 a, F4 b) { return {_mm_add_ps(a.v, b.v)}; }
inline F4 operator*(F4 a, F4 b) { return {_mm_mul_ps(a.v, b.v)}; }
inline F4 zero4() { return {_mm_setzero_ps()}; }
inline float lane3(F4 a) { return _mm_cvtss_f32(_mm_shuffle_ps(a.v, a.v, _MM_SHUFFLE(3, 3, 3, 3))); }
inline F4 loadTexel(const uint16_t* p) {
  const __m128i q = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
  return {_mm_cvtepi32_ps(_mm_unpacklo_epi16(q, _mm_setzero_si128()))};
}
/// Rounds (half to even, as cv::saturate_cast) o * scale to 4 saturated bytes.
inline void storeBytes(F4 o, F4 scale, uint8_t* px) {
  const __m128i i = _mm_cvtps_epi32(_mm_mul_ps(o.v, scale.v));
  const __m128i b = _mm_packus_epi16(_mm_packs_epi32(i, i), _mm_setzero_si128());
  const int32_t word = _mm_cvtsi128_si32(b);
  std::memcpy(px, &word, 4);
}
inline F4 make4(float b, float g, float r, float a) { return {_mm_setr_ps(b, g, r, a)}; }
#else
struct F4 {
  float v[4];
};
inline F4 splat(float a) { return {{a, a, a, a}}; }
inline F4 operator+(F4 a, F4 b) { return {{a.v[0] + b.v[0], a.v[1] + b.v[1], a.v[2] + b.v[2], a.v[3] + b.v[3]}}; }
inline F4 operator*(F4 a, F4 b) { return {{a.v[0] * b.v[0], a.v[1] * b.v[1], a.v[2] * b.v[2], a.v[3] * b.v[3]}}; }
inline F4 zero4() { return splat(0); }
inline float lane3(F4 a) { return a.v[3]; }
inline F4 loadTexel(const uint16_t* p) {
  return {{static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]), static_cast<float>(p[3])}};
}
inline void storeBytes(F4 o, F4 scale, uint8_t* px) {
  for (int q = 0; q < 4; ++q) px[q] = cv::saturate_cast<uint8_t>(o.v[q] * scale.v[q]);
}
inline F4 make4(float b, float g, float r, float a) { return {{b, g, r, a}}; }
#endif

/// Bilinear, premultiplied, edge-clamped lookup at texture position (u, v).
/// The position is clamped to [-1, n-1] texels first (beyond that both taps
/// hit the edge texel anyway; NaN goes to -1), then floored by truncation.
struct TexLevel {
  const uint16_t* data;
  int width, height;
  double scale;  // level texels per level-0 texel
};

typedef uint16_t U16x8 __attribute__((vector_size(16)));
typedef float F32x8 __attribute__((vector_size(32)));
typedef float F32x4v __attribute__((vector_size(16)));

inline F4 fetch(const TexLevel& tex, double u, double v) {
  const int w = tex.width, h = tex.height;
  double x = u * tex.scale - 0.5, y = v * tex.scale - 0.5;
  if (x >= 0 && y >= 0 && x < w - 1 && y < h - 1) {
    // Inside: the 2 x 2 texels are two pairs of neighbours in memory (the
    // same arithmetic as below, in the same order).
    const int ix = static_cast<int>(x), iy = static_cast<int>(y);
    const float fx = static_cast<float>(x - ix), fy = static_cast<float>(y - iy);
    const uint16_t* p = tex.data + (static_cast<size_t>(iy) * w + ix) * 4;
    U16x8 top, bottom;
    std::memcpy(&top, p, sizeof top);
    std::memcpy(&bottom, p + static_cast<size_t>(w) * 4, sizeof bottom);
    const float gx = 1 - fx;
    const F32x8 wx = {gx, gx, gx, gx, fx, fx, fx, fx};
    // Weights (1-fx)(1-fy), fx(1-fy) on top, (1-fx)fy, fx fy below.
    const F32x8 a = __builtin_convertvector(top, F32x8) * (wx * (1 - fy));
    const F32x8 b = __builtin_convertvector(bottom, F32x8) * (wx * fy);
    const F32x4v a0 = {a[0], a[1], a[2], a[3]}, a1 = {a[4], a[5], a[6], a[7]};
    const F32x4v b0 = {b[0], b[1], b[2], b[3]}, b1 = {b[4], b[5], b[6], b[7]};
    const F32x4v r = ((a0 + a1) + b0) + b1;
    F4 out;
    std::memcpy(&out, &r, sizeof out);
    return out;
  }
  x = x > -1.0 ? x : -1.0;
  y = y > -1.0 ? y : -1.0;
  x = x < w - 1 ? x : w - 1;
  y = y < h - 1 ? y : h - 1;
  int ix = static_cast<int>(x), iy = static_cast<int>(y);
  ix -= x < ix ? 1 : 0;
  iy -= y < iy ? 1 : 0;
  const float fx = static_cast<float>(x - ix), fy = static_cast<float>(y - iy);
  const int x0 = std::max(ix, 0), x1 = std::min(ix + 1, w - 1), y0 = std::max(iy, 0), y1 = std::min(iy + 1, h - 1);
  const uint16_t* d = tex.data;
  const size_t r0 = static_cast<size_t>(y0) * w, r1 = static_cast<size_t>(y1) * w;
  const F4 p00 = loadTexel(d + (r0 + x0) * 4), p01 = loadTexel(d + (r0 + x1) * 4);
  const F4 p10 = loadTexel(d + (r1 + x0) * 4), p11 = loadTexel(d + (r1 + x1) * 4);
  return p00 * splat((1 - fx) * (1 - fy)) + p01 * splat(fx * (1 - fy)) + p10 * splat((1 - fx) * fy) +
         p11 * splat(fx * fy);
}

/// The texel a texture coordinate falls in, clamped to 0..n-1 (NaN -> 0).
inline int nearestTexel(double q, double nMinus1) {
  q = q > 0 ? q : 0;
  q = q < nMinus1 ? q : nMinus1;
  return static_cast<int>(q);
}

void checkCommon(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const RenderOptions& opt) {
  if (opt.width <= 0 || opt.height <= 0) throw std::invalid_argument("renderMesh: output size must be positive");
  if (opt.samples < 1 || opt.samples > 8) throw std::invalid_argument("renderMesh: samples must be in 1..8");
  if (opt.threads < 1 || opt.threads > 2) throw std::invalid_argument("renderMesh: threads must be 1 or 2");
  if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= V.rows()))
    throw std::invalid_argument("renderMesh: face index out of range");
}

/// How the transparency test applies: per triangle from the summed-area
/// table (alphaCutoff in [0, 1): exactly the alpha-0 texels are discarded),
/// to every sample (another cutoff in [1, 255)), to none or to all.
enum class AlphaMode { None, Table, PerSample, All };

AlphaMode alphaMode(double cutoff) {
  if (cutoff < 0) return AlphaMode::None;
  if (cutoff < 1) return AlphaMode::Table;
  if (cutoff < 255) return AlphaMode::PerSample;
  return AlphaMode::All;
}

/// Per face, from the summed-area table: 0 when every texel a sample of it
/// can land on has alpha > 0, 2 when all have alpha 0, else 1. Every
/// sample's nearest texel lies in the texel box of the UV triangle (with a
/// margin for rounding).
void faceClasses(const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV, const RenderTexture& tex,
                 std::vector<uint8_t>& out) {
  out.resize(static_cast<size_t>(F.rows()));
  const double tw1 = tex.width - 1, th1 = tex.height - 1;
  const size_t stride = static_cast<size_t>(tex.width) + 1;
  const int32_t* S = tex.transparentCount.data();
  for (int f = 0; f < F.rows(); ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    const double u0 = std::min({UV(a, 0), UV(b, 0), UV(c, 0)}) - 1e-3;
    const double u1 = std::max({UV(a, 0), UV(b, 0), UV(c, 0)}) + 1e-3;
    const double v0 = std::min({UV(a, 1), UV(b, 1), UV(c, 1)}) - 1e-3;
    const double v1 = std::max({UV(a, 1), UV(b, 1), UV(c, 1)}) + 1e-3;
    const size_t tx0 = nearestTexel(u0, tw1), tx1 = nearestTexel(u1, tw1);
    const size_t ty0 = nearestTexel(v0, th1), ty1 = nearestTexel(v1, th1);
    const int64_t count = static_cast<int64_t>(S[(ty1 + 1) * stride + tx1 + 1]) - S[ty0 * stride + tx1 + 1] -
                          S[(ty1 + 1) * stride + tx0] + S[ty0 * stride + tx0];
    const int64_t box = static_cast<int64_t>(tx1 - tx0 + 1) * static_cast<int64_t>(ty1 - ty0 + 1);
    out[f] = count == 0 ? 0 : (count == box ? 2 : 1);
  }
}

/// Triangles in sample space, fixed point, positively oriented, with their
/// attribute planes (uv/texture null: coverage only), clipped to the image's
/// sample rows; those that cover no sample row or (with a texture) only
/// discarded texels are left out. Replaces tris' contents.
void setupTriangles(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d* uvPtr,
                    const RenderTexture* tex, const uint8_t* faceClass, const Eigen::VectorXd& z,
                    const RenderOptions& opt, std::vector<Tri>& tris) {
  const int s = opt.samples;
  const int64_t ws = static_cast<int64_t>(opt.width) * s, hs = static_cast<int64_t>(opt.height) * s;
  const AlphaMode amode = tex ? alphaMode(opt.alphaCutoff) : AlphaMode::None;
  if (amode == AlphaMode::All) {
    tris.clear();
    return;
  }
  // Built in place in entries kept from the last call (every field is set,
  // so they need no zeroing), cut to the kept triangles at the end.
  if (tris.size() < static_cast<size_t>(F.rows())) tris.resize(static_cast<size_t>(F.rows()));
  size_t kept = 0;
  const int sShift = s == 1 ? 0 : (s == 2 ? 1 : (s == 4 ? 2 : (s == 8 ? 3 : -1)));  // s = 2^sShift
  const Eigen::Matrix<double, 2, 3>& M = opt.view;
  // Every vertex to fixed-point sample coordinates once (X, Y; kBad: out of range).
  constexpr int64_t kBad = std::numeric_limits<int64_t>::min();
  std::vector<int64_t> fixedXY(static_cast<size_t>(V.rows()) * 2);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const double x = V(v, 0), y = V(v, 1);
    const double sx = (M(0, 0) * x + M(0, 1) * y + M(0, 2)) * s;
    const double sy = (M(1, 0) * x + M(1, 1) * y + M(1, 2)) * s;
    const bool inRange = std::abs(sx) <= kMaxCoord && std::abs(sy) <= kMaxCoord;
    fixedXY[2 * v] = inRange ? roundHalfAway(sx * kSub) : kBad;
    fixedXY[2 * v + 1] = inRange ? roundHalfAway(sy * kSub) : kBad;
  }
  for (int f = 0; f < F.rows(); ++f) {
    int64_t X[3], Y[3];
    int vi[3] = {F(f, 0), F(f, 1), F(f, 2)};
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      X[k] = fixedXY[2 * static_cast<size_t>(vi[k])];
      Y[k] = fixedXY[2 * static_cast<size_t>(vi[k]) + 1];
      ok &= X[k] != kBad;
    }
    if (!ok) continue;
    int64_t area2 = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0]);
    if (area2 == 0) continue;
    if (area2 < 0) {
      std::swap(X[1], X[2]);
      std::swap(Y[1], Y[2]);
      std::swap(vi[1], vi[2]);
      area2 = -area2;
    }
    Tri& t = tris[kept];  // kept (++kept) unless it covers nothing
    const int64_t minY = std::min({Y[0], Y[1], Y[2]}), maxY = std::max({Y[0], Y[1], Y[2]});
    const int64_t minX = std::min({X[0], X[1], X[2]}), maxX = std::max({X[0], X[1], X[2]});
    t.j0 = std::max<int64_t>(ceilDiv(minY - kSub / 2, kSub), 0);
    t.j1 = std::min<int64_t>(floorDiv(maxY - kSub / 2, kSub), hs - 1);
    t.i0 = std::max<int64_t>(ceilDiv(minX - kSub / 2, kSub), 0);
    t.i1 = std::min<int64_t>(floorDiv(maxX - kSub / 2, kSub), ws - 1);
    if (t.j0 > t.j1 || t.i0 > t.i1) {  // no sample centre in reach
      continue;
    }
    if (sShift >= 0) {
      t.px0 = static_cast<int32_t>(t.i0) >> sShift;
      t.px1 = static_cast<int32_t>(t.i1) >> sShift;
      t.py0 = static_cast<int32_t>(t.j0) >> sShift;
      t.py1 = static_cast<int32_t>(t.j1) >> sShift;
    } else {
      t.px0 = static_cast<int32_t>(t.i0) / s;
      t.px1 = static_cast<int32_t>(t.i1) / s;
      t.py0 = static_cast<int32_t>(t.j0) / s;
      t.py1 = static_cast<int32_t>(t.j1) / s;
    }
    for (int k = 0; k < 3; ++k) {
      const int n = (k + 1) % 3;
      const int64_t dx = X[n] - X[k], dy = Y[n] - Y[k];
      const bool owns = dy < 0 || (dy == 0 && dx > 0);  // top-left rule for this orientation
      const int64_t bias = owns ? 0 : 1;
      // f at sample centre (i, j) = dx (j kSub + kSub/2 - Y[k]) - dy (i kSub + kSub/2 - X[k]).
      t.ea[k] = -dy * kSub;
      t.eb[k] = dx * kSub;
      t.ec[k] = dx * (kSub / 2 - Y[k]) - dy * (kSub / 2 - X[k]) - bias;
    }
    {
      // Edge k with ea > 0 bounds the covered sample columns from below,
      // ea < 0 from above, at i = -(eb j + ec) / ea; taken over a pixel
      // row's s sample rows and widened by kBoundMargin samples (far above
      // the floating-point error). Unused slots never bind.
      int nb[2] = {0, 0};
      for (int k = 0; k < 3; ++k) {
        if (t.ea[k] == 0) continue;
        const int side = t.ea[k] > 0 ? 0 : 1;
        const double invEa = -1.0 / static_cast<double>(t.ea[k]);
        const double slope = static_cast<double>(t.eb[k]) * invEa, spread = slope * (s - 1);
        const double at = static_cast<double>(t.eb[k] * t.j0 + t.ec[k]) * invEa;
        t.bx[2 * side + nb[side]] =
            side == 0 ? at + std::min(0.0, spread) - kBoundMargin : at + std::max(0.0, spread) + kBoundMargin;
        t.bs[2 * side + nb[side]] = slope;
        ++nb[side];
      }
      for (int side = 0; side < 2; ++side)
        for (; nb[side] < 2; ++nb[side]) {
          t.bx[2 * side + nb[side]] = side == 0 ? -1e300 : 1e300;
          t.bs[2 * side + nb[side]] = 0;
        }
    }
    t.alphaTest = amode == AlphaMode::PerSample;
    if (amode == AlphaMode::Table) {
      if (faceClass[f] == 2) {  // every sample would be discarded
        continue;
      }
      t.alphaTest = faceClass[f] == 1;
    }
    const double px[3] = {X[0] / double(kSub), X[1] / double(kSub), X[2] / double(kSub)};
    const double py[3] = {Y[0] / double(kSub), Y[1] / double(kSub), Y[2] / double(kSub)};
    const double a2 = double(kSub * kSub) / static_cast<double>(area2);  // 1 / area2 in samples^2
    if (uvPtr) {
      const Eigen::MatrixX2d& UV = *uvPtr;
      const double fu[3] = {UV(vi[0], 0), UV(vi[1], 0), UV(vi[2], 0)};
      const double fv[3] = {UV(vi[0], 1), UV(vi[1], 1), UV(vi[2], 1)};
      affine(px, py, fu, a2, t.ua, t.ub, t.uc);
      affine(px, py, fv, a2, t.va, t.vb, t.vc);
    } else {
      t.ua = t.ub = t.uc = t.va = t.vb = t.vc = 0;
    }
    if (z.size() == 0) {
      t.za = t.zb = t.zc = 0;
    } else if (opt.depth == DepthInterpolation::PerTriangle) {
      t.za = t.zb = 0;
      t.zc = (z(vi[0]) + z(vi[1]) + z(vi[2])) / 3.0;
    } else {
      const double fz[3] = {z(vi[0]), z(vi[1]), z(vi[2])};
      affine(px, py, fz, a2, t.za, t.zb, t.zc);
    }
    ++kept;
  }
  tris.resize(kept);
}

/// Calls span(j, lo, hi) for every sample row j in [ja, jb] (inside the
/// triangle's rows) where the triangle covers sample centres lo..hi
/// (inclusive), 0 <= lo <= hi < ws. Exact: per edge the first/last covered
/// column is floor(N / d), stepped from row to row as quotient and remainder.
/// (coverageCount walks triangles with it; the renderer evaluates the same
/// edge functions per sample in TileJob, and the tests compare both against
/// the rule.)
template <class Span>
void forEachSpan(const Tri& t, int64_t ja, int64_t jb, int64_t ws, Span&& span) {
  if (ja > jb) return;
  // kind: +1 left bound (lo), -1 right bound (hi), 0 horizontal (row in or out).
  int kind[3];
  int64_t q[3], r[3], d[3], dq[3], dr[3];
  for (int k = 0; k < 3; ++k) {
    // E_k(i, j) = C(j) + A i over sample centres; covered iff E_k >= 0.
    const int64_t A = t.ea[k];
    const int64_t C = t.eb[k] * ja + t.ec[k];
    int64_t N, D;
    if (A > 0) {  // i >= ceil(-C / A)
      kind[k] = 1;
      N = -C + A - 1;
      d[k] = A;
      D = -t.eb[k];
    } else if (A < 0) {  // i <= floor(C / -A)
      kind[k] = -1;
      N = C;
      d[k] = -A;
      D = t.eb[k];
    } else {  // whole row iff C >= 0; q holds C, stepped by dq
      kind[k] = 0;
      q[k] = C;
      dq[k] = t.eb[k];
      r[k] = dr[k] = d[k] = 0;
      continue;
    }
    q[k] = floorDiv(N, d[k]);
    r[k] = N - q[k] * d[k];
    dq[k] = floorDiv(D, d[k]);
    dr[k] = D - dq[k] * d[k];
  }
  for (int64_t j = ja; j <= jb; ++j) {
    int64_t lo = 0, hi = ws - 1;
    for (int k = 0; k < 3; ++k) {
      if (kind[k] > 0)
        lo = std::max(lo, q[k]);
      else if (kind[k] < 0)
        hi = std::min(hi, q[k]);
      else if (q[k] < 0)
        hi = -1;
    }
    if (lo <= hi) span(j, lo, hi);
    for (int k = 0; k < 3; ++k) {
      q[k] += dq[k];
      if (kind[k] != 0) {
        r[k] += dr[k];
        if (r[k] >= d[k]) {
          r[k] -= d[k];
          ++q[k];
        }
      }
    }
  }
}

/// Depth-layer keys: the high 32 bits hold z (as a float) mapped to a signed
/// integer of the same order, the low 32 bits ~triangle index, so a larger
/// key is in front and on equal z the lower index wins. Empty: kEmpty.
constexpr int64_t kEmpty = std::numeric_limits<int64_t>::min();

inline int32_t keyTriangle(uint64_t key) { return static_cast<int32_t>(~static_cast<uint32_t>(key)); }

// ---- 4-lane vectors (GCC/Clang vector extensions: any target compiles them,
// an AVX2 build gets one register per vector) -------------------------------
typedef int64_t I64x4 __attribute__((vector_size(32)));
typedef uint64_t U64x4 __attribute__((vector_size(32)));
typedef double F64x4 __attribute__((vector_size(32)));
typedef float F32x4 __attribute__((vector_size(16)));
typedef int32_t I32x4 __attribute__((vector_size(16)));
typedef uint32_t U32x4 __attribute__((vector_size(16)));

inline void load4(I64x4& v, const int64_t* p) { std::memcpy(&v, p, sizeof v); }
inline void store4(int64_t* p, const I64x4& v) { std::memcpy(p, &v, sizeof v); }

/// Where a tile keeps its coverage samples. The tile is tw x th pixels; a
/// "unit" is one pixel (samples >= 2) or 4 pixels of a row (samples == 1)
/// and holds g groups of 4 lanes; lane l of group q is the sample at offset
/// (oi, oj) from the unit's first sample (invalid lanes: padding when
/// samples^2 is not a multiple of 4). Pixel p (row-major in the tile) keeps
/// its samples (row-major within the pixel) at slots p * slotsPerPixel + k.
struct TileLayout {
  int s = 1, ns = 1;   // samples per axis, per pixel
  int g = 1, gpx = 1;  // groups per unit, pixels per unit
  int tw = 32, th = 16;
  int slotsPerPixel = 1;
  size_t slots = 0;  // per depth layer
  int oi[16][4] = {}, oj[16][4] = {};
  bool valid[16][4] = {};

  explicit TileLayout(int samples) : s(samples), ns(samples * samples) {
    if (s == 1) {
      gpx = 4;
      g = 1;
      slotsPerPixel = 1;
      for (int l = 0; l < 4; ++l) {
        oi[0][l] = l;
        valid[0][l] = true;
      }
    } else {
      gpx = 1;
      g = (ns + 3) / 4;
      slotsPerPixel = 4 * g;
      for (int q = 0; q < g; ++q)
        for (int l = 0; l < 4; ++l) {
          const int k = 4 * q + l;
          valid[q][l] = k < ns;
          oi[q][l] = k < ns ? k % s : 0;
          oj[q][l] = k < ns ? k / s : 0;
        }
    }
    // At most kTileSlots samples per layer (both layers stay in the L1
    // cache); power-of-two sides.
    tw = 1 << twShift;
    while ((static_cast<size_t>(tw) << (thShift + 1)) * slotsPerPixel <= kTileSlots) ++thShift;
    th = 1 << thShift;
    slots = static_cast<size_t>(tw) * th * slotsPerPixel;
  }
  int twShift = 5, thShift = 0;
  static constexpr size_t kTileSlots = 2048;
};

/// Everything the tiles need; run<S>() rasterises and shades one tile.
struct TileJob {
  const std::vector<Tri>& tris;
  const RenderTexture& tex;
  TexLevel level;  // where colours are looked up
  const RenderOptions& opt;
  const TileLayout& lay;
  cv::Mat& out;
  const int32_t* tileStart;
  const int32_t* tileTris;
  int tilesX;
  int64_t ws;  // sample columns
  bool useBgImage;
  int bgch;
  F4 bgColor;  // premultiplied, 0..65535 scale
  uint8_t emptyPx[4];
  int thr;  // discard alpha <= thr (alphaTest triangles)
  const uint64_t* transparentBits;  // when not null (thr == 0): the test reads these bits
  double tw1, th1;

  static constexpr float kInvFull = 1.0f / 65535.0f;

  // Composite the pixel's premultiplied colour over the background; store straight 8-bit.
  void finish(F4 acc, const uint8_t* bgpx, uint8_t* px) const {
    F4 o = acc;
    if (!opt.transparent) {
      F4 bg = bgColor;
      if (bgpx) {
        const float a = bgch == 4 ? bgpx[3] : 255.0f, ka = a * (257.0f / 255.0f);
        bg = make4(bgpx[0] * ka, bgpx[1] * ka, bgpx[2] * ka, a * 257.0f);
      }
      o = acc + splat(1.0f - lane3(acc) * kInvFull) * bg;
    }
    const float a = lane3(o);
    if (a <= 0.0f) {
      std::memset(px, 0, 4);
      return;
    }
    const float inv = 255.0f / a;
    storeBytes(o, make4(inv, inv, inv, 1.0f / 257.0f), px);
  }

  F4 shade(int32_t front, int32_t behind, double cx, double cy) const {
    const Tri& t = tris[front];
    F4 c = fetch(level, t.ua * cx + t.ub * cy + t.uc, t.va * cx + t.vb * cy + t.vc);
    const float ca = lane3(c);
    if (behind >= 0 && ca < 65535.0f) {
      const Tri& b = tris[behind];
      const F4 d = fetch(level, b.ua * cx + b.ub * cy + b.uc, b.va * cx + b.vb * cy + b.vc);
      c = c + splat(1.0f - ca * kInvFull) * d;
    }
    return c;
  }

  void background(int y, int x0, int x1) const {  // pixels x0..x1 of row y
    uint8_t* orow = out.ptr<uint8_t>(y);
    if (useBgImage) {
      const uint8_t* bgrow = opt.backgroundImage.ptr<uint8_t>(y);
      for (int x = x0; x <= x1; ++x) finish(zero4(), bgrow + x * bgch, orow + 4 * x);
    } else if ((emptyPx[0] | emptyPx[1] | emptyPx[2] | emptyPx[3]) == 0) {
      std::memset(orow + 4 * x0, 0, 4 * static_cast<size_t>(x1 - x0 + 1));
    } else {
      for (int x = x0; x <= x1; ++x) std::memcpy(orow + 4 * x, emptyPx, 4);
    }
  }

  /// Inserts triangle ti's samples into the tile at pixel (tx0, ty0), units
  /// ua..ub of pixel row py (tile-relative unit indices); exact per lane, so
  /// the units only need to include every covered one.
  template <int S>
  void rasterRow(const Tri& t, int64_t low, int tx0, int ty0, int py, int ua, int ub, int64_t* K1, int64_t* K2,
                 const I64x4* laneE, const F64x4* laneX, const F64x4* laneY) const {
    const int s = S > 0 ? S : lay.s;
    const int g = S == 1 ? 1 : (S == 2 ? 1 : lay.g);
    const int gpx = S == 1 ? 4 : (S >= 2 ? 1 : lay.gpx);
    const int64_t i = static_cast<int64_t>(tx0 + ua * gpx) * s, j = static_cast<int64_t>(py) * s;
    int64_t e0 = t.ea[0] * i + t.eb[0] * j + t.ec[0];
    int64_t e1 = t.ea[1] * i + t.eb[1] * j + t.ec[1];
    int64_t e2 = t.ea[2] * i + t.eb[2] * j + t.ec[2];
    const int64_t step = static_cast<int64_t>(s) * gpx;
    const int64_t d0 = t.ea[0] * step, d1 = t.ea[1] * step, d2 = t.ea[2] * step;
    const double yc = static_cast<double>(j) + 0.5;
    double xc = static_cast<double>(static_cast<int64_t>(tx0 + ua * gpx) * s) + 0.5;
    const double dxc = static_cast<double>(step);
    const I64x4 emptyV = {kEmpty, kEmpty, kEmpty, kEmpty};
    const I64x4 lowV = {low, low, low, low};
    size_t slot = (static_cast<size_t>(py - ty0) * (lay.tw / gpx) + static_cast<size_t>(ua)) * (4 * g);
    const uint8_t* alphaPlane = tex.alpha.data();
    const int texW = tex.width;
    // One group (4 lanes) of samples: coverage mask m (-1 where covered),
    // sample centres x, y; inserts the depth keys.
    auto insert = [&](auto alphaTest, const I64x4& covered, const F64x4& x, const F64x4& y, const F64x4& zrow,
                      size_t at) {
      I64x4 m = covered;
      if (alphaTest) {
        int64_t ml[4];
        double xl[4], yl[4];
        std::memcpy(ml, &covered, sizeof ml);
        std::memcpy(xl, &x, sizeof xl);
        std::memcpy(yl, &y, sizeof yl);
        for (int l = 0; l < 4; ++l) {
          if (!ml[l]) continue;
          // The nearest texel's alpha: transparent texels hide nothing.
          const int tx = nearestTexel(t.ua * xl[l] + t.ub * yl[l] + t.uc, tw1);
          const int ty = nearestTexel(t.va * xl[l] + t.vb * yl[l] + t.vc, th1);
          const size_t texel = static_cast<size_t>(ty) * texW + tx;
          if (transparentBits ? (transparentBits[texel >> 6] >> (texel & 63)) & 1 : alphaPlane[texel] <= thr) ml[l] = 0;
        }
        std::memcpy(&m, ml, sizeof ml);
      }
      const F64x4 zd = t.za * x + zrow;  // = za x + (zb y + zc)
      F32x4 zf = __builtin_convertvector(zd, F32x4);
      zf += 0.0f;  // -0 -> +0 (equal depths compare equal)
      I32x4 bits = (I32x4)zf;
      bits ^= (bits >> 31) & 0x7fffffff;
      const U64x4 hi = __builtin_convertvector((U32x4)bits, U64x4) << 32;
      I64x4 key = (I64x4)hi | lowV;
      key = m != 0 ? key : emptyV;  // kEmpty changes nothing below
      I64x4 a, b;
      load4(a, K1 + at);
      load4(b, K2 + at);
      const I64x4 keyGreater = key > a;
      const I64x4 mn = keyGreater ? a : key;
      store4(K2 + at, mn > b ? mn : b);    // max(b, min(key, a))
      store4(K1 + at, keyGreater ? key : a);  // max(a, key)
    };
    if constexpr (S == 1 || S == 2) {  // one group per unit, kept in registers
      const I64x4 zero = {0, 0, 0, 0};
      I64x4 E0 = e0 + laneE[0], E1 = e1 + laneE[1], E2 = e2 + laneE[2];
      const I64x4 D0 = zero + d0, D1 = zero + d1, D2 = zero + d2;
      F64x4 x = xc + laneX[0];
      const F64x4 y = yc + laneY[0], zrow = t.zb * y + t.zc;
      auto walk = [&](auto alphaTest) {
        for (int u = ua; u <= ub; ++u, slot += 4) {
          insert(alphaTest, ((E0 | E1) | E2) >= 0, x, y, zrow, slot);  // -1 where covered
          E0 += D0;
          E1 += D1;
          E2 += D2;
          x += dxc;
        }
      };
      if (t.alphaTest)
        walk(std::true_type());
      else
        walk(std::false_type());
    } else {
      for (int u = ua; u <= ub; ++u, e0 += d0, e1 += d1, e2 += d2, xc += dxc) {
        for (int q = 0; q < g; ++q, slot += 4) {
          const I64x4 E = ((e0 + laneE[3 * q]) | (e1 + laneE[3 * q + 1])) | (e2 + laneE[3 * q + 2]);
          if ((E[0] & E[1] & E[2] & E[3]) < 0) continue;  // no lane covered
          const F64x4 y = yc + laneY[q];
          insert(t.alphaTest, E >= 0, xc + laneX[q], y, t.zb * y + t.zc, slot);
        }
      }
    }
  }

  /// S = samples per axis when fixed at compile time, else 0.
  template <int S>
  void run(int tile, int64_t* keys) const {
    const int s = S > 0 ? S : lay.s;
    const int gpx = S == 1 ? 4 : (S >= 2 ? 1 : lay.gpx);
    const int tx0 = (tile % tilesX) * lay.tw, ty0 = (tile / tilesX) * lay.th;
    const int tx1 = std::min(opt.width, tx0 + lay.tw) - 1, ty1 = std::min(opt.height, ty0 + lay.th) - 1;
    const int32_t* list = tileTris + tileStart[tile];
    const int nList = tileStart[tile + 1] - tileStart[tile];
    if (nList == 0) {
      for (int y = ty0; y <= ty1; ++y) background(y, tx0, tx1);
      return;
    }
    int64_t* K1 = keys;              // front layer
    int64_t* K2 = keys + lay.slots;  // the layer behind
    // The layers hold kEmpty on entry (the buffer starts so, and pass 2 puts
    // back kEmpty wherever pass 1 wrote); per tile row, the pixel columns
    // pass 1 wrote (tile-relative): pass 2 looks only there.
    int rowLo[64], rowHi[64];  // lay.th <= TileLayout::kTileSlots / 32 = 64
    for (int r = 0; r < lay.th; ++r) {
      rowLo[r] = lay.tw;
      rowHi[r] = -1;
    }

    // Pass 1: coverage, transparency discard and the two depth layers.
    for (int n = 0; n < nList; ++n) {
      const int32_t ti = list[n];
      const Tri& t = tris[ti];
      const int64_t low = static_cast<int64_t>(static_cast<uint32_t>(~static_cast<uint32_t>(ti)));
      const int pxa = std::max(t.px0, tx0), pxb = std::min(t.px1, tx1);
      const int pya = std::max(t.py0, ty0), pyb = std::min(t.py1, ty1);
      if (pxa > pxb || pya > pyb) continue;
      constexpr int kG = S == 1 || S == 2 ? 1 : 16;
      I64x4 laneE[3 * kG] = {};
      F64x4 laneX[kG] = {}, laneY[kG] = {};
      if (S == 1) {  // lanes: 4 pixels of a row
        for (int k = 0; k < 3; ++k) {
          const int64_t A = t.ea[k];
          laneE[k] = I64x4{0, A, 2 * A, 3 * A};
        }
        laneX[0] = F64x4{0, 1, 2, 3};
        laneY[0] = F64x4{0, 0, 0, 0};
      } else if (S == 2) {  // lanes: the pixel's 2 x 2 samples
        for (int k = 0; k < 3; ++k) {
          const int64_t A = t.ea[k], B = t.eb[k];
          laneE[k] = I64x4{0, A, B, A + B};
        }
        laneX[0] = F64x4{0, 1, 0, 1};
        laneY[0] = F64x4{0, 0, 1, 1};
      } else {
        for (int q = 0; q < lay.g; ++q) {
          int64_t e[3][4];
          double lx[4], ly[4];
          for (int l = 0; l < 4; ++l) {
            for (int k = 0; k < 3; ++k) e[k][l] = t.ea[k] * lay.oi[q][l] + t.eb[k] * lay.oj[q][l];
            // Padding lanes: far below zero, never covered (|E| < 2^60).
            if (!lay.valid[q][l]) e[0][l] = std::numeric_limits<int64_t>::min() / 2;
            lx[l] = lay.oi[q][l];
            ly[l] = lay.oj[q][l];
          }
          for (int k = 0; k < 3; ++k) std::memcpy(&laneE[3 * q + k], e[k], sizeof e[k]);
          std::memcpy(&laneX[q], lx, sizeof lx);
          std::memcpy(&laneY[q], ly, sizeof ly);
        }
      }
      // Per pixel row, a conservative range of units (see Tri::bx).
      const double dj = static_cast<double>(static_cast<int64_t>(pya) * s - t.j0);
      double xb[4];
      for (int m = 0; m < 4; ++m) xb[m] = t.bx[m] + t.bs[m] * dj;
      const double stepRow[4] = {t.bs[0] * s, t.bs[1] * s, t.bs[2] * s, t.bs[3] * s};
      const double invSG = 1.0 / (static_cast<double>(s) * gpx);  // samples to units
      const double uFirst = static_cast<double>((pxa - tx0) / gpx), uLast = static_cast<double>((pxb - tx0) / gpx);
      const double unitOrigin = static_cast<double>(tx0) * s;
      for (int py = pya; py <= pyb; ++py) {
        const double lo = std::max(xb[0], xb[1]), hi = std::min(xb[2], xb[3]);
        for (int m = 0; m < 4; ++m) xb[m] += stepRow[m];
        const double ulo = std::max(uFirst, std::floor((lo - unitOrigin) * invSG));
        const double uhi = std::min(uLast, std::floor((hi - unitOrigin) * invSG));
        if (!(ulo <= uhi)) continue;
        const int ua = static_cast<int>(ulo), ub = static_cast<int>(uhi);
        rowLo[py - ty0] = std::min(rowLo[py - ty0], ua * gpx);
        rowHi[py - ty0] = std::max(rowHi[py - ty0], ub * gpx + gpx - 1);
        rasterRow<S>(t, low, tx0, ty0, py, ua, ub, K1, K2, laneE, laneX, laneY);
      }
    }

    // Pass 2: shade each pixel once per distinct (front, behind) pair among
    // its samples, at the pixel centre; average over the samples. Per row:
    // first list the shading requests (no texture access, so the branches
    // are cheap), then fetch them in one loop (independent loads overlap),
    // then composite and store.
    const int ns = s * s;
    const int spp = S == 1 ? 1 : (S == 2 ? 4 : lay.slotsPerPixel);
    const float invNs = 1.0f / static_cast<float>(ns);
    struct Request {
      int32_t x;  // tile column
      int32_t front, behind;
      float weight;  // share of the pixel's samples
    };
    constexpr int kMaxRequests = S == 1 ? 32 : (S == 2 ? 32 * 4 : 32 * 64);
    Request req[kMaxRequests];
    F4 acc[32];
    bool covered[32];
    uint64_t did[64];
    int cnt[64];
    for (int y = ty0; y <= ty1; ++y) {
      uint8_t* orow = out.ptr<uint8_t>(y);
      const uint8_t* bgrow = useBgImage ? opt.backgroundImage.ptr<uint8_t>(y) : nullptr;
      const double cy = (y + 0.5) * s;
      const size_t rowSlot = static_cast<size_t>(y - ty0) * lay.tw * spp;
      const int wLo = rowLo[y - ty0], wHi = rowHi[y - ty0];  // written columns (may pass tx1 at 1x1)
      if (wLo > wHi) {
        background(y, tx0, tx1);
        continue;
      }
      const int nx = std::min(wHi, tx1 - tx0) + 1;  // columns wLo..nx-1 are looked at
      if (wLo > 0) background(y, tx0, tx0 + wLo - 1);
      if (nx <= tx1 - tx0) background(y, tx0 + nx, tx1);
      int nr = 0;
      for (int i = wLo; i < nx; ++i) {
        const size_t at = rowSlot + static_cast<size_t>(i) * spp;
        const int64_t* s1 = K1 + at;
        const int64_t* s2 = K2 + at;
        const uint32_t f0 = static_cast<uint32_t>(s1[0]), b0 = static_cast<uint32_t>(s2[0]);
        bool uniform = true;
        if (S == 2) {
          I64x4 a, b;
          load4(a, s1);
          load4(b, s2);
          const I64x4 d = ((a ^ a[0]) | (b ^ b[0])) << 32;  // the triangle halves differ
          uniform = (d[0] | d[1] | d[2] | d[3]) == 0;
        } else {
          for (int k = 1; k < ns; ++k)
            uniform &= (static_cast<uint32_t>(s1[k]) == f0) & (static_cast<uint32_t>(s2[k]) == b0);
        }
        acc[i] = zero4();
        const int nr0 = nr;
        if (uniform) {
          if (f0 != 0) req[nr++] = {i, keyTriangle(f0), keyTriangle(b0), 1.0f};  // 0 + 1 c = c exactly
        } else if (S == 2) {
          // The distinct (front, behind) pairs in order of first appearance, with their counts.
          uint64_t c[4];
          for (int k = 0; k < 4; ++k)
            c[k] = (static_cast<uint64_t>(static_cast<uint32_t>(s1[k])) << 32) | static_cast<uint32_t>(s2[k]);
          const bool e01 = c[0] == c[1], e02 = c[0] == c[2], e03 = c[0] == c[3];
          const bool e12 = c[1] == c[2], e13 = c[1] == c[3], e23 = c[2] == c[3];
          const bool first[4] = {true, !e01, !e02 && !e12, !e03 && !e13 && !e23};
          const int n[4] = {1 + e01 + e02 + e03, 1 + e12 + e13, 1 + e23, 1};
          for (int k = 0; k < 4; ++k) {
            if (!first[k] || (c[k] >> 32) == 0) continue;  // a repeat, or uncovered
            req[nr++] = {i, keyTriangle(c[k] >> 32), keyTriangle(c[k]), static_cast<float>(n[k]) * invNs};
          }
        } else {
          int nd = 0;
          for (int k = 0; k < ns; ++k) {
            const uint32_t f = static_cast<uint32_t>(s1[k]);
            if (f == 0) continue;
            const uint64_t key = (static_cast<uint64_t>(f) << 32) | static_cast<uint32_t>(s2[k]);
            int m = 0;
            while (m < nd && did[m] != key) ++m;
            if (m == nd) {
              did[m] = key;
              cnt[m] = 0;
              ++nd;
            }
            ++cnt[m];
          }
          for (int m = 0; m < nd; ++m)
            req[nr++] = {i, keyTriangle(did[m] >> 32), keyTriangle(did[m]), static_cast<float>(cnt[m]) * invNs};
        }
        covered[i] = nr > nr0;
      }
      {
        const size_t a = rowSlot + static_cast<size_t>(wLo) * spp, n = static_cast<size_t>(wHi - wLo + 1) * spp;
        std::fill_n(K1 + a, n, kEmpty);
        std::fill_n(K2 + a, n, kEmpty);
      }
      for (int r = 0; r < nr; ++r) {
        const Request& q = req[r];
        const F4 c = shade(q.front, q.behind, (tx0 + q.x + 0.5) * s, cy);
        acc[q.x] = acc[q.x] + splat(q.weight) * c;
      }
      for (int i = wLo; i < nx; ++i) {
        const int x = tx0 + i;
        if (covered[i] || bgrow)
          finish(acc[i], bgrow ? bgrow + x * bgch : nullptr, orow + 4 * x);
        else
          std::memcpy(orow + 4 * x, emptyPx, 4);
      }
    }
  }
};

template <int S>
void runTile(const TileJob& job, int tile, int64_t* keys) {
  job.run<S>(tile, keys);
}

#if defined(__GNUC__) && defined(__x86_64__)
// The same code compiled for AVX2 (wider vectors; no FMA, so the arithmetic
// and hence the pixels are identical), chosen at run time.
#define SKETCHANIM_RENDER_AVX2 1
template <int S>
__attribute__((target("avx2"), flatten)) void runTileAvx2(const TileJob& job, int tile, int64_t* keys) {
  job.run<S>(tile, keys);
}
bool haveAvx2() {
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
}
#if !defined(__clang__)
// And for AVX-512 (on 256-bit vectors: 64-bit integer min/max, mask
// registers; fewer instructions per sample). GCC's avx512f implies FMA, so
// contraction is switched off here: the pixels stay identical.
#define SKETCHANIM_RENDER_AVX512 1
template <int S>
__attribute__((target("avx512f,avx512vl,avx512dq,avx512bw"), optimize("fp-contract=off"), flatten)) void runTileAvx512(
    const TileJob& job, int tile, int64_t* keys) {
  job.run<S>(tile, keys);
}
bool haveAvx512() {
  static const bool yes = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
                          __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw");
  return yes;
}
#endif
#endif

std::atomic<bool> gAvx2Allowed{true};
std::atomic<bool> gAvx512Allowed{true};

template <int S>
void runTileBest(const TileJob& job, int tile, int64_t* keys) {
#ifdef SKETCHANIM_RENDER_AVX512
  if (haveAvx512() && gAvx512Allowed.load(std::memory_order_relaxed) && gAvx2Allowed.load(std::memory_order_relaxed))
    return runTileAvx512<S>(job, tile, keys);
#endif
#ifdef SKETCHANIM_RENDER_AVX2
  if (haveAvx2() && gAvx2Allowed.load(std::memory_order_relaxed)) return runTileAvx2<S>(job, tile, keys);
#endif
  runTile<S>(job, tile, keys);
}

}  // namespace

bool detail::setRenderAvx2Allowed(bool allowed) { return gAvx2Allowed.exchange(allowed); }
bool detail::setRenderAvx512Allowed(bool allowed) { return gAvx512Allowed.exchange(allowed); }

cv::Mat MeshRenderer::render(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV,
                             const Eigen::VectorXd& z, const RenderTexture& texture, const RenderOptions& opt) {
  checkCommon(V, F, opt);
  if (UV.rows() != V.rows()) throw std::invalid_argument("renderMesh: UV and V row counts differ");
  if (z.size() != 0 && z.size() != V.rows()) throw std::invalid_argument("renderMesh: z and V sizes differ");
  const size_t texels = static_cast<size_t>(std::max(texture.width, 0)) * static_cast<size_t>(std::max(texture.height, 0));
  if (texture.width <= 0 || texture.height <= 0 || texture.bgraPremultiplied.size() != texels * 4 ||
      texture.alpha.size() != texels ||
      texture.transparentCount.size() != (static_cast<size_t>(texture.width) + 1) * (texture.height + 1))
    throw std::invalid_argument("renderMesh: texture is empty or malformed");
  const bool useBgImage = !opt.transparent && !opt.backgroundImage.empty();
  if (useBgImage && (opt.backgroundImage.cols != opt.width || opt.backgroundImage.rows != opt.height ||
                     (opt.backgroundImage.type() != CV_8UC3 && opt.backgroundImage.type() != CV_8UC4)))
    throw std::invalid_argument("renderMesh: background image must be width x height, CV_8UC3 or CV_8UC4");

  const int s = opt.samples;
  const int64_t ws = static_cast<int64_t>(opt.width) * s;
  if (alphaMode(opt.alphaCutoff) == AlphaMode::Table) {
    const bool cached = texture.id != 0 && faceClassTexture_ == texture.id && faceClassF_.rows() == F.rows() &&
                        faceClassUV_.rows() == UV.rows() && faceClassF_ == F && faceClassUV_ == UV;
    if (!cached) {
      faceClasses(F, UV, texture, faceClass_);
      faceClassTexture_ = texture.id;
      faceClassF_ = F;
      faceClassUV_ = UV;
    }
  }
  setupTriangles(V, F, &UV, &texture, faceClass_.data(), z, opt, tris_);
  const std::vector<Tri>& tris = tris_;

  // Tiles of tw x th pixels (both depth layers of a tile fit in the L1
  // cache); triangles binned by the tiles their pixel boxes touch.
  const TileLayout lay(s);
  const int tilesX = (opt.width + lay.tw - 1) / lay.tw, tilesY = (opt.height + lay.th - 1) / lay.th;
  const int nTiles = tilesX * tilesY;
  tileStart_.assign(static_cast<size_t>(nTiles) + 1, 0);
  const int shx = lay.twShift, shy = lay.thShift;
  for (const Tri& t : tris)
    for (int ty = t.py0 >> shy; ty <= t.py1 >> shy; ++ty)
      for (int tx = t.px0 >> shx; tx <= t.px1 >> shx; ++tx) ++tileStart_[ty * tilesX + tx + 1];
  for (int b = 0; b < nTiles; ++b) tileStart_[b + 1] += tileStart_[b];
  tileTris_.resize(static_cast<size_t>(tileStart_[nTiles]));
  {
    std::vector<int32_t> fill(tileStart_.begin(), tileStart_.end() - 1);
    for (size_t ti = 0; ti < tris.size(); ++ti) {
      const Tri& t = tris[ti];
      for (int ty = t.py0 >> shy; ty <= t.py1 >> shy; ++ty)
        for (int tx = t.px0 >> shx; tx <= t.px1 >> shx; ++tx) tileTris_[fill[ty * tilesX + tx]++] = static_cast<int32_t>(ti);
    }
  }

  const int nThreads = opt.threads == 2 && nTiles >= 2 ? 2 : 1;
  for (int k = 0; k < nThreads; ++k)
    if (keys_[k].size() < 2 * lay.slots) keys_[k].resize(2 * lay.slots, kEmpty);  // kept all kEmpty between tiles

  cv::Mat out(opt.height, opt.width, CV_8UC4);
  const cv::Scalar& bgc = opt.backgroundColor;
  const double ka = bgc[3] / 255.0 * 257.0;
  // Mip level: the view's shrink factor r = 1 / sqrt|det|, level floor(log2 r) when r >= 2.
  TexLevel level{texture.bgraPremultiplied.data(), texture.width, texture.height, 1.0};
  {
    const double det = std::abs(opt.view(0, 0) * opt.view(1, 1) - opt.view(0, 1) * opt.view(1, 0));
    const double r = det > 0 ? 1.0 / std::sqrt(det) : 1.0;
    int L = r >= 2 ? static_cast<int>(std::floor(std::log2(r))) : 0;
    L = std::min<int>(L, static_cast<int>(texture.levels.size()));
    if (L > 0) {
      const RenderTexture::Level& tl = texture.levels[static_cast<size_t>(L - 1)];
      if (tl.width <= 0 || tl.height <= 0 ||
          tl.bgraPremultiplied.size() != static_cast<size_t>(tl.width) * static_cast<size_t>(tl.height) * 4)
        throw std::invalid_argument("renderMesh: texture mip level is malformed");
      level = TexLevel{tl.bgraPremultiplied.data(), tl.width, tl.height, std::ldexp(1.0, -L)};
    }
  }
  TileJob job{tris,
              texture,
              level,
              opt,
              lay,
              out,
              tileStart_.data(),
              tileTris_.data(),
              tilesX,
              ws,
              useBgImage,
              useBgImage ? opt.backgroundImage.channels() : 0,
              make4(static_cast<float>(bgc[0] * ka), static_cast<float>(bgc[1] * ka), static_cast<float>(bgc[2] * ka),
                    static_cast<float>(bgc[3] * 257.0)),
              {0, 0, 0, 0},
              static_cast<int>(std::floor(std::clamp(opt.alphaCutoff, -1.0, 255.0))),
              nullptr,
              texture.width - 1.0,
              texture.height - 1.0};
  job.finish(zero4(), nullptr, job.emptyPx);  // the plain background pixel
  if (job.thr == 0 && texture.transparentBits.size() == (texels + 63) / 64) job.transparentBits = texture.transparentBits.data();

  auto runTiles = [&](int first, int step, int64_t* keys) {
    for (int b = first; b < nTiles; b += step) {
      switch (s) {
        case 1: runTileBest<1>(job, b, keys); break;
        case 2: runTileBest<2>(job, b, keys); break;
        default: runTileBest<0>(job, b, keys); break;
      }
    }
  };
  if (nThreads == 2) {
    std::thread worker([&] { runTiles(1, 2, keys_[1].data()); });
    runTiles(0, 2, keys_[0].data());
    worker.join();
  } else {
    runTiles(0, 1, keys_[0].data());
  }
  return out;
}

cv::Mat renderMesh(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV,
                   const Eigen::VectorXd& z, const RenderTexture& texture, const RenderOptions& options) {
  MeshRenderer renderer;
  return renderer.render(V, F, UV, z, texture, options);
}

cv::Mat renderMesh(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV,
                   const Eigen::VectorXd& z, const cv::Mat& textureBgra, const RenderOptions& options) {
  return renderMesh(V, F, UV, z, prepareTexture(textureBgra), options);
}

cv::Mat coverageCount(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const RenderOptions& opt) {
  checkCommon(V, F, opt);
  const int s = opt.samples;
  const int ws = opt.width * s, hs = opt.height * s;
  std::vector<Tri> tris;
  setupTriangles(V, F, nullptr, nullptr, nullptr, Eigen::VectorXd(), opt, tris);
  cv::Mat count(hs, ws, CV_32S, cv::Scalar(0));
  for (const Tri& t : tris)
    forEachSpan(t, t.j0, t.j1, ws, [&](int64_t j, int64_t lo, int64_t hi) {
      int32_t* row = count.ptr<int32_t>(static_cast<int>(j));
      for (int64_t i = lo; i <= hi; ++i) ++row[i];
    });
  return count;
}

}  // namespace sketchanim
