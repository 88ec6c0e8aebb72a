// Tracks: per frame, per joint, a position and a visibility flag (the
// tracks JSON of ARCHITECTURE.md). Pixels, (x, y), y down.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

namespace sketchanim {

struct Tracks {
  int width = 0;   ///< video width in pixels
  int height = 0;  ///< video height in pixels
  double fps = 0;  ///< video frame rate
  std::vector<std::string> joints;          ///< #J joint names
  std::vector<Eigen::MatrixX2d> positions;  ///< #frames entries, each #J by 2
  std::vector<std::vector<bool>> visible;   ///< #frames entries, each #J flags

  int frameCount() const { return static_cast<int>(positions.size()); }
  int jointCount() const { return static_cast<int>(joints.size()); }
};

/// First rule the tracks break ("frame 3 has 14 positions, expected 15"), or "".
/// Rules: at least 1 frame and 1 joint; video.frames equals the number of
/// entries; every frame has #J finite positions and #J visibility flags;
/// fps > 0; width, height > 0.
std::string tracksProblem(const Tracks& t);

/// Parses and validates tracks JSON. Throws InputError("<source>: <problem>").
Tracks parseTracksJson(const std::string& text, const std::string& source);
/// The tracks as JSON text (one line per frame).
std::string tracksToJson(const Tracks& t);

}  // namespace sketchanim
