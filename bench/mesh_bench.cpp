// Speed of the sketch mesh (stage 11) on a five-lobed star of the size the
// pipeline sees (512 px image, boundary resampled every ~4 px).
#include <benchmark/benchmark.h>

#include <cmath>

#include "sketchanim/rig/mesh.h"

namespace {

// Five lobes around (256,256): r(t) = 150 (1 + 0.35 cos 5t), positive shoelace area.
void starCase(double step, Eigen::MatrixX2d& boundary, sketchanim::Skeleton& skeleton) {
  auto radius = [](double t) { return 150.0 * (1.0 + 0.35 * std::cos(5 * t)); };
  double length = 0;
  const int fine = 4000;
  for (int i = 0; i < fine; ++i) length += radius(2 * M_PI * i / fine) * 2 * M_PI / fine * 1.3;
  int n = static_cast<int>(length / step);
  boundary.resize(n, 2);
  for (int i = 0; i < n; ++i) {
    double t = 2 * M_PI * i / n;
    boundary.row(i) << 256 + radius(t) * std::cos(t), 256 + radius(t) * std::sin(t);
  }
  skeleton.joints.resize(6, 2);
  skeleton.bones.resize(5, 2);
  skeleton.joints.row(0) << 256, 256;
  skeleton.names = {"c", "a", "b", "c", "d", "e"};
  for (int k = 0; k < 5; ++k) {
    double t = 2 * M_PI * k / 5;
    skeleton.joints.row(k + 1) << 256 + 170 * std::cos(t), 256 + 170 * std::sin(t);
    skeleton.bones.row(k) << 0, k + 1;
  }
}

void BM_BuildMesh(benchmark::State& state) {
  Eigen::MatrixX2d boundary;
  sketchanim::Skeleton skeleton;
  starCase(4.0, boundary, skeleton);
  sketchanim::MeshOptions opt;
  opt.refine = state.range(0) != 0;
  sketchanim::MeshResult r;
  for (auto _ : state) {
    r = sketchanim::buildMesh(boundary, skeleton, opt);
    benchmark::DoNotOptimize(r.mesh.V.data());
  }
  state.counters["vertices"] = static_cast<double>(r.mesh.V.rows());
  state.counters["faces"] = static_cast<double>(r.mesh.F.rows());
  state.counters["minAngleDeg"] = r.minAngleDeg;
  state.counters["meanMinAngleDeg"] = r.meanMinAngleDeg;
}
BENCHMARK(BM_BuildMesh)->ArgName("refine")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
