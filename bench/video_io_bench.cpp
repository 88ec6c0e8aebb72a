// Video I/O speed: decoding MP4 / GIF clips and encoding MP4 / GIF / WebM.
// The input clips are generated once per run into /tmp/sketchanim_bench_io.
// Counter "frames/s": frames decoded or encoded per second of wall time
// (ffmpeg and OpenCV decode on other threads/processes, so CPU time of the
// benchmark thread would flatter them).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "sketchanim/io/video_io.h"

namespace {
namespace fs = std::filesystem;
using namespace sketchanim;

constexpr int kBenchFrames = 48;

/// A moving sketch-like frame: white paper, a dark ring and a coloured disc
/// that move with t, anti-aliased edges.
cv::Mat benchFrame(int i, int size) {
  cv::Mat f(size, size, CV_8UC4, cv::Scalar(255, 255, 255, 255));
  double t = i * 0.15;
  cv::Point c(int(size / 2 + size / 4 * std::cos(t)), int(size / 2 + size / 5 * std::sin(t)));
  cv::circle(f, c, size / 6, cv::Scalar(40, 40, 40, 255), std::max(1, size / 64), cv::LINE_AA);
  cv::circle(f, cv::Point(size - c.x, c.y), size / 10, cv::Scalar(30, 140, 230, 255), cv::FILLED, cv::LINE_AA);
  cv::line(f, cv::Point(0, size / 3), cv::Point(size, size / 3 + i % 20), cv::Scalar(90, 60, 20, 255), 2, cv::LINE_AA);
  return f;
}

fs::path benchDir() {
  fs::path d = fs::temp_directory_path() / "sketchanim_bench_io";
  fs::create_directories(d);
  return d;
}

/// Writes the clip once per process (the name carries the pid so parallel
/// runs do not share half-written files).
std::string clip(const std::string& ext, int size) {
  fs::path p = benchDir() / ("clip_" + std::to_string(size) + "_" + std::to_string(::getpid()) + "." + ext);
  if (!fs::exists(p)) {
    VideoWriter w(p.string(), size, size);
    for (int i = 0; i < kBenchFrames; ++i) w.write(benchFrame(i, size));
    w.close();
  }
  return p.string();
}

void decode(benchmark::State& state, const std::string& path) {
  long frames = 0;
  cv::Mat bgr;
  for (auto _ : state) {
    VideoReader r(path);
    while (r.read(bgr)) ++frames;
    benchmark::DoNotOptimize(bgr.data);
  }
  state.counters["frames/s"] = benchmark::Counter(double(frames), benchmark::Counter::kIsRate);
}

void BM_DecodeMp4_256(benchmark::State& state) {
  if (findProgram("ffmpeg").empty()) return state.SkipWithError("ffmpeg not installed");
  decode(state, clip("mp4", 256));
}
BENCHMARK(BM_DecodeMp4_256)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DecodeMp4_512(benchmark::State& state) {
  if (findProgram("ffmpeg").empty()) return state.SkipWithError("ffmpeg not installed");
  decode(state, clip("mp4", 512));
}
BENCHMARK(BM_DecodeMp4_512)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DecodeGif_256(benchmark::State& state) { decode(state, clip("gif", 256)); }
BENCHMARK(BM_DecodeGif_256)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DecodeGif_512(benchmark::State& state) { decode(state, clip("gif", 512)); }
BENCHMARK(BM_DecodeGif_512)->Unit(benchmark::kMillisecond)->UseRealTime();

void encode(benchmark::State& state, const std::string& ext, int size) {
  std::vector<cv::Mat> frames;
  for (int i = 0; i < kBenchFrames; ++i) frames.push_back(benchFrame(i, size));
  std::string out = (benchDir() / ("out_" + std::to_string(::getpid()) + "." + ext)).string();
  long n = 0;
  for (auto _ : state) {
    VideoWriter w(out, size, size);
    for (const auto& f : frames) w.write(f);
    w.close();
    n += kBenchFrames;
  }
  fs::remove(out);
  state.counters["frames/s"] = benchmark::Counter(double(n), benchmark::Counter::kIsRate);
}

void BM_EncodeMp4_256(benchmark::State& state) {
  if (findProgram("ffmpeg").empty()) return state.SkipWithError("ffmpeg not installed");
  encode(state, "mp4", 256);
}
BENCHMARK(BM_EncodeMp4_256)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_EncodeMp4_512(benchmark::State& state) {
  if (findProgram("ffmpeg").empty()) return state.SkipWithError("ffmpeg not installed");
  encode(state, "mp4", 512);
}
BENCHMARK(BM_EncodeMp4_512)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_EncodeGif_256(benchmark::State& state) { encode(state, "gif", 256); }
BENCHMARK(BM_EncodeGif_256)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_EncodeGif_512(benchmark::State& state) { encode(state, "gif", 512); }
BENCHMARK(BM_EncodeGif_512)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_EncodeWebm_256(benchmark::State& state) {
  if (findProgram("ffmpeg").empty()) return state.SkipWithError("ffmpeg not installed");
  encode(state, "webm", 256);
}
BENCHMARK(BM_EncodeWebm_256)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
