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
// The parts of a step, one thread, 512x512, frame 0 -> frame 1 of the clip
// with best()'s points (fast()'s for the LK flow): BM_ForwardBackwardLK,
// BM_PointFlow/<mode>, BM_FitAndPlaceJoints, BM_SearchBones, BM_RematchPoints,
// BM_FindCharacter (re-detection), BM_DecideVisibility, BM_CameraCompensation
// (the pan-zoom clip); and of the setup: BM_SamplePoints, BM_AssignPointsToRegions.
#include <benchmark/benchmark.h>

#include <map>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "sketchanim/eval/synth.h"
#include "sketchanim/tracking/bone_search.h"
#include "sketchanim/tracking/camera_compensation.h"
#include "sketchanim/tracking/forward_backward_lk.h"
#include "sketchanim/tracking/joint_fit.h"
#include "sketchanim/tracking/point_flow.h"
#include "sketchanim/tracking/point_set.h"
#include "sketchanim/tracking/redetect.h"
#include "sketchanim/tracking/rematch.h"
#include "sketchanim/tracking/track.h"
#include "sketchanim/tracking/visibility.h"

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

// ---- The parts ----

using namespace sketchanim::tracking;

/// The tracker's state at frame 0 of the 512 clip (no downscaling at 512),
/// and frame 1: what a step's parts work on.
struct Parts {
  cv::Mat gray0, gray1, mask;
  std::vector<cv::Mat> pyr0, pyr1;
  TrackSkeleton sk;
  TrackPoints pts;
  JointState joints;
};

/// OpenCV on one thread while in scope: the parts are timed alone.
struct OneThread {
  const int before = cv::getNumThreads();
  OneThread() { cv::setNumThreads(1); }
  ~OneThread() { cv::setNumThreads(before); }
};

cv::Mat grey(const cv::Mat& bgr) {
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  return g;
}

const Parts& parts(const TrackOptions& o = TrackOptions::best(), SynthCamera camera = SynthCamera::None) {
  static std::map<std::pair<int, int>, Parts> cache;
  const std::pair<int, int> key(o.points.maxPoints, static_cast<int>(camera));
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  const Clip& c = clip(512, camera);
  Parts p;
  p.gray0 = grey(c.frames[0]);
  p.gray1 = grey(c.frames[1]);
  p.mask = c.mask;
  buildLkPyramid(p.gray0, p.pyr0);
  buildLkPyramid(p.gray1, p.pyr1);
  p.sk = makeTrackSkeleton(c.skel, 1.0);
  p.pts = samplePoints(p.sk, p.gray0, p.mask, o.points, 1.0);
  p.joints = jointsAtFrameZero(p.sk);
  return cache.emplace(key, std::move(p)).first->second;
}

void BM_ForwardBackwardLK(benchmark::State& state) {
  const Parts& p = parts(TrackOptions::fast());
  const OneThread one;
  for (auto _ : state) {
    FbLkMatch m = forwardBackwardLk(p.pyr0, p.pyr1, p.pts.p0, p.pts.p0, kLkLevels);
    benchmark::DoNotOptimize(m.to.data());
  }
  state.SetLabel(std::to_string(p.pts.size()) + " points");
}
BENCHMARK(BM_ForwardBackwardLK)->Unit(benchmark::kMillisecond);

void BM_PointFlow(benchmark::State& state) {
  const TrackOptions o = state.range(0) == 0 ? TrackOptions::fast() : TrackOptions::best();
  const Parts& p = parts(o);
  const OneThread one;
  for (auto _ : state) {
    state.PauseTiming();
    PointFlow flow(o, 1.0, WorkFrame{p.gray0, p.pyr0});
    TrackPoints pts = p.pts;
    state.ResumeTiming();
    flow.move(WorkFrame{p.gray1, p.pyr1}, pts, p.joints);
    benchmark::DoNotOptimize(pts.cur.data());
  }
  state.SetLabel(trackerModeName(o.mode));
}
BENCHMARK(BM_PointFlow)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_FitAndPlaceJoints(benchmark::State& state) {
  const Parts& p = parts();
  TrackPoints moved = p.pts;
  for (std::size_t i = 0; i < moved.size(); ++i) moved.cur[i] += cv::Point2f(1.5f, -0.5f);
  for (auto _ : state) {
    TrackPoints pts = moved;
    JointState js;
    std::vector<double> frac = fitAndPlaceJoints(p.sk, pts, p.joints, js);
    benchmark::DoNotOptimize(frac.data());
  }
}
BENCHMARK(BM_FitAndPlaceJoints)->Unit(benchmark::kMillisecond);

