// Speed of stage 6 (skeleton tracking): cost per frame of SkeletonTracker::step
// for --tracker fast and best on generated clips (a synthetic 15-joint biped,
// synth.h) at 256x256, 512x512 and 1280x720, with OpenCV on 1 or 2 threads,
// and the one-off setup cost. Decoding is excluded (frames are in memory).
//
//   sketchanim_bench --benchmark_filter=BM_Track
// BM_TrackStep/<mode 0 fast, 1 best>/<side: 256, 512, 720 (=1280x720)>/<threads>
// BM_TrackStepWithout: the same at 512 without visibility-by-cover and
// re-detection (TrackOptions), for before/after pairs.
// BM_TrackStepPanZoom/<mode>/512/<threads>: the clip re-shot by the
// synthetic hand-held camera (SynthCamera::PanZoom; camera compensation at
// work every frame); BM_TrackStep's camera is still.
#include <benchmark/benchmark.h>

#include <map>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "sketchanim/eval/synth.h"
#include "sketchanim/tracking/track.h"

namespace {

using namespace sketchanim;

struct Clip {
  std::vector<cv::Mat> frames;
  cv::Mat mask;
  Skeleton skel;
};

const Clip& clip(int side, SynthCamera camera = SynthCamera::None) {
  static std::map<std::pair<int, int>, Clip> cache;
  const std::pair<int, int> key(side, static_cast<int>(camera));
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  SynthOptions so;
  so.seed = 3;
  so.kind = SynthKind::Biped;
  so.motion = SynthMotion::Walk;
  so.frames = 40;
  so.videoWidth = side == 720 ? 1280 : side;
  so.videoHeight = side;
  so.background = 2;
  so.noiseSigma = 2;
  so.motionBlur = false;
  so.camera = camera;
  SynthCase c = makeSynthCase(so);
  Clip k;
  k.skel = c.videoSkeleton;
  k.mask = c.frameMask;
  k.frames = renderSynthFramesBgr(c);
  return cache.emplace(key, std::move(k)).first->second;
}

void trackStep(benchmark::State& state, bool without, SynthCamera camera = SynthCamera::None) {
  const Clip& c = clip(static_cast<int>(state.range(1)), camera);
  TrackOptions o = state.range(0) == 0 ? TrackOptions::fast() : TrackOptions::best();
  // without: no cover visibility and no re-detection (before/after pairs).
  if (without) o.visibility.byCover = o.redetect.enabled = false;
  const int threads = cv::getNumThreads();
  cv::setNumThreads(static_cast<int>(state.range(2)));
  std::unique_ptr<SkeletonTracker> tracker;
  size_t f = 0;
  for (auto _ : state) {
    if (!tracker || f >= c.frames.size()) {
      state.PauseTiming();
      tracker = std::make_unique<SkeletonTracker>(c.skel, c.frames[0], c.mask, o);
      f = 1;
      state.ResumeTiming();
    }
    TrackStep st = tracker->step(c.frames[f++]);
    benchmark::DoNotOptimize(st.positions.data());
  }
  cv::setNumThreads(threads);
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(std::string(trackerModeName(o.mode)) + " " + std::to_string(c.frames[0].cols) + "x" +
                 std::to_string(c.frames[0].rows) + " J=" + std::to_string(c.skel.jointCount()));
}
void BM_TrackStep(benchmark::State& state) { trackStep(state, false); }
void BM_TrackStepWithout(benchmark::State& state) { trackStep(state, true); }
void BM_TrackStepPanZoom(benchmark::State& state) { trackStep(state, false, SynthCamera::PanZoom); }
BENCHMARK(BM_TrackStep)
    ->ArgsProduct({{0, 1}, {256, 512, 720}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_TrackSetup(benchmark::State& state) {
  const Clip& c = clip(512);
  TrackOptions o = state.range(0) == 0 ? TrackOptions::fast() : TrackOptions::best();
  for (auto _ : state) {
    SkeletonTracker tracker(c.skel, c.frames[0], c.mask, o);
    benchmark::DoNotOptimize(&tracker);
  }
  state.SetLabel(trackerModeName(o.mode));
}
BENCHMARK(BM_TrackStepWithout)
    ->ArgsProduct({{0, 1}, {512}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK(BM_TrackStepPanZoom)
    ->ArgsProduct({{0, 1}, {512}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK(BM_TrackSetup)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
