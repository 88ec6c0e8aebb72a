// The whole pipeline in process (synthetic sketch, video and skeleton ->
// segmentation, mapping, tracking, mesh, weights, skinning, rendering), for
// valgrind memcheck (ctest -L valgrind). It links no image or video codec
// library: valgrind cannot run a program that loads OpenCV's imgcodecs on
// this machine (libhwy's start-up executes rdtscp, which the virtual CPU does
// not announce, so valgrind stops with SIGILL before main), and file I/O has
// its own tests and fuzz targets. Exit code 0 when every frame was rendered
// and shows the drawing.
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "sketchanim/pipeline/pipeline.h"
#include "sketchanim/eval/synth.h"

int main() {
  using namespace sketchanim;
  SynthOptions so;
  so.seed = 3;
  so.kind = SynthKind::Biped;
  so.motion = SynthMotion::Wave;
  so.frames = 6;
  so.videoWidth = 160;
  so.videoHeight = 160;
  so.fps = 10;
  so.sketchSide = 200;
  so.background = 1;
  so.transparentSketch = false;
  so.motionBlur = false;
  SynthCase c = makeSynthCase(so);
  std::vector<cv::Mat> frames = renderSynthFramesBgr(c);
  PipelineInput in;
  in.sketch = c.sketch;
  in.sketchHasAlpha = c.sketchTransparent;
  in.videoSkeleton = c.videoSkeleton;
  MemoryFrameSource src(frames, c.fps);
  PipelineOptions opt;
  opt.size = 128;
  int rendered = 0, blank = 0;
  PipelineResult r = animate(in, src, opt, [](int, int, double) {}, [&](const cv::Mat& f, int) {
    ++rendered;
    cv::Mat alpha;
    cv::extractChannel(f, alpha, 3);
    if (cv::countNonZero(alpha) < 200) ++blank;
  });
  std::printf("%d frames rendered (%d blank), mesh of %d vertices, %zu warnings\n", rendered, blank,
              static_cast<int>(r.mesh.V.rows()), r.warnings.size());
  return rendered == c.frames && blank == 0 ? 0 : 1;
}
