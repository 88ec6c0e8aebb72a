// Speed of skeleton mapping (stages 4-5): both shape matchers, MVC, and the
// whole mapSkeletonToSketch, on a 250-point blob pair (typical boundary size),
// and on a synthetic biped pair with 300-point boundaries (the budget: under
// 100 ms), with and without limb placement.
#include <benchmark/benchmark.h>

#include <cmath>

#include "sketchanim/geometry/contour.h"
#include "sketchanim/mapping/mapping.h"
#include "sketchanim/geometry/mvc.h"
#include "sketchanim/geometry/shape_match.h"
#include "sketchanim/eval/synth.h"

namespace {

using namespace sketchanim;

Eigen::MatrixX2d blob(int n, double shift, double sx, double sy, double lobes) {
  Eigen::MatrixX2d p(n, 2);
  for (int i = 0; i < n; ++i) {
    const double t = 2 * M_PI * (i + shift) / n;
    const double r = 100 * (1 + 0.3 * std::cos(3 * t) + lobes * std::sin(5 * t + 0.4));
    p.row(i) << 300 + sx * r * std::cos(t), 300 + sy * r * std::sin(t);
  }
  return p;
}

Skeleton star() {
  Skeleton s;
  s.joints.resize(6, 2);
  s.joints << 300, 300, 360, 300, 240, 300, 300, 360, 300, 240, 330, 330;
  s.bones.resize(5, 2);
  s.bones << 0, 1, 0, 2, 0, 3, 0, 4, 0, 5;
  s.names = {"c", "r", "l", "d", "u", "rd"};
  return s;
}

void BM_ShapeMatch(benchmark::State& state, ShapeMatchMethod m) {
  const Eigen::MatrixX2d v = blob(250, 0, 1.0, 1.0, 0.15), s = blob(250, 37, 1.4, 0.9, 0.1);
  ShapeMatchOptions o;
  o.method = m;
  for (auto _ : state) benchmark::DoNotOptimize(matchShapes(v, s, o).matched.data());
}
BENCHMARK_CAPTURE(BM_ShapeMatch, dp, ShapeMatchMethod::Dp)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ShapeMatch, cpd, ShapeMatchMethod::Cpd)->Unit(benchmark::kMillisecond);

void BM_MeanValueWeights(benchmark::State& state) {
  const Eigen::MatrixX2d v = blob(250, 0, 1.0, 1.0, 0.15);
  const Eigen::MatrixX2d j = star().joints;
  for (auto _ : state) benchmark::DoNotOptimize(meanValueWeights(v, j).data());
}
BENCHMARK(BM_MeanValueWeights)->Unit(benchmark::kMicrosecond);

void BM_MapSkeletonDp(benchmark::State& state) {
  const Eigen::MatrixX2d v = blob(250, 0, 1.0, 1.0, 0.15), s = blob(250, 37, 1.4, 0.9, 0.1);
  const Skeleton k = star();
  for (auto _ : state) benchmark::DoNotOptimize(mapSkeletonToSketch(k, v, s).mapped.joints.data());
}
BENCHMARK(BM_MapSkeletonDp)->Unit(benchmark::kMillisecond);

void BM_MapSynthBiped300(benchmark::State& state) {
  SynthOptions so;
  so.seed = 5;
  so.kind = SynthKind::Biped;
  so.frames = 2;
  const SynthCase c = makeSynthCase(so);
  ContourOptions co;
  co.targetPoints = 300;
  const Eigen::MatrixX2d bv = boundaryPolygon(c.frameMask, co), bs = boundaryPolygon(c.sketchMask, co);
  MappingOptions o;
  o.limbs.place = state.range(0) != 0;
  for (auto _ : state) benchmark::DoNotOptimize(mapSkeletonToSketch(c.videoSkeleton, bv, bs, o).mapped.joints.data());
  state.counters["points"] = static_cast<double>(bv.rows() + bs.rows()) / 2;
}
BENCHMARK(BM_MapSynthBiped300)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
