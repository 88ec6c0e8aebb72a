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
// to the edge), front layer over the layer behind, shaded at the pixel centre
// once per distinct (front, behind) pair among the pixel's samples (like
// MSAA), averaged over the samples (coverage antialiasing) and composited
// over the background.
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <cstdint>
#include <vector>

namespace sketchanim {

/// A texture converted once for many renders: premultiplied BGRA floats.
struct RenderTexture {
  int width = 0, height = 0;
  std::vector<float> bgraPremultiplied;  ///< width*height*4 values in [0, 255], row-major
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
  /// Threads (1 or 2) over horizontal bands of rows; the result does not
  /// depend on it. Default 1 (the pipeline parallelises over frames).
  int threads = 1;
};

/// Renders frames, keeping its scratch buffers (two depth layers and triangle
/// ids per sample) between calls: use one per thread for a frame sequence.
/// The output depends only on the arguments, never on earlier calls.
class MeshRenderer {
 public:
  /// Same contract as renderMesh below.
  cv::Mat render(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX2d& UV,
                 const Eigen::VectorXd& z, const RenderTexture& texture, const RenderOptions& options = {});

 private:
  std::vector<float> z1_, z2_;
  std::vector<int32_t> id1_, id2_;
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
