// Rasterizer for the deformed, texture-mapped sketch mesh (stage 14).
// Coordinates: pixels, origin at the top-left pixel corner, x right, y down;
// the centre of output pixel (x, y) is (x + 0.5, y + 0.5). Images are
// CV_8UC4 BGRA with straight (not premultiplied) alpha, pixel (x, y) at
// mat.at<cv::Vec4b>(y, x).
//
// How it draws: vertices are mapped by RenderOptions::view into output pixels
// and snapped to 1/256 of a coverage sample. Each triangle covers the sample
// centres strictly inside it plus those on its edges that pass the top-left
// rule (exact integer edge functions; equivalent to nudging the sample by an
// infinitesimal (1, eps) step), so triangles sharing an edge or a vertex
// cover every sample exactly once: no cracks, no double coverage. Triangles
// of either orientation are drawn (folds from skinning stay visible); zero
// area ones are skipped. Samples that land on a fully transparent texel are
// discarded (see alphaCutoff). A two-layer z-buffer keeps, per sample, the
// triangle with the largest z and the one right behind it (strictly larger
// wins, so on equal z the lower triangle index is in front). Colour: bilinear
// texture lookup with premultiplied alpha (texels outside the texture clamp
// to the edge; when the view shrinks the texture by a factor r >= 2, i.e.
// r = 1 / sqrt|det(view's 2x2 part)|, the lookup is in mip level
// L = floor(log2 r), a 2^L times smaller 2x2-box-filtered copy, so a
// downscaled sketch does not alias), front layer over the layer behind,
// shaded at the pixel centre once per distinct (front, behind) pair among
// the pixel's samples (like MSAA), averaged over the samples (coverage
// antialiasing) and composited over the background.
//
// How it is fast (the result does not depend on it): the frame is cut into
// tiles of 32 x 16 pixels (2x2 samples; 32 x 64 at 1x1), whose two depth
// layers (2 x 2048 samples of 8 bytes) stay in the L1 cache; triangles are
// binned by the tiles their pixel boxes touch. Samples are stored pixel by
// pixel, so one 4-lane vector holds a pixel's 2x2 samples (or 4 pixels at
// 1x1): per pixel row of a triangle a conservative column range comes from
// its edges' slopes, and over it the three exact integer edge functions, the
// depth keys and the two-layer insert are evaluated 4 lanes at a time,
// branch-free (GCC/Clang vector extensions; AVX2 and, with GCC, AVX-512
// builds of the same code are picked at run time, no FMA, so the pixels are
// identical). The depth layers are 64-bit keys (depth bits, then ~triangle
// index); they are cleared as pass 2 reads them, and per tile row only the
// columns some triangle reached are read (the rest is background). A
// triangle whose texels are all opaque (summed-area table, cached per texture
// and mesh) skips the per-sample transparency test (which reads a bit plane
// of the alpha-0 texels) and one whose texels are all
// transparent is dropped; a pixel whose samples all hold the same (front,
// behind) pair is shaded once (texture fetched once per pixel), edge pixels
// once per distinct pair; texels are 16-bit premultiplied, two neighbours
// converted and blended with one 8-float operation.
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <cstdint>
#include <vector>

