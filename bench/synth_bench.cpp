// Speed of the synthetic generator: case construction (characters, textures,
// truth with visibility for every frame) and per-frame rendering.
#include <benchmark/benchmark.h>

#include "sketchanim/eval/metrics.h"
#include "sketchanim/eval/synth.h"

namespace {

sketchanim::SynthOptions benchOptions(int kind, int side, int frames) {
  sketchanim::SynthOptions o;
  o.seed = 42;
  o.kind = static_cast<sketchanim::SynthKind>(kind);
  o.videoWidth = side;
  o.videoHeight = side;
  o.frames = frames;
  o.sketchSide = 600;
  o.motionBlur = false;
  return o;
}

void BM_SynthMakeCase(benchmark::State& state) {
  auto o = benchOptions(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 48);
  for (auto _ : state) benchmark::DoNotOptimize(sketchanim::makeSynthCase(o));
  state.SetLabel("48 frames");
}
BENCHMARK(BM_SynthMakeCase)->Args({0, 256})->Args({0, 720})->Args({1, 512})->Args({2, 512})->Unit(benchmark::kMillisecond);

void BM_SynthRenderFrame(benchmark::State& state) {
  auto o = benchOptions(0, static_cast<int>(state.range(0)), 24);
  o.motionBlur = state.range(1) != 0;
  auto c = sketchanim::makeSynthCase(o);
  int f = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(sketchanim::renderSynthFrame(c, f));
    f = (f + 1) % c.frames;
  }
}
BENCHMARK(BM_SynthRenderFrame)->Args({256, 0})->Args({720, 0})->Args({720, 1})->Unit(benchmark::kMillisecond);

void BM_TapVidMetrics(benchmark::State& state) {
  auto c = sketchanim::makeSynthCase(benchOptions(0, 256, 120));
  auto pred = c.tracks;
  for (auto& p : pred.positions) p.array() += 1.5;
  for (auto _ : state) benchmark::DoNotOptimize(sketchanim::tapVidMetrics(c.tracks, pred));
}
BENCHMARK(BM_TapVidMetrics)->Unit(benchmark::kMicrosecond);

}  // namespace
