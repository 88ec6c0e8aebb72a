// sketchanim synth: writes a synthetic case with ground truth (ARCHITECTURE.md
// "Synthetic ground truth"): sketch.png, sketch_skeleton.json, video.mp4,
// video_skeleton.json, tracks.json, frame_mask.png, sketch_mask.png and
// case.json (parameters and the sketch driven by the true motion).
// --contact-sheet PNG instead writes a picture of 6 cases (2 per kind).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <string>

#include "cli/command.h"
#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"
#include "sketchanim/io/image_io.h"
#include "sketchanim/core/skeleton.h"
#include "sketchanim/eval/synth.h"
#include "sketchanim/core/tracks.h"
#include "sketchanim/io/video_io.h"
#include "sketchanim/io/json_files.h"

namespace sketchanim::app {
namespace {

namespace fs = std::filesystem;

void writeSynthCase(const std::string& dir, const SynthCase& c, Context& ctx) {
  fs::path d(dir);
  writePng((d / "sketch.png").string(), c.sketch);
  writePng((d / "sketch_mask.png").string(), c.sketchMask);
  writeSkeleton((d / "sketch_skeleton.json").string(), c.sketchSkeleton);
  writeSkeleton((d / "video_skeleton.json").string(), c.videoSkeleton);
  writeTracks((d / "tracks.json").string(), c.tracks);
  writePng((d / "frame_mask.png").string(), c.frameMask);
  writeTextFileAtomic((d / "case.json").string(), synthCaseJson(c));
  VideoWriteOptions vo;
  vo.fps = c.fps;
  VideoWriter writer((d / "video.mp4").string(), c.width, c.height, vo);
  for (int f = 0; f < c.frames; ++f) {
    writer.write(renderSynthFrame(c, f));
    ctx.progress("synth video", static_cast<double>(f + 1) / c.frames);
  }
  writer.close();
  ctx.endProgress();
}

cv::Mat fitHeight(const cv::Mat& bgr, int h) {
  cv::Mat out;
  double s = static_cast<double>(h) / bgr.rows;
  cv::resize(bgr, out, cv::Size(std::max(1, static_cast<int>(bgr.cols * s + 0.5)), h), 0, 0, cv::INTER_AREA);
  return out;
}

void label(cv::Mat& img, const std::string& text) {
  cv::putText(img, text, cv::Point(6, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 3, cv::LINE_AA);
  cv::putText(img, text, cv::Point(6, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
}

// One row per case: sketch + truth skeleton | frame 0 + video skeleton | a
// later frame + true tracks (hidden joints as red squares).
void writeContactSheet(const std::string& path, std::uint64_t seed, Context& ctx) {
  const int rowH = 260;
  std::vector<cv::Mat> rows;
  const SynthKind kinds[3] = {SynthKind::Biped, SynthKind::Quadruped, SynthKind::Inanimate};
  int done = 0;
  for (SynthKind k : kinds) {
    for (int i = 0; i < 2; ++i) {
      SynthOptions o;
      o.seed = seed + i;
      o.kind = k;
      if (k == SynthKind::Inanimate) o.inanimateVariant = i == 0 ? "lamp" : "tree";  // plant: see --variant
      SynthCase c = makeSynthCase(o);
      int later = (c.frames * 2) / 3;
      cv::Mat a = fitHeight(drawSkeletonOverlay(c.sketch, c.sketchSkeleton.joints, c.sketchSkeleton.bones), rowH);
      cv::Mat b = fitHeight(drawSkeletonOverlay(renderSynthFrame(c, 0), c.videoSkeleton.joints, c.videoSkeleton.bones,
                                                c.tracks.visible[0]),
                            rowH);
      cv::Mat cc = fitHeight(drawSkeletonOverlay(renderSynthFrame(c, later), c.tracks.positions[later],
                                                 c.videoSkeleton.bones, c.tracks.visible[later], cv::Scalar(220, 120, 30)),
                             rowH);
      label(a, "seed " + std::to_string(o.seed) + " " + c.variant + " sketch");
      label(b, synthMotionName(c.motion) + " frame 0 " + std::to_string(c.width) + "x" + std::to_string(c.height));
      label(cc, "frame " + std::to_string(later) + "/" + std::to_string(c.frames));
      cv::Mat row;
      cv::hconcat(std::vector<cv::Mat>{a, cv::Mat(rowH, 4, CV_8UC3, cv::Scalar(90, 90, 90)), b,
                                       cv::Mat(rowH, 4, CV_8UC3, cv::Scalar(90, 90, 90)), cc},
                  row);
      rows.push_back(row);
      ctx.progress("contact sheet", ++done / 6.0);
    }
  }
  int width = 0;
  for (auto& r : rows) width = std::max(width, r.cols);
  cv::Mat sheet(0, width, CV_8UC3);
  for (auto& r : rows) {
    cv::Mat padded(rowH + 4, width, CV_8UC3, cv::Scalar(90, 90, 90));
    r.copyTo(padded(cv::Rect(0, 0, r.cols, rowH)));
    sheet.push_back(padded);
  }
  ctx.endProgress();
  writePng(path, sheet);
}

Registrar reg("synth", "Write a synthetic case with ground truth (sketch, video, skeletons, tracks, masks)", 80,
              [](CLI::App& sub, Context& ctx) -> Action {
                auto out = std::make_shared<std::string>();
                auto seed = std::make_shared<std::uint64_t>(1);
                auto kind = std::make_shared<std::string>("biped");
                auto motion = std::make_shared<std::string>();
                auto variant = std::make_shared<std::string>();
                auto frames = std::make_shared<int>(0);
                auto width = std::make_shared<int>(0);
                auto height = std::make_shared<int>(0);
                auto fps = std::make_shared<double>(0);
                auto sheet = std::make_shared<std::string>();
                sub.add_option("--out", *out, "Output folder (created if missing)");
                sub.add_option("--seed", *seed, "Random seed (same seed, same files)")->capture_default_str();
                sub.add_option("--kind", *kind, "biped, quadruped or inanimate")
                    ->check(CLI::IsMember({"biped", "quadruped", "inanimate"}))
                    ->capture_default_str();
                sub.add_option("--motion", *motion, "walk, trot, wave, jump or sway (must suit the kind)")
                    ->check(CLI::IsMember({"walk", "trot", "wave", "jump", "sway"}));
                sub.add_option("--variant", *variant, "inanimate variant: lamp, tree or plant")
                    ->check(CLI::IsMember({"lamp", "tree", "plant"}));
                sub.add_option("--frames", *frames, "Number of video frames (default from the seed, 24..120)")
                    ->check(CLI::Range(2, 10000));
                sub.add_option("--width", *width, "Video width (default from the seed, 256..720)")->check(CLI::Range(64, 2048));
                sub.add_option("--height", *height, "Video height (default from the seed, 256..720)")->check(CLI::Range(64, 2048));
                sub.add_option("--fps", *fps, "Video frame rate (default from the seed, 10..30)")->check(CLI::Range(1.0, 240.0));
                sub.add_option("--contact-sheet", *sheet,
                               "Instead of a case, write a PNG picture of 6 cases (2 per kind, seeds from --seed)");
                return [=, &ctx]() -> int {
                  if (!sheet->empty()) {
                    checkOutputPath(*sheet, {});
                    writeContactSheet(*sheet, *seed, ctx);
                    return 0;
                  }
                  if (out->empty()) {
                    std::fprintf(stderr, "error: synth needs --out DIR (or --contact-sheet PNG)\n");
                    return 2;
                  }
                  std::string outDir = *out;
                  while (outDir.size() > 1 && outDir.back() == '/') outDir.pop_back();
                  fs::path dir(outDir);
                  std::error_code ec;
                  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
                    throw inputError(*out, "exists and is not a directory");
                  // A new folder is made under a temporary name and renamed
                  // when every file is written, so a failure (disk full)
                  // leaves no half case behind; an existing folder gets each
                  // file atomically.
                  std::unique_ptr<AtomicOutput> staging;
                  std::string target = dir.string();
                  if (!fs::exists(dir, ec)) {
                    if (dir.has_parent_path()) fs::create_directories(dir.parent_path(), ec);
                    if (ec) throw inputError(*out, "cannot create the folder: " + ec.message());
                    staging = std::make_unique<AtomicOutput>(dir.string(), OutputKind::Folder);
                    target = staging->tempPath();
                  }
                  SynthOptions o;
                  o.seed = *seed;
                  o.kind = parseSynthKind(*kind);
                  if (!motion->empty()) {
                    static const std::pair<const char*, SynthMotion> ms[] = {
                        {"walk", SynthMotion::Walk}, {"trot", SynthMotion::Trot}, {"wave", SynthMotion::Wave},
                        {"jump", SynthMotion::Jump}, {"sway", SynthMotion::Sway}};
                    for (auto& [n, m] : ms)
                      if (*motion == n) o.motion = m;
                  }
                  if (!variant->empty()) o.inanimateVariant = *variant;
                  if (*frames > 0) o.frames = *frames;
                  if (*width > 0) o.videoWidth = *width;
                  if (*height > 0) o.videoHeight = *height;
                  if (*fps > 0) o.fps = *fps;
                  SynthCase c;
                  try {
                    c = makeSynthCase(o);
                  } catch (const std::invalid_argument& e) {
                    throw InputError(std::string("synth: ") + e.what());
                  }
                  try {
                    writeSynthCase(target, c, ctx);
                  } catch (const InputError& e) {
                    // Name the folder the user asked for, not the temporary one.
                    std::string m = e.what();
                    if (staging && m.rfind(target, 0) == 0) m = dir.string() + m.substr(target.size());
                    throw InputError(m);
                  }
                  if (staging) staging->commit();
                  ctx.info("wrote " + dir.string() + ": " + c.variant + " " + synthMotionName(c.motion) + ", " +
                           std::to_string(c.frames) + " frames " + std::to_string(c.width) + "x" +
                           std::to_string(c.height));
                  return 0;
                };
              });

}  // namespace
}  // namespace sketchanim::app
