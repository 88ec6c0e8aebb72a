// Speed of the camera-motion estimate on a 512x512 cluttered synthetic frame:
// background corners of frame 0, and their motion into a frame moved by a
// small zoom, roll and pan.
#include <benchmark/benchmark.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sketchanim/vision/camera_motion.h"
#include "sketchanim/eval/synth.h"

namespace {

using namespace sketchanim;

struct CameraBenchFrames {
  cv::Mat g0, g1, allowed;
};

CameraBenchFrames cameraBenchFrames() {
  SynthOptions so;
  so.seed = 3;
  so.kind = SynthKind::Biped;
  so.videoWidth = 512;
  so.videoHeight = 512;
  so.frames = 4;
  so.background = 3;
  SynthCase c = makeSynthCase(so);
  CameraBenchFrames f;
  cv::cvtColor(renderSynthFrame(c, 0), f.g0, cv::COLOR_BGRA2GRAY);
  const double k = 1.03 * std::cos(2 * M_PI / 180), s = 1.03 * std::sin(2 * M_PI / 180);
  cv::Mat A = (cv::Mat_<double>(2, 3) << k, -s, 256 - k * 256 + s * 256 + 5, s, k, 256 - s * 256 - k * 256 - 3);
  cv::warpAffine(f.g0, f.g1, A, f.g0.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT101);
  f.allowed = cv::Mat(512, 512, CV_8UC1, cv::Scalar(255));
  f.allowed(cv::Rect(160, 100, 200, 320)).setTo(0);
  return f;
}

void BM_CameraCorners512(benchmark::State& state) {
  const CameraBenchFrames f = cameraBenchFrames();
  for (auto _ : state) benchmark::DoNotOptimize(backgroundCorners(f.g0, f.allowed).data());
}
BENCHMARK(BM_CameraCorners512)->Unit(benchmark::kMillisecond);

void BM_CameraMotion512(benchmark::State& state) {
  const CameraBenchFrames f = cameraBenchFrames();
  const std::vector<cv::Point2f> p0 = backgroundCorners(f.g0, f.allowed);
  for (auto _ : state) benchmark::DoNotOptimize(estimateCameraMotion(f.g0, p0, f.g1).inliers);
}
BENCHMARK(BM_CameraMotion512)->Unit(benchmark::kMillisecond);

}  // namespace
