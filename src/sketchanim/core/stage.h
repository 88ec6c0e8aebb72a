// The pipeline's stages by name: one vocabulary for progress (the callback,
// --progress-file, the studio's job API and page) and for the report's timings.
#pragma once
#include <array>
#include <cstddef>
#include <optional>
#include <string_view>

namespace sketchanim {

/// The stages of `animate`, in the order they start.
enum class Stage {
  SegmentSketch,  ///< stage 1: the drawing's mask and boundary B_s
  SegmentFrame,   ///< stage 2: the character's mask on frame 0 and boundary B_v
  Map,            ///< stages 3-5, 7-8: shape matching, MVC, pose matching
  Track,          ///< stage 6: the video's skeleton through the clip
  Motion,         ///< stage 9: the motion transferred to the sketch (Eq. 3)
  Mesh,           ///< stage 11: the drawing's triangle mesh
  Weights,        ///< stage 12: bounded biharmonic weights
  Depth,          ///< stage 10: depth order of joints and vertices
  Skin,           ///< stage 13: LBS of every output frame
  Render,         ///< stage 14: the output frames rasterised
};

/// Each stage's name in files and APIs and a short label for people, in run order.
struct StageInfo {
  Stage stage;
  std::string_view name, label;
};
inline constexpr std::array<StageInfo, 10> kStageInfo{{
    {Stage::SegmentSketch, "segment_sketch", "drawing mask"},
    {Stage::SegmentFrame, "segment_frame", "frame mask"},
    {Stage::Map, "map", "map skeleton"},
    {Stage::Track, "track", "track"},
    {Stage::Motion, "motion", "motion"},
    {Stage::Mesh, "mesh", "mesh"},
    {Stage::Weights, "weights", "weights"},
    {Stage::Depth, "depth", "depth"},
    {Stage::Skin, "skin", "skin"},
    {Stage::Render, "render", "render"},
}};

/// The stages in run order.
inline constexpr std::array<Stage, 10> kStages = [] {
  std::array<Stage, 10> out{};
  for (std::size_t i = 0; i < kStageInfo.size(); ++i) out[i] = kStageInfo[i].stage;
  return out;
}();

/// The stage's name: "segment_sketch", "segment_frame", "map", "track", "motion",
/// "mesh", "weights", "depth", "skin", "render".
constexpr std::string_view stageName(Stage s) { return kStageInfo[static_cast<std::size_t>(s)].name; }

/// Its label for people ("drawing mask", "frame mask", "map skeleton", ...).
constexpr std::string_view stageLabel(Stage s) { return kStageInfo[static_cast<std::size_t>(s)].label; }

// The table lists the enum's members in their declared order.
static_assert([] {
  for (std::size_t i = 0; i < kStageInfo.size(); ++i)
    if (static_cast<std::size_t>(kStageInfo[i].stage) != i) return false;
  return true;
}());

/// The stage with this name, if any.
constexpr std::optional<Stage> stageFromName(std::string_view name) {
  for (Stage s : kStages)
    if (stageName(s) == name) return s;
  return std::nullopt;
}

}  // namespace sketchanim
