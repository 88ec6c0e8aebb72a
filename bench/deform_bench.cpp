// Per-frame cost of skinning (LBS) and rendering.
// - BM_LbsDeform, BM_RenderFrame: stand-in data, ~3000 vertices x 15 bones,
//   a 5000-triangle grid covering 88% of a 512x512 frame with a random
//   (noisy alpha) texture: the worst case for the renderer.
// - BM_RenderSketch, BM_DeformAndRender: a sketch-like scene as the pipeline
//   renders it: a seven-limbed figure meshed by buildMesh (~2,000 vertices,
//   14 bones, BBW weights), a 1000x1000 texture (opaque fill and strokes,
//   transparent outside the shape, soft mask edge), framed with a margin.
#include <benchmark/benchmark.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "bench_shapes.h"
#include "sketchanim/rig/bbw.h"
#include "sketchanim/rig/lbs.h"
#include "sketchanim/rig/mesh.h"
#include "sketchanim/render/render.h"

namespace {

using T23 = Eigen::Matrix<double, 2, 3>;

// A jittered grid on [16, 496]^2 with nx*nx cells (2 triangles each).
void benchGrid(int nx, Eigen::MatrixX2d& V, Eigen::MatrixX3i& F) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  const double c = 480.0 / nx;
  V.resize((nx + 1) * (nx + 1), 2);
  for (int j = 0; j <= nx; ++j)
    for (int i = 0; i <= nx; ++i) {
      const bool inner = i > 0 && i < nx && j > 0 && j < nx;
      V.row(j * (nx + 1) + i) << 16 + c * (i + (inner ? u(rng) : 0)), 16 + c * (j + (inner ? u(rng) : 0));
    }
  F.resize(2 * nx * nx, 3);
  int f = 0;
  for (int j = 0; j < nx; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, cc = a + nx + 1, d = cc + 1;
      F.row(f++) << a, b, d;
      F.row(f++) << a, d, cc;
    }
}

// BBW-like weights: smooth falloff from 15 bone centres, normalised (dense).
Eigen::MatrixXd benchWeights(const Eigen::MatrixX2d& V, int nb) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(16, 496);
  Eigen::MatrixX2d centre(nb, 2);
  for (int b = 0; b < nb; ++b) centre.row(b) << u(rng), u(rng);
  Eigen::MatrixXd W(V.rows(), nb);
  for (int v = 0; v < V.rows(); ++v) {
    for (int b = 0; b < nb; ++b) W(v, b) = std::exp(-(V.row(v) - centre.row(b)).squaredNorm() / (2 * 60.0 * 60.0));
    W.row(v) /= W.row(v).sum();
  }
  return W;
}

std::vector<T23> benchTransforms(int nb, double t) {
  std::vector<T23> T;
  for (int b = 0; b < nb; ++b) {
    const double a = 0.2 * std::sin(t + b);
    T23 m;
    m << std::cos(a), -std::sin(a), 3 * b, std::sin(a), std::cos(a), -2 * b;
    T.push_back(m);
  }
  return T;
}

