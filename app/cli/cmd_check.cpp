// sketchanim check FILE [--video V | --image I]: validate a skeleton or tracks file.
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/command.h"
#include "sketchanim/core/error.h"
#include "sketchanim/core/json_input.h"
#include "sketchanim/io/fs_util.h"
#include "sketchanim/io/image_io.h"
#include "sketchanim/core/skeleton.h"
#include "sketchanim/core/tracks.h"
#include "sketchanim/io/video_io.h"

namespace sketchanim::app {
namespace {

struct CheckArgs {
  std::string file, video, image;
};

void printSkeletonSummary(const std::string& file, const Skeleton& s) {
  int root = chooseRoot(s);
  TreeOrder t = bfsOrder(s, root);
  std::printf("%s: skeleton, %d joints, %d bones, root %d (%s)\n", file.c_str(), s.jointCount(),
              s.boneCount(), root, s.names[root].c_str());
  std::printf("bfs order:");
  for (int j : t.order) std::printf(" %d", j);
  std::printf("\n%-5s %-16s %10s %10s %6s %6s\n", "joint", "name", "x", "y", "parent", "depth");
  for (int j = 0; j < s.jointCount(); ++j)
    std::printf("%-5d %-16s %10.2f %10.2f %6d %6d\n", j, s.names[j].c_str(), s.joints(j, 0),
                s.joints(j, 1), t.parent[j], t.depth[j]);
}

void checkTracksAgainstSize(const std::string& file, const Tracks& t, int w, int h,
                            const std::string& against) {
  if (t.width != w || t.height != h)
    throw inputError(file, "tracks are for a " + std::to_string(t.width) + "x" + std::to_string(t.height) +
                               " video but " + against + " is " + std::to_string(w) + "x" +
                               std::to_string(h));
}

int runCheck(const CheckArgs& a) {
  std::string text = readTextFile(a.file, 256u << 20);
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) throw inputError(a.file, "file is empty");
  if (const std::string p = jsonNestingProblem(text); !p.empty()) throw inputError(a.file, "not valid JSON (" + p + ")");
  bool isTracks = false;
  try {
    auto doc = nlohmann::json::parse(text);
    isTracks = doc.is_object() && doc.contains("positions");
  } catch (const nlohmann::json::exception&) {
    // parseSkeletonJson reports the syntax error with the file name.
  }
  int w = 0, h = 0, frames = -1;
  std::string against;
  if (!a.video.empty()) {
    VideoReader reader(a.video);
    w = reader.info().width;
    h = reader.info().height;
    frames = reader.info().frameCount;
    against = a.video;
    if (!reader.info().warning.empty()) std::fprintf(stderr, "warning: %s: %s\n", a.video.c_str(), reader.info().warning.c_str());
  } else if (!a.image.empty()) {
    LoadedImage img = loadImage(a.image);
    w = img.bgra.cols;
    h = img.bgra.rows;
    against = a.image;
  }
  if (isTracks) {
    Tracks t = parseTracksJson(text, a.file);
    if (w > 0) checkTracksAgainstSize(a.file, t, w, h, against);
    if (frames >= 0 && frames != t.frameCount())
      throw inputError(a.file, "tracks have " + std::to_string(t.frameCount()) + " frames but " + a.video +
                                   " has " + std::to_string(frames));
    for (int f = 0; f < t.frameCount() && w > 0; ++f)
      for (int j = 0; j < t.jointCount(); ++j) {
        double x = t.positions[f](j, 0), y = t.positions[f](j, 1);
        if (x < 0 || y < 0 || x > w || y > h)
          throw inputError(a.file, "frame " + std::to_string(f) + " joint " + std::to_string(j) + " (" +
                                       t.joints[j] + ") is outside the " + std::to_string(w) + "x" +
                                       std::to_string(h) + " frame of " + against);
      }
    int hiddenAny = 0;
    for (int j = 0; j < t.jointCount(); ++j) {
      for (int f = 0; f < t.frameCount(); ++f)
        if (!t.visible[f][j]) {
          ++hiddenAny;
          break;
        }
    }
    std::printf("%s: tracks, %d frames, %d joints, %dx%d at %g fps, %d joints hidden in some frame\n",
                a.file.c_str(), t.frameCount(), t.jointCount(), t.width, t.height, t.fps, hiddenAny);
    return 0;
  }
  Skeleton s = parseSkeletonJson(text, a.file);
  for (const auto& w : skeletonWarnings(s)) std::fprintf(stderr, "warning: %s: %s\n", a.file.c_str(), w.c_str());
  if (w > 0) {
    if (std::string p = jointOutsideImage(s, w, h); !p.empty())
      throw inputError(a.file, p + " of " + against);
  }
  printSkeletonSummary(a.file, s);
  return 0;
}

Registrar reg("check", "Validate a skeleton or tracks file and print a summary", 20,
              [](CLI::App& sub, Context&) -> Action {
                auto a = std::make_shared<CheckArgs>();
                sub.add_option("FILE", a->file, "Skeleton or tracks JSON file")->required();
                auto* v = sub.add_option("--video", a->video, "Check joints against this video's frame size");
                auto* i = sub.add_option("--image", a->image, "Check joints against this image's size");
                v->excludes(i);
                return [a] { return runCheck(*a); };
              });

}  // namespace
}  // namespace sketchanim::app