void BM_SearchBones(benchmark::State& state) {
  const Parts& p = parts();
  const std::vector<double> frac(p.sk.J, 0.0);  // every limb searched
  for (auto _ : state) {
    TrackPoints pts = p.pts;
    JointState js = p.joints;
    searchBones(p.gray1, p.sk, frac, pts, js);
    benchmark::DoNotOptimize(js.pos.data());
  }
}
BENCHMARK(BM_SearchBones)->Unit(benchmark::kMillisecond);

void BM_RematchPoints(benchmark::State& state) {
  const Parts& p = parts();
  const OneThread one;
  for (auto _ : state) {
    TrackPoints pts = p.pts;
    rematchPoints(p.gray0, p.gray1, p.sk, p.joints, 1.5f, pts);
    benchmark::DoNotOptimize(pts.cur.data());
  }
}
BENCHMARK(BM_RematchPoints)->Unit(benchmark::kMillisecond);

void BM_FindCharacter(benchmark::State& state) {
  const Parts& p = parts();
  const OneThread one;
  for (auto _ : state) {
    std::optional<Redetection> r = findCharacter(p.gray0, p.gray1, p.pts, TrackOptions::best().redetect.stepDegrees, 1.5f);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_FindCharacter)->Unit(benchmark::kMillisecond);

void BM_DecideVisibility(benchmark::State& state) {
  const Parts& p = parts();
  const std::vector<double> frac(p.sk.J, 1.0);
  const TrackOptions::Visibility vis;
  for (auto _ : state) {
    JointState js = p.joints;
    decideVisibility(p.gray1, p.sk, p.pts, frac, vis, js);
    benchmark::DoNotOptimize(js.vis);
  }
}
BENCHMARK(BM_DecideVisibility)->Unit(benchmark::kMillisecond);

void BM_CameraCompensation(benchmark::State& state) {
  const Parts& p = parts(TrackOptions::best(), SynthCamera::PanZoom);
  const CameraMotionOptions estimate = TrackOptions::best().camera.estimate;
  const OneThread one;
  for (auto _ : state) {
    state.PauseTiming();
    CameraCompensation camera(p.gray0, p.pyr0, p.mask, CharacterPose{p.sk, p.pts, p.joints}, estimate);
    state.ResumeTiming();
    WorkFrame f = camera.compensate(p.gray1, CharacterPose{p.sk, p.pts, p.joints});
    benchmark::DoNotOptimize(f.gray.data);
  }
}
BENCHMARK(BM_CameraCompensation)->Unit(benchmark::kMillisecond);

void BM_SamplePoints(benchmark::State& state) {
  const Parts& p = parts();
  for (auto _ : state) {
    TrackPoints pts = samplePoints(p.sk, p.gray0, p.mask, TrackOptions::best().points, 1.0);
    benchmark::DoNotOptimize(pts.p0.data());
  }
}
BENCHMARK(BM_SamplePoints)->Unit(benchmark::kMillisecond);

void BM_AssignPointsToRegions(benchmark::State& state) {
  const Parts& p = parts();
  const cv::Mat& frame0 = clip(512).frames[0];
  const TrackOptions::Visibility vis;
  for (auto _ : state) {
    TrackPoints pts = p.pts;
    assignPointsToRegions(frame0, p.mask, p.sk, vis, pts);
    benchmark::DoNotOptimize(pts.visBone.data());
  }
}
BENCHMARK(BM_AssignPointsToRegions)->Unit(benchmark::kMillisecond);

}  // namespace