void BM_LbsDeform(benchmark::State& state) {
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  benchGrid(54, V, F);  // 3025 vertices
  const Eigen::MatrixXd W = benchWeights(V, 15);
  sketchanim::LbsOptions opt;
  opt.weightEpsilon = static_cast<double>(state.range(0)) * 1e-5;
  const sketchanim::LbsDeformer d(V, W, opt);
  const auto T = benchTransforms(15, 0.5);
  Eigen::MatrixX2d out;
  for (auto _ : state) {
    d.deform(T, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["vertices"] = static_cast<double>(V.rows());
  state.counters["nnz_per_vertex"] = static_cast<double>(d.nonZeros()) / static_cast<double>(V.rows());
}
BENCHMARK(BM_LbsDeform)->Arg(0)->Arg(10)->Arg(100)->Unit(benchmark::kMicrosecond);

void BM_RenderFrame(benchmark::State& state) {
  Eigen::MatrixX2d V;
  Eigen::MatrixX3i F;
  benchGrid(50, V, F);  // 5000 triangles over 480x480 px
  cv::Mat texBgra(512, 512, CV_8UC4);
  cv::RNG rng(4);
  rng.fill(texBgra, cv::RNG::UNIFORM, 0, 256);
  const sketchanim::RenderTexture tex = sketchanim::prepareTexture(texBgra);
  Eigen::MatrixX2d D = V;  // a mild warp so triangles are not axis-aligned
  for (int v = 0; v < V.rows(); ++v) D.row(v) << V(v, 0) + 8 * std::sin(V(v, 1) / 40), V(v, 1) + 6 * std::cos(V(v, 0) / 50);
  const Eigen::VectorXd z = V.col(0) / 100.0;
  sketchanim::RenderOptions opt;
  opt.width = 512;
  opt.height = 512;
  opt.samples = static_cast<int>(state.range(0));
  opt.threads = static_cast<int>(state.range(1));
  const bool oneOff = state.range(2) != 0;
  sketchanim::MeshRenderer renderer;  // buffers reused across frames, as in the pipeline
  for (auto _ : state) {
    cv::Mat img = oneOff ? sketchanim::renderMesh(D, F, V, z, tex, opt) : renderer.render(D, F, V, z, tex, opt);
    benchmark::DoNotOptimize(img.data);
  }
  state.counters["triangles"] = static_cast<double>(F.rows());
}
// Args: samples per axis, threads, one-off renderMesh (fresh buffers) instead of a MeshRenderer.
BENCHMARK(BM_RenderFrame)
    ->Args({1, 1, 0})
    ->Args({2, 1, 0})
    ->Args({3, 1, 0})
    ->Args({2, 2, 0})
    ->Args({2, 1, 1})
    ->Unit(benchmark::kMillisecond);

// ---- The sketch-like scene -------------------------------------------------

struct SketchScene {
  bool ok = false;
  std::string error;
  Eigen::MatrixX2d V;  // rest vertices (= texture coordinates)
  Eigen::MatrixX3i F;
  sketchanim::Skeleton skeleton;  // 15 joints, 14 bones: centre -> 7 x (mid, tip)
  Eigen::MatrixXd W;
  sketchanim::RenderTexture texture;
  Eigen::VectorXd boneDepth;  // 14: some limbs behind the body (negative)
};

// A figure of 7 lobes, radius 300 px around (500, 500) in a 1000x1000 sketch.
const SketchScene& sketchScene() {
  static SketchScene sc = [] {
    SketchScene c;
    const Eigen::MatrixX2d boundary = sketchanim::bench::lobedBoundary(420);
    const sketchanim::Skeleton star = sketchanim::bench::lobedSkeleton();
    c.skeleton.joints = star.joints;
    c.skeleton.bones = star.bones;
    sketchanim::MeshOptions mo;
    mo.spacing = 9.3;  // ~2,000 vertices (reported as a counter)
    const sketchanim::MeshResult m = sketchanim::buildMesh(boundary, c.skeleton, mo);
    if (m.status == sketchanim::MeshResult::Status::Error) {
      c.error = "buildMesh: " + m.message;
      return c;
    }
    c.V = m.mesh.V;
    c.F = m.mesh.F;
    const sketchanim::BbwResult w =
        sketchanim::boundedBiharmonicWeights(c.V, c.F, c.skeleton.joints, c.skeleton.bones);
    if (w.status == sketchanim::BbwStatus::Error) {
      c.error = "bbw: " + w.message;
      return c;
    }
    c.W = w.W;
    // Texture: paper-white outside (alpha 0), a coloured body with stripes and a dark outline.
    cv::Mat tex(1000, 1000, CV_8UC4, cv::Scalar(255, 255, 255, 0));
    std::vector<cv::Point> poly;
    for (Eigen::Index i = 0; i < boundary.rows(); ++i)
      poly.emplace_back(static_cast<int>(std::lround(boundary(i, 0))), static_cast<int>(std::lround(boundary(i, 1))));
    cv::Mat mask(1000, 1000, CV_8U, cv::Scalar(0));
    cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255), cv::LINE_AA);
    cv::GaussianBlur(mask, mask, cv::Size(3, 3), 0.8);
    tex.setTo(cv::Scalar(90, 140, 230, 255), mask);
    for (int y = 0; y < 1000; y += 24) cv::line(tex, {0, y}, {999, y + 300}, cv::Scalar(60, 90, 200, 255), 5);
    cv::polylines(tex, std::vector<std::vector<cv::Point>>{poly}, true, cv::Scalar(40, 40, 40, 255), 7, cv::LINE_AA);
    std::vector<cv::Mat> ch;
    cv::split(tex, ch);
    cv::min(ch[3], mask, ch[3]);
    cv::merge(ch, tex);
    c.texture = sketchanim::prepareTexture(tex);
    const int lobes = sketchanim::bench::kLobes;
    c.boneDepth.resize(2 * lobes);
    for (int k = 0; k < 2 * lobes; ++k) c.boneDepth(k) = (k % lobes) % 3 == 2 ? -1.0 - k / lobes : 1.0 + k / lobes;
    c.ok = true;
    return c;
  }();
  return sc;
}

// Frame k's bone transforms: every bone swings about its parent joint
// (forward kinematics from the centre), the whole figure turns a little.
std::vector<T23> sceneTransforms(const sketchanim::Skeleton& s, int k) {
  const int nb = s.boneCount(), lobes = nb / 2;
  std::vector<T23> T(nb);
  auto rotAbout = [](double a, const Eigen::Vector2d& p) {
    T23 m;
    m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0;
    m.col(2) = p - m.leftCols<2>() * p;
    return m;
  };
  auto compose = [](const T23& a, const T23& b) {  // a after b
    T23 m;
    m.leftCols<2>() = a.leftCols<2>() * b.leftCols<2>();
    m.col(2) = a.leftCols<2>() * b.col(2) + a.col(2);
    return m;
  };
  const T23 root = rotAbout(0.1 * std::sin(0.05 * k), s.joints.row(0).transpose());
  for (int b = 0; b < lobes; ++b) {
    const T23 inner = compose(root, rotAbout(0.35 * std::sin(0.13 * k + b), s.joints.row(0).transpose()));
    T[b] = inner;
    T[lobes + b] = compose(inner, rotAbout(0.6 * std::sin(0.21 * k + 2 * b), s.joints.row(1 + b).transpose()));
  }
  return T;
}

