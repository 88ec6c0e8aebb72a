// The studio's vocabulary of jobs and videos: what a job does, where it is in
// its life, where the project's video is. Each enum has its name in the API
// (docs/studio-api.md; the page web/app.js reads them) and the enum with a
// name, in the shape of core/stage.h: `jobKindName` / `jobKindFromName`, ...
#pragma once
#include <array>
#include <optional>
#include <string_view>

namespace sketchanim::app::studio {

/// What a job runs: the subcommand of our own binary of the same name.
enum class JobKind {
  Frames,   ///< decodes the uploaded video to the scrubber's frames
  Map,      ///< maps the video skeleton onto the sketch
  Animate,  ///< the whole pipeline: the animation and the other results
};

/// A job's life: queued -> running -> done or failed (a queued job may fail
/// without running: cancelled, or the server stopping).
enum class JobState { Queued, Running, Done, Failed };

/// The project's video: its frames job queued, running, done (ready) or
/// failed. None until a video is uploaded; the project's "video" is null
/// then, so that name is never sent.
enum class VideoState { None, Queued, Running, Ready, Failed };

inline constexpr std::array<JobKind, 3> kJobKinds{JobKind::Frames, JobKind::Map, JobKind::Animate};
inline constexpr std::array<JobState, 4> kJobStates{JobState::Queued, JobState::Running, JobState::Done,
                                                    JobState::Failed};
inline constexpr std::array<VideoState, 5> kVideoStates{VideoState::None, VideoState::Queued, VideoState::Running,
                                                        VideoState::Ready, VideoState::Failed};

/// "frames", "map", "animate".
constexpr std::string_view jobKindName(JobKind k) {
  switch (k) {
    case JobKind::Frames: return "frames";
    case JobKind::Map: return "map";
    case JobKind::Animate: return "animate";
  }
  return "";
}

/// "queued", "running", "done", "failed".
constexpr std::string_view jobStateName(JobState s) {
  switch (s) {
    case JobState::Queued: return "queued";
    case JobState::Running: return "running";
    case JobState::Done: return "done";
    case JobState::Failed: return "failed";
  }
  return "";
}

/// "none", "queued", "running", "ready", "failed".
constexpr std::string_view videoStateName(VideoState s) {
  switch (s) {
    case VideoState::None: return "none";
    case VideoState::Queued: return "queued";
    case VideoState::Running: return "running";
    case VideoState::Ready: return "ready";
    case VideoState::Failed: return "failed";
  }
  return "";
}

namespace detail {
/// The member of `all` whose name (by `nameOf`) is `name`, if any.
template <class E, std::size_t N>
constexpr std::optional<E> fromName(const std::array<E, N>& all, std::string_view (*nameOf)(E),
                                    std::string_view name) {
  for (E e : all)
    if (nameOf(e) == name) return e;
  return std::nullopt;
}
}  // namespace detail

/// The job kind with this name, if any.
constexpr std::optional<JobKind> jobKindFromName(std::string_view name) {
  return detail::fromName(kJobKinds, jobKindName, name);
}

/// The job state with this name, if any.
constexpr std::optional<JobState> jobStateFromName(std::string_view name) {
  return detail::fromName(kJobStates, jobStateName, name);
}

/// The video state with this name, if any.
constexpr std::optional<VideoState> videoStateFromName(std::string_view name) {
  return detail::fromName(kVideoStates, videoStateName, name);
}

}  // namespace sketchanim::app::studio
