// Speed of segmentation and boundary tracing on drawn test pictures
// (a 800x600 and a 2500x2500 sketch on uneven paper, a 512x512 frame on
// clutter alone and with 10 frames of a still camera, a synthetic case).
#include <benchmark/benchmark.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sketchanim/geometry/contour.h"
#include "sketchanim/segment/segment.h"
#include "sketchanim/eval/synth.h"

namespace {

using namespace sketchanim;

cv::Mat benchSketch(double scale = 1) {
  const int w = 800, h = 600;
  cv::Mat img(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      auto v = cv::saturate_cast<uchar>(250 - 60.0 * x / w - 20.0 * y / h);
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(v, v, v);
    }
  cv::Mat noise(h, w, CV_8UC3);
  cv::RNG rng(1);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 10);
  img -= noise;
  cv::ellipse(img, {400, 330}, {120, 170}, 0, 0, 360, cv::Scalar(60, 140, 230), cv::FILLED, cv::LINE_AA);
  cv::ellipse(img, {400, 330}, {120, 170}, 0, 0, 360, cv::Scalar(50, 50, 50), 6, cv::LINE_AA);
  cv::circle(img, {400, 110}, 60, cv::Scalar(50, 50, 50), 6, cv::LINE_AA);
  cv::line(img, {300, 280}, {120, 200}, cv::Scalar(40, 40, 200), 16, cv::LINE_AA);
  cv::line(img, {500, 280}, {680, 200}, cv::Scalar(40, 40, 200), 16, cv::LINE_AA);
  if (scale != 1) cv::resize(img, img, cv::Size(), scale, scale, cv::INTER_CUBIC);
  return img;
}

void BM_SegmentSketchPaper(benchmark::State& state) {
  cv::Mat img = benchSketch();
  for (auto _ : state) benchmark::DoNotOptimize(segmentSketch(img, false).mask.data);
}
BENCHMARK(BM_SegmentSketchPaper)->Unit(benchmark::kMillisecond);

// Issue 4 item 7: a 2500x2500 sketch (the drawing above scaled up, on a square page).
void BM_SegmentSketch2500(benchmark::State& state) {
  cv::Mat img(2500, 2500, CV_8UC3, cv::Scalar(245, 245, 245));
  cv::Mat drawing = benchSketch(2500.0 / 800.0);
  drawing(cv::Rect(0, 0, 2500, 1875)).copyTo(img(cv::Rect(0, 312, 2500, 1875)));
  for (auto _ : state) benchmark::DoNotOptimize(segmentSketch(img, false).mask.data);
}
BENCHMARK(BM_SegmentSketch2500)->Unit(benchmark::kMillisecond);

void BM_SegmentFrameGrabCut(benchmark::State& state) {
  const int n = 512;
  cv::Mat img(n, n, CV_8UC3);
  cv::RNG rng(2);
  rng.fill(img, cv::RNG::UNIFORM, 60, 200);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 3);
  cv::rectangle(img, cv::Rect(200, 150, 110, 200), cv::Scalar(200, 60, 40), cv::FILLED);
  cv::circle(img, {255, 110}, 40, cv::Scalar(120, 170, 230), cv::FILLED);
  Skeleton s;
  s.joints.resize(3, 2);
  s.joints << 255, 110, 255, 160, 255, 340;
  s.bones.resize(2, 2);
  s.bones << 0, 1, 1, 2;
  s.names = {"head", "neck", "pelvis"};
  for (auto _ : state) benchmark::DoNotOptimize(segmentFrame(img, s).mask.data);
}
BENCHMARK(BM_SegmentFrameGrabCut)->Unit(benchmark::kMillisecond);

// Issue 4 item 7: a 512x512 frame with a still camera (10 sampled frames of
// a synthetic biped on cluttered shapes): median, GrabCut, skeleton prior, matting.
void BM_SegmentFrame512StillCamera(benchmark::State& state) {
  SynthOptions so;
  so.seed = 3;
  so.kind = SynthKind::Biped;
  so.videoWidth = 512;
  so.videoHeight = 512;
  so.frames = 30;
  so.background = 3;
  SynthCase c = makeSynthCase(so);
  std::vector<cv::Mat> frames = renderSynthFramesBgr(c, 3);
  for (auto _ : state) benchmark::DoNotOptimize(segmentFrame(frames[0], c.videoSkeleton, frames).mask.data);
}
BENCHMARK(BM_SegmentFrame512StillCamera)->Unit(benchmark::kMillisecond);

void BM_TraceBoundary(benchmark::State& state) {
  cv::Mat mask = segmentSketch(benchSketch(), false).mask;
  for (auto _ : state) benchmark::DoNotOptimize(traceBoundary(mask).polygon.data());
}
BENCHMARK(BM_TraceBoundary)->Unit(benchmark::kMillisecond);

}  // namespace