namespace sketchanim {

/// A texture converted once for many renders (by prepareTexture).
struct RenderTexture {
  int width = 0, height = 0;
  /// width*height*4 premultiplied BGRA values, row-major, 8-bit value * 257
  /// (0..65535): round(colour * alpha * 257 / 255) and alpha * 257.
  std::vector<uint16_t> bgraPremultiplied;
  std::vector<uint8_t> alpha;  ///< width*height straight 8-bit alpha (the transparency test)
  /// Bit i = y*width+x (word i/64, bit i%64) set where alpha is 0: the default
  /// transparency test reads this 8x smaller copy. Optional: when its size is
  /// not ceil(width*height/64), alpha is read instead (same result).
  std::vector<uint64_t> transparentBits;
  /// Mip levels 1, 2, ...: level k is ceil(width / 2^k) x ceil(height / 2^k),
  /// each texel the mean of (up to) 2x2 texels of level k-1, same encoding;
  /// down to a longest side of 1 or at most 12 levels.
  struct Level {
    int width = 0, height = 0;
    std::vector<uint16_t> bgraPremultiplied;
  };
  std::vector<Level> levels;
  /// (width+1)*(height+1) summed-area table of the texels with alpha 0:
  /// entry (y, x) counts them in [0, x) x [0, y).
  std::vector<int32_t> transparentCount;
  /// Unique per prepareTexture call (0: unknown). A MeshRenderer caches, per
  /// texture id and mesh (F, UV), which triangles are fully opaque; change a
  /// texture's contents only by calling prepareTexture again.
  uint64_t id = 0;
};

/// bgra: CV_8UC4 (straight alpha) or CV_8UC3 (opaque). Throws
/// std::invalid_argument on another type or an empty image.
RenderTexture prepareTexture(const cv::Mat& bgra);

enum class DepthInterpolation {
  PerPixel,     ///< default: z interpolated across the triangle (smooth layering)
  PerTriangle,  ///< the mean of the three vertex z's for the whole triangle
};

struct RenderOptions {
  int width = 512;   ///< output width in pixels (> 0)
  int height = 512;  ///< output height in pixels (> 0)
  /// Mesh coordinates to output pixels: p_out = view * [p; 1]. Default identity.
  Eigen::Matrix<double, 2, 3> view = (Eigen::Matrix<double, 2, 3>() << 1, 0, 0, 0, 1, 0).finished();
  /// true (default): pixels the mesh does not cover are transparent and the
  /// output alpha is the mesh's coverage times the texture alpha. false: the
  /// image is composited over backgroundImage when it is set, else over
  /// backgroundColor.
  bool transparent = true;
  cv::Scalar backgroundColor{255, 255, 255, 255};  ///< BGRA, default opaque white
  /// Optional background picture, width x height, CV_8UC3 or CV_8UC4.
  cv::Mat backgroundImage;
  /// Coverage samples per pixel along each axis (1..8): 2 (default) gives 4
  /// samples per pixel, enough for clean silhouettes; 1 turns antialiasing off.
  int samples = 2;
  DepthInterpolation depth = DepthInterpolation::PerPixel;
  /// A sample whose nearest texel has alpha <= alphaCutoff (0..255) is
  /// discarded: it neither shows nor hides what lies behind it. Default 0:
  /// only fully transparent texels (the margin between a mesh edge and the
  /// drawn stroke) are see-through.
  double alphaCutoff = 0;
  /// Threads (1 or 2) over tiles of the frame; the result does not
  /// depend on it. Default 1 (the pipeline parallelises over frames).
  int threads = 1;
};

namespace detail {
struct RenderTriangle;  // set-up triangle (render.cpp)
/// Testing aid: false makes every render use the generic (SSE2 / plain C++)
/// build of the tile code even where the CPU has AVX2 (true, the default:
/// AVX2 when available). The output is the same either way. Returns the
/// previous setting; do not call it while another thread renders.
bool setRenderAvx2Allowed(bool allowed);
/// Testing aid: false keeps renders off the AVX-512 build of the tile code
/// (then AVX2 or generic as above; true, the default: AVX-512 where the CPU
/// has it and AVX2 is allowed). Same output; returns the previous setting.
bool setRenderAvx512Allowed(bool allowed);
}

/// Renders frames, keeping its scratch buffers (triangles, tiles, a tile's
/// two depth layers) between calls: use one per thread for a frame sequence.
/// The output depends only on the arguments, never on earlier calls.
class MeshRenderer {
 public:
  MeshRenderer();
  ~MeshRenderer();
  MeshRenderer(const MeshRenderer&);
  MeshRenderer(MeshRenderer&&) noexcept;
  MeshRenderer& operator=(const MeshRenderer&);
  MeshRenderer& operator=(MeshRenderer&&) noexcept;

  /// Same contract as renderMesh below.
  cv::Mat render(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV,
                 const Eigen::VectorXd& z, const RenderTexture& texture, const RenderOptions& options = {});

 private:
  std::vector<detail::RenderTriangle> tris_;
  // Per face: 0 every texel under it opaque, 1 mixed, 2 all transparent; valid
  // for texture faceClassTexture_ and the mesh (faceClassF_, faceClassUV_).
  std::vector<uint8_t> faceClass_;
  uint64_t faceClassTexture_ = 0;
  Eigen::MatrixX3i faceClassF_;
  Eigen::MatrixX2d faceClassUV_;
  std::vector<int32_t> tileStart_, tileTris_;  // triangle indices binned per tile (tileStart_: offsets)
  std::vector<int64_t> keys_[2];  // per thread: a tile's two depth layers (front, then behind)
};

/// Renders the mesh (a one-off MeshRenderer).
///   V   #V by 2 deformed vertex positions (mesh coordinates, mapped by view)
///   F   #F by 3 triangles (vertex indices)
///   UV  #V by 2 texture positions in texture pixels (usually the rest positions)
///   z   #V depths, larger = in front; empty means all 0 (triangle order decides)
/// Returns a height x width CV_8UC4 image. Throws std::invalid_argument on
/// size mismatches, out-of-range indices or bad options.
cv::Mat renderMesh(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV,
                   const Eigen::VectorXd& z, const RenderTexture& texture, const RenderOptions& options = {});

/// Convenience: prepareTexture(textureBgra) then render.
cv::Mat renderMesh(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV,
                   const Eigen::VectorXd& z, const cv::Mat& textureBgra, const RenderOptions& options = {});

/// Diagnostics: how many triangles cover each coverage sample, a
/// (height*samples) x (width*samples) CV_32S image (sample (i, j) has its
/// centre at ((i + 0.5) / samples, (j + 0.5) / samples) output pixels). Same
/// coverage rule as renderMesh; uses width, height, view and samples.
cv::Mat coverageCount(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const RenderOptions& options = {});

}  // namespace sketchanim
