// sketchanim demo [--out DIR]: the embedded default. Makes a sketch, a video
// and a skeleton in-process with the synthetic generator, animates the sketch
// with the video's motion and writes DIR/demo.mp4, DIR/demo.gif, the inputs
// it used and a report.
#include <filesystem>
#include <memory>
#include <opencv2/imgproc.hpp>

#include "cli/animate_run.h"
#include "cli/command.h"
#include "sketchanim/core/error.h"
#include "sketchanim/io/fs_util.h"
#include "sketchanim/io/image_io.h"
#include "sketchanim/debug/overlay.h"
#include "sketchanim/eval/synth.h"
#include "sketchanim/io/video_io.h"
#include "sketchanim/io/json_files.h"

namespace sketchanim::app {
namespace {
namespace fs = std::filesystem;

struct DemoArgs {
  std::string out = "sketchanim-demo";
  std::string kind = "biped";
  std::string tracker = "best";
  unsigned long long seed = 1;
};

int runDemo(const DemoArgs& a, Context& ctx) {
  std::error_code ec;
  if (fs::exists(a.out, ec) && !fs::is_directory(a.out, ec))
    throw inputError(a.out, "exists and is not a folder");
  fs::create_directories(a.out, ec);
  if (!fs::is_directory(a.out, ec)) throw inputError(a.out, "cannot create the folder: " + ec.message());
  auto p = [&](const std::string& name) { return (fs::path(a.out) / name).string(); };

  ctx.info("making a synthetic " + a.kind + " case (seed " + std::to_string(a.seed) + ")");
  SynthOptions so;
  so.seed = a.seed;
  so.kind = parseSynthKind(a.kind);
  // A frontal first frame (limbs apart) makes the mapping easy to see.
  if (so.kind == SynthKind::Biped) so.motion = SynthMotion::Wave;
  so.frames = 48;
  so.videoWidth = 384;
  so.videoHeight = 384;
  so.fps = 16;
  so.sketchSide = 512;
  so.transparentSketch = false;
  // A plain gradient backdrop: frame segmentation on cluttered backgrounds is
  // still the weak stage (see the quality benchmark), and the demo should show
  // the method, not that weakness.
  so.background = 1;
  SynthCase c = makeSynthCase(so);

  // The inputs, so a user can rerun them through `animate`.
  writePng(p("sketch.png"), c.sketch);
  writeSkeleton(p("video_skeleton.json"), c.videoSkeleton);
  std::vector<cv::Mat> frames;
  {
    VideoWriteOptions wo;
    wo.fps = c.fps;
    wo.transparent = false;
    VideoWriter writer(p("video.mp4"), c.width, c.height, wo);
    for (int f = 0; f < c.frames; ++f) {
      cv::Mat bgra = renderSynthFrame(c, f);
      writer.write(bgra);
      ctx.progress("make video", (f + 1.0) / c.frames);
    }
    writer.close();
  }
  ctx.endProgress();

  // Animate from the encoded video, exactly as `animate` would.
  PipelineInput in;
  in.sketch = c.sketch;
  in.sketchHasAlpha = c.sketchTransparent;
  in.videoSkeleton = c.videoSkeleton;
  ReaderSource video(p("video.mp4"));
  PipelineOptions opt = PipelineOptions::preset(a.tracker);
  opt.size = 480;
  AnimateFiles files;
  files.outs = {p("demo.mp4"), p("demo.gif")};
  files.report = p("report.json");
  files.contactSheet = p("demo_sheet.png");
  files.videoPath = p("video.mp4");
  files.backgroundGiven = true;  // white paper, like the sketch
  opt.transparent = false;
  PipelineResult r;
  try {
    r = runAnimation(in, video, opt, files, ctx);
  } catch (const PipelineInputError& e) {
    throw inputError("demo (synthetic " + a.kind + ", seed " + std::to_string(a.seed) + ")", e.what());
  }
  writeSkeleton(p("sketch_skeleton.json"), r.restSkeleton);

  // A picture of the inputs: the sketch with its mapped skeleton, the video's first frame with its skeleton.
  cv::Mat frame0 = renderSynthFrame(c, 0);
  writePng(p("inputs.png"),
           contactSheet({drawSkeleton(c.sketch, r.restSkeleton.joints, r.restSkeleton.bones),
                         drawSkeleton(frame0, c.videoSkeleton.joints, c.videoSkeleton.bones)},
                        2, 360, {"sketch + mapped skeleton", "video frame 0 + skeleton"}));
  double total = 0;
  for (const auto& t : r.timings) total += t.ms;
  std::printf("demo: wrote %s and %s (%d frames, %dx%d), inputs and report.json in %s (pipeline %.0f ms for %d frames)\n",
              p("demo.mp4").c_str(), p("demo.gif").c_str(), r.outputFrames, r.outputWidth, r.outputHeight,
              a.out.c_str(), total, r.tracks.frameCount());
  return 0;
}

Registrar reg("demo", "Make a sketch, a video and a skeleton in-process and animate them (no inputs needed)", 5,
              [](CLI::App& sub, Context& ctx) -> Action {
                auto a = std::make_shared<DemoArgs>();
                sub.add_option("--out", a->out, "Folder for demo.mp4, demo.gif, the inputs and the report")
                    ->capture_default_str();
                sub.add_option("--kind", a->kind, "biped, quadruped or inanimate")
                    ->check(CLI::IsMember({"biped", "quadruped", "inanimate"}))
                    ->capture_default_str();
                sub.add_option("--seed", a->seed, "Seed of the synthetic case")->capture_default_str();
                sub.add_option("--tracker", a->tracker, "best or fast")->check(CLI::IsMember({"best", "fast"}));
                return [a, &ctx] { return runDemo(*a, ctx); };
              });

}  // namespace
}  // namespace sketchanim::app
