#include "sketchanim/render.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

namespace sketchanim {

RenderTexture prepareTexture(const cv::Mat& bgra) {
  if (bgra.empty()) throw std::invalid_argument("prepareTexture: empty texture");
  if (bgra.type() != CV_8UC4 && bgra.type() != CV_8UC3)
    throw std::invalid_argument("prepareTexture: texture must be CV_8UC4 or CV_8UC3");
  RenderTexture t;
  t.width = bgra.cols;
  t.height = bgra.rows;
  t.bgraPremultiplied.resize(static_cast<size_t>(t.width) * t.height * 4);
  float* out = t.bgraPremultiplied.data();
  const int ch = bgra.channels();
  for (int y = 0; y < bgra.rows; ++y) {
    const uint8_t* row = bgra.ptr<uint8_t>(y);
    for (int x = 0; x < bgra.cols; ++x, out += 4) {
      const uint8_t* p = row + x * ch;
      const float a = ch == 4 ? p[3] : 255.0f;
      const float k = a / 255.0f;
      out[0] = p[0] * k;
      out[1] = p[1] * k;
      out[2] = p[2] * k;
      out[3] = a;
    }
  }
  return t;
}

namespace {

constexpr int64_t kSub = 256;      // fixed-point steps per coverage sample
constexpr double kMaxCoord = 1 << 20;  // |sample coordinate| limit (keeps int64 products exact)

int64_t floorDiv(int64_t a, int64_t b) {  // b > 0
  int64_t q = a / b;
  if ((a % b != 0) && (a < 0)) --q;
  return q;
}
int64_t ceilDiv(int64_t a, int64_t b) { return -floorDiv(-a, b); }  // b > 0

struct Edge {
  int64_t ax, ay, dx, dy, bias;
};

struct Tri {
  Edge e[3];
  int64_t minY, maxY;
  double ua, ub, uc, va, vb, vc, za, zb, zc;  // affine attributes in sample coordinates
};

/// f(p) = a*x + b*y + c through (p_i, f_i).
void affine(const double px[3], const double py[3], const double f[3], double area2, double& a, double& b,
            double& c) {
  const double d1x = px[1] - px[0], d1y = py[1] - py[0], d2x = px[2] - px[0], d2y = py[2] - py[0];
  const double df1 = f[1] - f[0], df2 = f[2] - f[0];
  a = (df1 * d2y - df2 * d1y) / area2;
  b = (-df1 * d2x + df2 * d1x) / area2;
  c = f[0] - a * px[0] - b * py[0];
}


inline void fetch(const RenderTexture& tex, double u, double v, float out[4]) {
  const double x = u - 0.5, y = v - 0.5;
  const double fx0 = std::floor(x), fy0 = std::floor(y);
  const float fx = static_cast<float>(x - fx0), fy = static_cast<float>(y - fy0);
  const int w = tex.width, h = tex.height;
  auto clampi = [](double q, int n) { return q < 0 ? 0 : (q > n - 1 ? n - 1 : static_cast<int>(q)); };
  const int x0 = clampi(fx0, w), x1 = clampi(fx0 + 1, w), y0 = clampi(fy0, h), y1 = clampi(fy0 + 1, h);
  const float* d = tex.bgraPremultiplied.data();
  const float* p00 = d + (static_cast<size_t>(y0) * w + x0) * 4;
  const float* p01 = d + (static_cast<size_t>(y0) * w + x1) * 4;
  const float* p10 = d + (static_cast<size_t>(y1) * w + x0) * 4;
  const float* p11 = d + (static_cast<size_t>(y1) * w + x1) * 4;
  const float w00 = (1 - fx) * (1 - fy), w01 = fx * (1 - fy), w10 = (1 - fx) * fy, w11 = fx * fy;
  for (int k = 0; k < 4; ++k) out[k] = w00 * p00[k] + w01 * p01[k] + w10 * p10[k] + w11 * p11[k];
}


void checkCommon(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const RenderOptions& opt) {
  if (opt.width <= 0 || opt.height <= 0) throw std::invalid_argument("renderMesh: output size must be positive");
  if (opt.samples < 1 || opt.samples > 8) throw std::invalid_argument("renderMesh: samples must be in 1..8");
  if (opt.threads < 1 || opt.threads > 2) throw std::invalid_argument("renderMesh: threads must be 1 or 2");
  if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= V.rows()))
    throw std::invalid_argument("renderMesh: face index out of range");
}