// The pipeline's framing: the figure (with room for its motion) fills the
// output with a margin; size x size pixels.
Eigen::Matrix<double, 2, 3> sceneView(int size) {
  const double scale = size / (1000.0 * 1.1);
  Eigen::Matrix<double, 2, 3> v;
  v << scale, 0, size * 0.5 - scale * 500, 0, scale, size * 0.5 - scale * 500;
  return v;
}

// Args: output size, samples per axis, threads.
void BM_RenderSketch(benchmark::State& state) {
  const SketchScene& sc = sketchScene();
  if (!sc.ok) {
    state.SkipWithError(sc.error.c_str());
    return;
  }
  const sketchanim::LbsDeformer d(sc.V, sc.W);
  Eigen::MatrixX2d D;
  d.deform(sceneTransforms(sc.skeleton, 17), D);
  const Eigen::VectorXd z = d.blend(sc.boneDepth);
  sketchanim::RenderOptions opt;
  opt.width = opt.height = static_cast<int>(state.range(0));
  opt.view = sceneView(opt.width);
  opt.samples = static_cast<int>(state.range(1));
  opt.threads = static_cast<int>(state.range(2));
  sketchanim::MeshRenderer renderer;
  for (auto _ : state) {
    cv::Mat img = renderer.render(D, sc.F, sc.V, z, sc.texture, opt);
    benchmark::DoNotOptimize(img.data);
  }
  state.counters["vertices"] = static_cast<double>(sc.V.rows());
  state.counters["triangles"] = static_cast<double>(sc.F.rows());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderSketch)
    ->ArgNames({"size", "samples", "threads"})
    ->ArgsProduct({{256, 512, 1024}, {1, 2}, {1, 2}})
    ->Unit(benchmark::kMillisecond);

// The real-time target of issue 6: deformation (LBS, depth blend) plus render
// of a ~2,000-vertex mesh at 512x512 on one core (default 2x2 antialiasing),
// >= 500 frames per second. fps = frames per second of process CPU time.
void BM_DeformAndRender(benchmark::State& state) {
  const SketchScene& sc = sketchScene();
  if (!sc.ok) {
    state.SkipWithError(sc.error.c_str());
    return;
  }
  const sketchanim::LbsDeformer d(sc.V, sc.W);
  std::vector<std::vector<T23>> frames;
  for (int k = 0; k < 64; ++k) frames.push_back(sceneTransforms(sc.skeleton, k));
  sketchanim::RenderOptions opt;
  opt.width = opt.height = 512;
  opt.view = sceneView(512);
  opt.samples = static_cast<int>(state.range(0));
  sketchanim::MeshRenderer renderer;
  Eigen::MatrixX2d D;
  const Eigen::VectorXd z = d.blend(sc.boneDepth);  // per-vertex depth is fixed per mesh
  size_t k = 0;
  for (auto _ : state) {
    d.deform(frames[k++ % frames.size()], D);
    cv::Mat img = renderer.render(D, sc.F, sc.V, z, sc.texture, opt);
    benchmark::DoNotOptimize(img.data);
  }
  state.counters["vertices"] = static_cast<double>(sc.V.rows());
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["target_fps"] = 500;
}
BENCHMARK(BM_DeformAndRender)->ArgName("samples")->Arg(2)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_LbsSketch(benchmark::State& state) {
  const SketchScene& sc = sketchScene();
  if (!sc.ok) {
    state.SkipWithError(sc.error.c_str());
    return;
  }
  const sketchanim::LbsDeformer d(sc.V, sc.W);
  const auto T = sceneTransforms(sc.skeleton, 5);
  Eigen::MatrixX2d out;
  for (auto _ : state) {
    d.deform(T, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["vertices"] = static_cast<double>(sc.V.rows());
  state.counters["nnz_per_vertex"] = static_cast<double>(d.nonZeros()) / static_cast<double>(sc.V.rows());
}
BENCHMARK(BM_LbsSketch)->Unit(benchmark::kMicrosecond);

void BM_PrepareTexture(benchmark::State& state) {
  cv::Mat texBgra(512, 512, CV_8UC4, cv::Scalar(1, 2, 3, 200));
  for (auto _ : state) {
    auto t = sketchanim::prepareTexture(texBgra);
    benchmark::DoNotOptimize(t.bgraPremultiplied.data());
  }
}
BENCHMARK(BM_PrepareTexture)->Unit(benchmark::kMillisecond);

}  // namespace
