// Per-frame cost of skinning (LBS) and rendering, on stand-in data of the
// sizes the pipeline sees: ~3000 vertices x 15 bones, ~5000 triangles at 512x512.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "sketchanim/lbs.h"
#include "sketchanim/render.h"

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

void BM_PrepareTexture(benchmark::State& state) {
  cv::Mat texBgra(512, 512, CV_8UC4, cv::Scalar(1, 2, 3, 200));
  for (auto _ : state) {
    auto t = sketchanim::prepareTexture(texBgra);
    benchmark::DoNotOptimize(t.bgraPremultiplied.data());
  }
}
BENCHMARK(BM_PrepareTexture)->Unit(benchmark::kMillisecond);

}  // namespace