/// Triangles in sample space, fixed point, positively oriented, with their
/// attribute planes (UV may be null: coverage only).
std::vector<Tri> setupTriangles(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d* uvPtr,
                                const Eigen::VectorXd& z, const RenderOptions& opt) {
  const int s = opt.samples;
  std::vector<Tri> tris;
  tris.reserve(static_cast<size_t>(F.rows()));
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
    t.minY = std::min({Y[0], Y[1], Y[2]});
    t.maxY = std::max({Y[0], Y[1], Y[2]});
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

  return tris;
}

/// Calls span(j, lo, hi) for every sample row j in [row0, row1) where the
/// triangle covers sample centres lo..hi (inclusive), 0 <= lo <= hi < ws.
template <class Span>
void forEachSpan(const Tri& t, int64_t row0, int64_t row1, int64_t ws, Span&& span) {
  int64_t j0 = ceilDiv(t.minY - kSub / 2, kSub), j1 = floorDiv(t.maxY - kSub / 2, kSub);
  j0 = std::max<int64_t>(j0, row0);
  j1 = std::min<int64_t>(j1, row1 - 1);
  for (int64_t j = j0; j <= j1; ++j) {
    const int64_t py = j * kSub + kSub / 2;
    int64_t lo = 0, hi = ws - 1;
    for (const Edge& e : t.e) {
      const int64_t C = e.dx * (py - e.ay) - e.dy * (kSub / 2 - e.ax);
      const int64_t A = -e.dy * kSub;
      if (A > 0) {
        lo = std::max(lo, ceilDiv(e.bias - C, A));
      } else if (A < 0) {
        hi = std::min(hi, floorDiv(C - e.bias, -A));
      } else if (C < e.bias) {
        hi = -1;
      }
    }
    if (lo <= hi) span(j, lo, hi);
  }
}

}  // namespace

