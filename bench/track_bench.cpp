// Speed of stage 6 (skeleton tracking): cost per frame of SkeletonTracker::step
// for --tracker fast and best on a generated 512x512 clip (textured body and a
// limb that turns about its parent), and the one-off setup cost.
#include <benchmark/benchmark.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sketchanim/track.h"

namespace {

using namespace sketchanim;

struct Clip {
  std::vector<cv::Mat> frames;
  cv::Mat mask;
  Skeleton skel;
};

const Clip& clip() {
  static const Clip c = [] {
    Clip c;
    const cv::Size size(512, 512);
    cv::RNG rng(5);
    cv::Mat tex(size, CV_8UC3);
    rng.fill(tex, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(255));
    cv::GaussianBlur(tex, tex, cv::Size(0, 0), 3);
    cv::normalize(tex, tex, 20, 235, cv::NORM_MINMAX);
    cv::Mat body = cv::Mat::zeros(size, CV_8UC1), limb = cv::Mat::zeros(size, CV_8UC1);
    cv::rectangle(body, cv::Rect(160, 140, 90, 240), 255, cv::FILLED);
    cv::rectangle(limb, cv::Rect(205, 150, 190, 40), 255, cv::FILLED);
    cv::bitwise_or(body, limb, c.mask);
    c.skel.joints.resize(4, 2);
    c.skel.joints << 205, 370, 205, 170, 300, 170, 380, 170;
    c.skel.bones.resize(3, 2);
    c.skel.bones << 0, 1, 1, 2, 2, 3;
    c.skel.names = {"pelvis", "neck", "elbow", "hand"};
    c.skel.depth.assign(4, std::nullopt);
    for (int f = 0; f < 40; ++f) {
      cv::Mat frame(size, CV_8UC3, cv::Scalar(230, 230, 230));
      cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 1.5 * f, 0, 1, 0.5 * f);
      cv::Mat rot = cv::getRotationMatrix2D(cv::Point2f(205, 170), 1.2 * f, 1.0);
      rot.at<double>(0, 2) += 1.5 * f;
      rot.at<double>(1, 2) += 0.5 * f;
      for (auto [m, a] : {std::pair{body, shift}, std::pair{limb, rot}}) {
        cv::Mat t, k;
        cv::warpAffine(tex, t, a, size);
        cv::warpAffine(m, k, a, size);
        t.copyTo(frame, k);
      }
      c.frames.push_back(frame);
    }
    return c;
  }();
  return c;
}

void BM_TrackStep(benchmark::State& state) {
  const Clip& c = clip();
  TrackOptions o;
  o.mode = state.range(0) == 0 ? TrackerMode::Fast : TrackerMode::Best;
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
  state.SetLabel(trackerModeName(o.mode));
}
BENCHMARK(BM_TrackStep)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_TrackSetup(benchmark::State& state) {
  const Clip& c = clip();
  TrackOptions o;
  o.mode = state.range(0) == 0 ? TrackerMode::Fast : TrackerMode::Best;
  for (auto _ : state) {
    SkeletonTracker tracker(c.skel, c.frames[0], c.mask, o);
    benchmark::DoNotOptimize(&tracker);
  }
  state.SetLabel(trackerModeName(o.mode));
}
BENCHMARK(BM_TrackSetup)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
