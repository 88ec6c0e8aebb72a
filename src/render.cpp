#include "sketchanim/render.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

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

struct Edge {
  int64_t ax, ay, dx, dy, bias;
};

struct RenderTriangle {
  Edge e[3];
  int64_t j0, j1;  // sample rows with covered centres (clamped to the image), j0 <= j1
  int64_t i0, i1;  // sample columns (conservative, clamped to the image)
  double ua, ub, uc, va, vb, vc, za, zb, zc;  // affine attributes in sample coordinates
  bool alphaTest;  // some sample may land on a discarded texel
};

}  // namespace detail

using detail::Edge;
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
constexpr int64_t kBandSamples = 32768;  // target samples per band (two 8-byte keys each: 512 KB)

int64_t floorDiv(int64_t a, int64_t b) {  // b > 0
  int64_t q = a / b;
  if ((a % b != 0) && (a < 0)) --q;
  return q;
}
int64_t ceilDiv(int64_t a, int64_t b) { return -floorDiv(-a, b); }  // b > 0

/// f(p) = a*x + b*y + c through (p_i, f_i).
void affine(const double px[3], const double py[3], const double f[3], double area2, double& a, double& b,
            double& c) {
  const double d1x = px[1] - px[0], d1y = py[1] - py[0], d2x = px[2] - px[0], d2y = py[2] - py[0];
  const double df1 = f[1] - f[0], df2 = f[2] - f[0];
  a = (df1 * d2y - df2 * d1y) / area2;
  b = (-df1 * d2x + df2 * d1x) / area2;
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

inline F4 fetch(const TexLevel& tex, double u, double v) {
  const int w = tex.width, h = tex.height;
  double x = u * tex.scale - 0.5, y = v * tex.scale - 0.5;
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
/// discarded texels are left out. Appends to tris (cleared first).
void setupTriangles(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d* uvPtr,
                    const RenderTexture* tex, const uint8_t* faceClass, const Eigen::VectorXd& z,
                    const RenderOptions& opt, std::vector<Tri>& tris) {
  const int s = opt.samples;
  const int64_t ws = static_cast<int64_t>(opt.width) * s, hs = static_cast<int64_t>(opt.height) * s;
  tris.clear();
  tris.reserve(static_cast<size_t>(F.rows()));
  const AlphaMode amode = tex ? alphaMode(opt.alphaCutoff) : AlphaMode::None;
  if (amode == AlphaMode::All) return;
  const Eigen::Matrix<double, 2, 3>& M = opt.view;
  for (int f = 0; f < F.rows(); ++f) {
    int64_t X[3], Y[3];
    int vi[3] = {F(f, 0), F(f, 1), F(f, 2)};
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const double x = V(vi[k], 0), y = V(vi[k], 1);
      const double sx = (M(0, 0) * x + M(0, 1) * y + M(0, 2)) * s;
      const double sy = (M(1, 0) * x + M(1, 1) * y + M(1, 2)) * s;
      if (!(std::abs(sx) <= kMaxCoord && std::abs(sy) <= kMaxCoord)) {
        ok = false;
        break;
      }
      X[k] = std::llround(sx * kSub);
      Y[k] = std::llround(sy * kSub);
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
    Tri t;
    const int64_t minY = std::min({Y[0], Y[1], Y[2]}), maxY = std::max({Y[0], Y[1], Y[2]});
    const int64_t minX = std::min({X[0], X[1], X[2]}), maxX = std::max({X[0], X[1], X[2]});
    t.j0 = std::max<int64_t>(ceilDiv(minY - kSub / 2, kSub), 0);
    t.j1 = std::min<int64_t>(floorDiv(maxY - kSub / 2, kSub), hs - 1);
    t.i0 = std::max<int64_t>(ceilDiv(minX - kSub / 2, kSub), 0);
    t.i1 = std::min<int64_t>(floorDiv(maxX - kSub / 2, kSub), ws - 1);
    if (t.j0 > t.j1 || t.i0 > t.i1) continue;  // no sample centre in reach
    for (int k = 0; k < 3; ++k) {
      const int n = (k + 1) % 3;
      Edge& e = t.e[k];
      e.ax = X[k];
      e.ay = Y[k];
      e.dx = X[n] - X[k];
      e.dy = Y[n] - Y[k];
      const bool owns = e.dy < 0 || (e.dy == 0 && e.dx > 0);  // top-left rule for this orientation
      e.bias = owns ? 0 : 1;
    }
    t.alphaTest = amode == AlphaMode::PerSample;
    if (amode == AlphaMode::Table) {
      if (faceClass[f] == 2) continue;  // every sample would be discarded
      t.alphaTest = faceClass[f] == 1;
    }
    const double px[3] = {X[0] / double(kSub), X[1] / double(kSub), X[2] / double(kSub)};
    const double py[3] = {Y[0] / double(kSub), Y[1] / double(kSub), Y[2] / double(kSub)};
    const double a2 = static_cast<double>(area2) / double(kSub * kSub);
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
    tris.push_back(t);
  }
}

/// Calls span(j, lo, hi) for every sample row j in [ja, jb] (inside the
/// triangle's rows) where the triangle covers sample centres lo..hi
/// (inclusive), 0 <= lo <= hi < ws. Exact: per edge the first/last covered
/// column is floor(N / d), stepped from row to row as quotient and remainder.
template <class Span>
void forEachSpan(const Tri& t, int64_t ja, int64_t jb, int64_t ws, Span&& span) {
  if (ja > jb) return;
  // kind: +1 left bound (lo), -1 right bound (hi), 0 horizontal (row in or out).
  int kind[3];
  int64_t q[3], r[3], d[3], dq[3], dr[3];
  for (int k = 0; k < 3; ++k) {
    const Edge& e = t.e[k];
    // f(i, j) = C(j) + A i over sample centres; covered iff f >= bias.
    const int64_t A = -e.dy * kSub;
    const int64_t C = e.dx * (ja * kSub + kSub / 2 - e.ay) - e.dy * (kSub / 2 - e.ax);
    int64_t N, D;
    if (A > 0) {  // i >= ceil((bias - C) / A)
      kind[k] = 1;
      N = e.bias - C + A - 1;
      d[k] = A;
      D = -e.dx * kSub;
    } else if (A < 0) {  // i <= floor((C - bias) / -A)
      kind[k] = -1;
      N = C - e.bias;
      d[k] = -A;
      D = e.dx * kSub;
    } else {  // whole row iff C >= bias; q holds C - bias, stepped by dq
      kind[k] = 0;
      q[k] = C - e.bias;
      dq[k] = e.dx * kSub;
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

inline int64_t depthKey(float z) {
  z += 0.0f;  // -0 -> +0 (equal depths compare equal)
  int32_t i;
  std::memcpy(&i, &z, 4);
  i ^= (i >> 31) & 0x7fffffff;
  return static_cast<int64_t>(static_cast<uint64_t>(static_cast<uint32_t>(i)) << 32);
}

inline int32_t keyTriangle(uint64_t key) { return static_cast<int32_t>(~static_cast<uint32_t>(key)); }

/// Inserts key(z0 + i dz) | low into samples 0..n-1, keeping per sample the
/// two largest keys (k1 >= k2). Branch-free, so the compiler vectorises it.
inline void insertSpan(int64_t* __restrict k1, int64_t* __restrict k2, int n, double z0, double dz, int64_t low) {
  for (int i = 0; i < n; ++i) {
    const int64_t key = depthKey(static_cast<float>(z0 + dz * i)) | low;
    const int64_t a = k1[i], b = k2[i];
    k2[i] = std::max(b, std::min(key, a));
    k1[i] = std::max(a, key);
  }
}
inline void insertSpanConst(int64_t* __restrict k1, int64_t* __restrict k2, int n, int64_t key) {
  for (int i = 0; i < n; ++i) {
    const int64_t a = k1[i], b = k2[i];
    k2[i] = std::max(b, std::min(key, a));
    k1[i] = std::max(a, key);
  }
}

/// Everything a band needs; run<S>() rasterises and shades one band.
struct BandJob {
  const std::vector<Tri>& tris;
  const RenderTexture& tex;
  TexLevel level;  // where colours are looked up
  const RenderOptions& opt;
  cv::Mat& out;
  const int32_t* bandStart;
  const int32_t* bandTris;
  int bandRows;         // pixel rows per band
  int64_t ws;           // sample columns
  size_t layerSamples;  // samples per depth layer in the band buffer
  bool useBgImage;
  int bgch;
  F4 bgColor;  // premultiplied, 0..65535 scale
  uint8_t emptyPx[4];
  int thr;  // discard alpha <= thr (alphaTest triangles)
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
    } else {
      for (int x = x0; x <= x1; ++x) std::memcpy(orow + 4 * x, emptyPx, 4);
    }
  }

  /// S = samples per axis when fixed at compile time, else 0.
  template <int S>
  void run(int b, int64_t* keys) const {
    const int s = S > 0 ? S : opt.samples;
    const int y0 = b * bandRows, y1 = std::min(opt.height, y0 + bandRows);                // pixel rows [y0, y1)
    const int64_t r0 = static_cast<int64_t>(y0) * s, r1 = static_cast<int64_t>(y1) * s;  // sample rows
    const int32_t* list = bandTris + bandStart[b];
    const int nList = bandStart[b + 1] - bandStart[b];
    if (nList == 0) {
      for (int y = y0; y < y1; ++y) background(y, 0, opt.width - 1);
      return;
    }
    int64_t* K1 = keys;                 // front layer, row-major band samples
    int64_t* K2 = keys + layerSamples;  // the layer behind
    // Pixel columns the band's triangles can reach; only those are cleared and shaded.
    int64_t c0 = ws, c1 = -1;
    for (int n = 0; n < nList; ++n) {
      c0 = std::min(c0, tris[list[n]].i0);
      c1 = std::max(c1, tris[list[n]].i1);
    }
    const int px0 = static_cast<int>(c0 / s), px1 = static_cast<int>(c1 / s);
    const size_t clearFrom = static_cast<size_t>(px0) * s, clearCount = static_cast<size_t>(px1 - px0 + 1) * s;
    for (int64_t j = r0; j < r1; ++j) {
      const size_t at = static_cast<size_t>(j - r0) * ws + clearFrom;
      std::fill_n(K1 + at, clearCount, kEmpty);
      std::fill_n(K2 + at, clearCount, kEmpty);
    }

    // Pass 1: coverage, transparency discard and the two depth layers.
    const uint8_t* alphaPlane = tex.alpha.data();
    const int tw = tex.width;
    for (int n = 0; n < nList; ++n) {
      const int32_t ti = list[n];
      const Tri& t = tris[ti];
      const int64_t low = static_cast<int64_t>(static_cast<uint32_t>(~static_cast<uint32_t>(ti)));
      forEachSpan(t, std::max(t.j0, r0), std::min(t.j1, r1 - 1), ws, [&](int64_t j, int64_t lo, int64_t hi) {
        const size_t at = static_cast<size_t>(j - r0) * ws + static_cast<size_t>(lo);
        int64_t* k1 = K1 + at;
        int64_t* k2 = K2 + at;
        const int len = static_cast<int>(hi - lo + 1);
        const double yc = static_cast<double>(j) + 0.5, x0 = static_cast<double>(lo) + 0.5;
        const double zv = t.za * x0 + t.zb * yc + t.zc;
        if (!t.alphaTest) {
          if (t.za == 0)
            insertSpanConst(k1, k2, len, depthKey(static_cast<float>(zv)) | low);
          else
            insertSpan(k1, k2, len, zv, t.za, low);
          return;
        }
        const double u0 = t.ua * x0 + t.ub * yc + t.uc, v0 = t.va * x0 + t.vb * yc + t.vc;
        for (int i = 0; i < len; ++i) {
          // The nearest texel's alpha: transparent texels hide nothing.
          const int tx = nearestTexel(u0 + t.ua * i, tw1), ty = nearestTexel(v0 + t.va * i, th1);
          if (alphaPlane[static_cast<size_t>(ty) * tw + tx] <= thr) continue;
          const int64_t key = depthKey(static_cast<float>(zv + t.za * i)) | low;
          const int64_t a = k1[i], bb = k2[i];
          k2[i] = std::max(bb, std::min(key, a));
          k1[i] = std::max(a, key);
        }
      });
    }

    // Pass 2: shade each pixel once per distinct (front, behind) pair among
    // its samples, at the pixel centre; average over the samples.
    const int ns = s * s;
    uint64_t did[64];
    int cnt[64];
    const float invNs = 1.0f / static_cast<float>(ns);
    for (int y = y0; y < y1; ++y) {
      uint8_t* orow = out.ptr<uint8_t>(y);
      const uint8_t* bgrow = useBgImage ? opt.backgroundImage.ptr<uint8_t>(y) : nullptr;
      if (px0 > 0) background(y, 0, px0 - 1);
      if (px1 < opt.width - 1) background(y, px1 + 1, opt.width - 1);
      const size_t rowAt = static_cast<size_t>(static_cast<int64_t>(y) * s - r0) * ws;
      const int64_t* s1 = K1 + rowAt;
      const int64_t* s2 = K2 + rowAt;
      const double cy = (y + 0.5) * s;
      for (int x = px0; x <= px1; ++x) {
        const size_t at = static_cast<size_t>(x) * s;
        const uint32_t f0 = static_cast<uint32_t>(s1[at]), b0 = static_cast<uint32_t>(s2[at]);
        bool uniform = true;
        for (int bb = 0; bb < s; ++bb)
          for (int a = 0; a < s; ++a) {
            const size_t k = at + static_cast<size_t>(bb) * ws + a;
            uniform &= (static_cast<uint32_t>(s1[k]) == f0) & (static_cast<uint32_t>(s2[k]) == b0);
          }
        const double cx = (x + 0.5) * s;
        F4 acc = zero4();
        if (uniform) {
          if (f0 != 0) acc = shade(keyTriangle(f0), keyTriangle(b0), cx, cy);
        } else {
          int nd = 0;
          for (int bb = 0; bb < s; ++bb)
            for (int a = 0; a < s; ++a) {
              const size_t k = at + static_cast<size_t>(bb) * ws + a;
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
          for (int m = 0; m < nd; ++m) {
            const F4 c = shade(keyTriangle(did[m] >> 32), keyTriangle(did[m]), cx, cy);
            acc = acc + splat(static_cast<float>(cnt[m]) * invNs) * c;
          }
        }
        finish(acc, bgrow ? bgrow + x * bgch : nullptr, orow + 4 * x);
      }
    }
  }
};

template <int S>
void runBand(const BandJob& job, int b, int64_t* keys) {
  job.run<S>(b, keys);
}

#if defined(__GNUC__) && defined(__x86_64__)
// The same code compiled for AVX2 (wider vectors in insertSpan; no FMA, so
// the arithmetic and hence the pixels are identical), chosen at run time.
#define SKETCHANIM_RENDER_AVX2 1
template <int S>
__attribute__((target("avx2"), flatten)) void runBandAvx2(const BandJob& job, int b, int64_t* keys) {
  job.run<S>(b, keys);
}
bool haveAvx2() {
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
}
#endif

template <int S>
void runBandBest(const BandJob& job, int b, int64_t* keys) {
#ifdef SKETCHANIM_RENDER_AVX2
  if (haveAvx2()) return runBandAvx2<S>(job, b, keys);
#endif
  runBand<S>(job, b, keys);
}

}  // namespace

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

  // Bands of whole pixel rows, ~kBandSamples samples each; triangles binned
  // by the bands their sample rows touch (in triangle order).
  const int bandRows = static_cast<int>(std::clamp<int64_t>(kBandSamples / (ws * s), 1, opt.height));  // pixel rows
  const int64_t bandSampleRows = static_cast<int64_t>(bandRows) * s;
  const int nBands = (opt.height + bandRows - 1) / bandRows;
  bandStart_.assign(static_cast<size_t>(nBands) + 1, 0);
  for (const Tri& t : tris)
    for (int64_t b = t.j0 / bandSampleRows; b <= t.j1 / bandSampleRows; ++b) ++bandStart_[b + 1];
  for (int b = 0; b < nBands; ++b) bandStart_[b + 1] += bandStart_[b];
  bandTris_.resize(static_cast<size_t>(bandStart_[nBands]));
  {
    std::vector<int32_t> fill(bandStart_.begin(), bandStart_.end() - 1);
    for (size_t ti = 0; ti < tris.size(); ++ti)
      for (int64_t b = tris[ti].j0 / bandSampleRows; b <= tris[ti].j1 / bandSampleRows; ++b)
        bandTris_[fill[b]++] = static_cast<int32_t>(ti);
  }

  const int nThreads = opt.threads == 2 && nBands >= 2 ? 2 : 1;
  const size_t layerSamples = static_cast<size_t>(ws * bandSampleRows);
  for (int k = 0; k < nThreads; ++k)
    if (keys_[k].size() < 2 * layerSamples) keys_[k].resize(2 * layerSamples);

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
  BandJob job{tris,
              texture,
              level,
              opt,
              out,
              bandStart_.data(),
              bandTris_.data(),
              bandRows,
              ws,
              layerSamples,
              useBgImage,
              useBgImage ? opt.backgroundImage.channels() : 0,
              make4(static_cast<float>(bgc[0] * ka), static_cast<float>(bgc[1] * ka), static_cast<float>(bgc[2] * ka),
                    static_cast<float>(bgc[3] * 257.0)),
              {0, 0, 0, 0},
              static_cast<int>(std::floor(std::clamp(opt.alphaCutoff, -1.0, 255.0))),
              texture.width - 1.0,
              texture.height - 1.0};
  job.finish(zero4(), nullptr, job.emptyPx);  // the plain background pixel

  auto runBands = [&](int first, int step, int64_t* keys) {
    for (int b = first; b < nBands; b += step) {
      switch (s) {
        case 1: runBandBest<1>(job, b, keys); break;
        case 2: runBandBest<2>(job, b, keys); break;
        case 3: runBandBest<3>(job, b, keys); break;
        case 4: runBandBest<4>(job, b, keys); break;
        default: runBandBest<0>(job, b, keys); break;
      }
    }
  };
  if (nThreads == 2) {
    std::thread worker([&] { runBands(1, 2, keys_[1].data()); });
    runBands(0, 2, keys_[0].data());
    worker.join();
  } else {
    runBands(0, 1, keys_[0].data());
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