cv::Mat MeshRenderer::render(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV,
                             const Eigen::VectorXd& z, const RenderTexture& texture, const RenderOptions& opt) {
  checkCommon(V, F, opt);
  if (UV.rows() != V.rows()) throw std::invalid_argument("renderMesh: UV and V row counts differ");
  if (z.size() != 0 && z.size() != V.rows()) throw std::invalid_argument("renderMesh: z and V sizes differ");
  if (texture.width <= 0 || texture.height <= 0 ||
      texture.bgraPremultiplied.size() != static_cast<size_t>(texture.width) * texture.height * 4)
    throw std::invalid_argument("renderMesh: texture is empty or malformed");
  const bool useBgImage = !opt.transparent && !opt.backgroundImage.empty();
  if (useBgImage && (opt.backgroundImage.cols != opt.width || opt.backgroundImage.rows != opt.height ||
                     (opt.backgroundImage.type() != CV_8UC3 && opt.backgroundImage.type() != CV_8UC4)))
    throw std::invalid_argument("renderMesh: background image must be width x height, CV_8UC3 or CV_8UC4");

  const int s = opt.samples;
  const int ws = opt.width * s, hs = opt.height * s;

  const std::vector<Tri> tris = setupTriangles(V, F, &UV, z, opt);

  // Two depth layers per sample: the front surface and the one right behind
  // it, so a front texel that is partly transparent (a soft stroke edge)
  // blends over the body behind it instead of over the background.
  // Only the samples inside the mesh's bounding box are cleared and read;
  // only id1 needs clearing (the other buffers are read where id1 is set).
  int64_t bx0 = ws, bx1 = -1, by0 = hs, by1 = -1;
  for (const Tri& t : tris) {
    for (const Edge& e : t.e) {
      bx0 = std::min(bx0, floorDiv(e.ax, kSub) - 1);
      bx1 = std::max(bx1, floorDiv(e.ax, kSub) + 1);
    }
    by0 = std::min(by0, floorDiv(t.minY, kSub) - 1);
    by1 = std::max(by1, floorDiv(t.maxY, kSub) + 1);
  }
  bx0 = std::max<int64_t>(bx0, 0);
  by0 = std::max<int64_t>(by0, 0);
  bx1 = std::min<int64_t>(bx1, ws - 1);
  by1 = std::min<int64_t>(by1, hs - 1);
  // In whole pixels, so a pixel is either all inside the cleared box or all outside.
  const int px0 = static_cast<int>(bx0 / s), px1 = static_cast<int>(bx1 / s), py0 = static_cast<int>(by0 / s),
            py1 = static_cast<int>(by1 / s);
  const size_t nsamp = static_cast<size_t>(ws) * hs;
  if (z1_.size() < nsamp) {
    z1_.resize(nsamp);
    z2_.resize(nsamp);
    id1_.resize(nsamp);
    id2_.resize(nsamp);
  }
  float* z1 = z1_.data();
  float* z2 = z2_.data();
  int32_t* id1 = id1_.data();
  int32_t* id2 = id2_.data();
  for (int64_t j = static_cast<int64_t>(py0) * s; px1 >= px0 && j < static_cast<int64_t>(py1 + 1) * s; ++j) {
    const size_t a = static_cast<size_t>(j) * ws + static_cast<size_t>(px0) * s;
    const size_t n = static_cast<size_t>(px1 - px0 + 1) * s;
    std::fill_n(id1 + a, n, -1);
  }
  cv::Mat out(opt.height, opt.width, CV_8UC4);
  const float cutoff = static_cast<float>(opt.alphaCutoff);
  const float* texels = texture.bgraPremultiplied.data();
  const int tw = texture.width, th = texture.height;

  // Background, premultiplied, for the composite.
  const float bgColor[4] = {static_cast<float>(opt.backgroundColor[0]), static_cast<float>(opt.backgroundColor[1]),
                            static_cast<float>(opt.backgroundColor[2]), static_cast<float>(opt.backgroundColor[3])};

  auto band = [&](int pixelRow0, int pixelRow1) {
    const int sr0 = pixelRow0 * s, sr1 = pixelRow1 * s;  // sample rows [sr0, sr1)
    // Pass 1: coverage, alpha discard and depth.
    for (size_t ti = 0; ti < tris.size(); ++ti) {
      const Tri& t = tris[ti];
      forEachSpan(t, sr0, sr1, ws, [&](int64_t j, int64_t lo, int64_t hi) {
        const double yc = static_cast<double>(j) + 0.5, x0 = static_cast<double>(lo) + 0.5;
        double zv = t.za * x0 + t.zb * yc + t.zc;
        double uu = t.ua * x0 + t.ub * yc + t.uc, vv = t.va * x0 + t.vb * yc + t.vc;
        const size_t row = static_cast<size_t>(j) * ws;
        for (int64_t i = lo; i <= hi; ++i, zv += t.za, uu += t.ua, vv += t.va) {
          // The nearest texel's alpha: fully transparent texels hide nothing.
          const int tx = uu < 0 ? 0 : (uu >= tw ? tw - 1 : static_cast<int>(uu));
          const int ty = vv < 0 ? 0 : (vv >= th ? th - 1 : static_cast<int>(vv));
          if (texels[(static_cast<size_t>(ty) * tw + tx) * 4 + 3] <= cutoff) continue;
          const float zf = static_cast<float>(zv);
          const size_t k = row + static_cast<size_t>(i);
          // id1 < 0: empty sample; id2 < 0: nothing behind (z values unset).
          if (id1[k] < 0) {
            z1[k] = zf;
            id1[k] = static_cast<int32_t>(ti);
            id2[k] = -1;
          } else if (zf > z1[k]) {
            z2[k] = z1[k];
            id2[k] = id1[k];
            z1[k] = zf;
            id1[k] = static_cast<int32_t>(ti);
          } else if (id2[k] < 0 || zf > z2[k]) {
            z2[k] = zf;
            id2[k] = static_cast<int32_t>(ti);
          }
        }
      });
    }
    // Pass 2: shade each pixel once per distinct (front, behind) pair among
    // its samples, at the pixel centre; average over the samples.
    const int ns = s * s;
    std::vector<int64_t> did(static_cast<size_t>(ns));
    std::vector<int> cnt(static_cast<size_t>(ns));
    auto shade = [&](int32_t front, int32_t behind, double cx, double cy, float c[4]) {
      const Tri& t = tris[front];
      fetch(texture, t.ua * cx + t.ub * cy + t.uc, t.va * cx + t.vb * cy + t.vc, c);
      if (behind >= 0 && c[3] < 255.0f) {
        const Tri& b = tris[behind];
        float d[4];
        fetch(texture, b.ua * cx + b.ub * cy + b.uc, b.va * cx + b.vb * cy + b.vc, d);
        const float k = 1.0f - c[3] / 255.0f;
        for (int q = 0; q < 4; ++q) c[q] += k * d[q];
      }
    };
    for (int y = pixelRow0; y < pixelRow1; ++y) {
      cv::Vec4b* orow = out.ptr<cv::Vec4b>(y);
      const uint8_t* bgrow = useBgImage ? opt.backgroundImage.ptr<uint8_t>(y) : nullptr;
      const int bgch = useBgImage ? opt.backgroundImage.channels() : 0;
      for (int x = 0; x < opt.width; ++x) {
        float acc[4] = {0, 0, 0, 0};
        const double cx = (x + 0.5) * s, cy = (y + 0.5) * s;
        const bool inBox = x >= px0 && x <= px1 && y >= py0 && y <= py1;
        const size_t k0 = static_cast<size_t>(y * s) * ws + x * s;
        const int32_t f0 = inBox ? id1[k0] : -1, b0 = f0 >= 0 ? id2[k0] : -1;
        bool uniform = true;
        for (int b = 0; inBox && b < s && uniform; ++b) {
          const size_t kr = k0 + static_cast<size_t>(b) * ws;
          for (int a = 0; a < s; ++a)
            if (id1[kr + a] != f0 || (f0 >= 0 && id2[kr + a] != b0)) {
              uniform = false;
              break;
            }
        }
        if (uniform) {
          if (f0 >= 0) shade(f0, b0, cx, cy, acc);
        } else {
          int nd = 0;
          for (int b = 0; b < s; ++b) {
            const size_t kr = k0 + static_cast<size_t>(b) * ws;
            for (int a = 0; a < s; ++a) {
              if (id1[kr + a] < 0) continue;
              const int64_t key = (static_cast<int64_t>(id1[kr + a]) << 32) | static_cast<uint32_t>(id2[kr + a]);
              int k = 0;
              while (k < nd && did[k] != key) ++k;
              if (k == nd) {
                did[k] = key;
                cnt[k] = 0;
                ++nd;
              }
              ++cnt[k];
            }
          }
          for (int k = 0; k < nd; ++k) {
            float c[4];
            shade(static_cast<int32_t>(did[k] >> 32), static_cast<int32_t>(static_cast<uint32_t>(did[k] & 0xffffffff)),
                  cx, cy, c);
            const float w = static_cast<float>(cnt[k]) / static_cast<float>(ns);
            for (int q = 0; q < 4; ++q) acc[q] += w * c[q];
          }
        }
        // Composite (premultiplied) and store straight alpha.
        float o[4];
        if (opt.transparent) {
          for (int q = 0; q < 4; ++q) o[q] = acc[q];
        } else {
          float bg[4];
          if (useBgImage) {
            const uint8_t* p = bgrow + x * bgch;
            bg[3] = bgch == 4 ? p[3] : 255.0f;
            for (int q = 0; q < 3; ++q) bg[q] = p[q];
          } else {
            for (int q = 0; q < 4; ++q) bg[q] = bgColor[q];
          }
          const float k = 1.0f - acc[3] / 255.0f, ka = bg[3] / 255.0f;
          for (int q = 0; q < 3; ++q) o[q] = acc[q] + k * bg[q] * ka;
          o[3] = acc[3] + k * bg[3];
        }
        cv::Vec4b& px = orow[x];
        if (o[3] <= 0.0f) {
          px = cv::Vec4b(0, 0, 0, 0);
        } else {
          const float inv = 255.0f / o[3];
          for (int q = 0; q < 3; ++q) px[q] = cv::saturate_cast<uint8_t>(o[q] * inv);
          px[3] = cv::saturate_cast<uint8_t>(o[3]);
        }
      }
    }
  };

  if (opt.threads == 2 && opt.height >= 2) {
    const int mid = opt.height / 2;
    std::thread worker(band, 0, mid);
    band(mid, opt.height);
    worker.join();
  } else {
    band(0, opt.height);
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

}  // namespace sketchanim

namespace sketchanim {

cv::Mat coverageCount(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const RenderOptions& opt) {
  checkCommon(V, F, opt);
  const int s = opt.samples;
  const int ws = opt.width * s, hs = opt.height * s;
  const std::vector<Tri> tris = setupTriangles(V, F, nullptr, Eigen::VectorXd(), opt);
  cv::Mat count(hs, ws, CV_32S, cv::Scalar(0));
  for (const Tri& t : tris)
    forEachSpan(t, 0, hs, ws, [&](int64_t j, int64_t lo, int64_t hi) {
      int32_t* row = count.ptr<int32_t>(static_cast<int>(j));
      for (int64_t i = lo; i <= hi; ++i) ++row[i];
    });
  return count;
}

}  // namespace sketchanim
