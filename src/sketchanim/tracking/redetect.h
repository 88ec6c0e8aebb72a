// Whole-skeleton re-detection, for when tracking is lost: frame 0's
// character (its points' region, masked) is matched over the whole frame at
// a coarse scale, turned over a range of rotations (masked template matching
// on the squared difference); the best placement warps frame 0 for a
// forward-backward Lucas-Kanade re-match of every point.
//
// Coordinates: work pixels, x right, y down.
#pragma once
#include <algorithm>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "sketchanim/tracking/point_set.h"
#include "sketchanim/tracking/track_state.h"

namespace sketchanim::tracking {

/// Where the search put frame 0's character: q = R p + t, and per point
/// where it re-matched (alive) or the placement put it.
struct Redetection {
  Mat2 R = Mat2::Identity();
  Vec2 t = Vec2::Zero();
  std::vector<cv::Point2f> at;
  std::vector<unsigned char> matched;
  int matches = 0;  ///< matched points (their grey values agree with frame 0's)
};

/// The search in `gray` for the points of gray0 (both CV_8UC1, work size),
/// over +-60 degrees in steps of stepDegrees; nothing for fewer than 20
/// points or a character too small to search for.
std::optional<Redetection> findCharacter(const cv::Mat& gray0, const cv::Mat& gray, const TrackPoints& pts,
                                         double stepDegrees, float fbThreshold);

/// Back-off of the re-detection: failed searches wait 1, 2, 4 .. maxWait
/// frames before the next, so a clip whose points merely look lost does not
/// pay for a search every frame.
class RedetectBackoff {
 public:
  explicit RedetectBackoff(int maxWait = 1) : maxWait_(maxWait) {}
  /// Whether a lost frame may search now.
  bool due(int frame) const { return frame >= next_; }
  /// After a search at `frame`.
  void searched(int frame, bool adopted) {
    wait_ = adopted ? 1 : std::min(maxWait_, 2 * wait_);
    next_ = frame + (adopted ? 1 : wait_);
  }
  /// Tracking is fine again.
  void found() { wait_ = 1; }

 private:
  int maxWait_ = 1, wait_ = 1, next_ = 0;
};

}  // namespace sketchanim::tracking
