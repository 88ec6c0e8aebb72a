#include "sketchanim/tracking/track_options.h"

#include <cmath>
#include <stdexcept>

#include "sketchanim/core/error.h"
#include "sketchanim/core/option_check.h"

namespace sketchanim {

TrackerMode trackerModeFromString(const std::string& name) {
  if (name == "fast") return TrackerMode::Fast;
  if (name == "best") return TrackerMode::Best;
  throw InputError("--tracker: unknown tracker '" + name + "' (expected fast or best)");
}

const char* trackerModeName(TrackerMode mode) { return mode == TrackerMode::Fast ? "fast" : "best"; }

CameraMotionOptions TrackOptions::trackerCameraEstimate() {
  CameraMotionOptions o;
  o.maxCorners = 150;
  o.lkWindow = 15;
  o.lkLevels = 3;
  return o;
}

TrackOptions TrackOptions::best() { return TrackOptions{}; }

TrackOptions TrackOptions::fast() {
  TrackOptions o;
  o.mode = TrackerMode::Fast;
  o.points.maxPoints = 800;
  o.flow.rematchInterval = 4;
  // Measured worse with Lucas-Kanade's sparse points (docs/experiments/tracking.md).
  o.search.coarseShift = false;
  o.redetect.enabled = false;
  // Should it be turned on: a coarser search, backing off to 16 frames.
  o.redetect.stepDegrees = 15;
  o.redetect.maxWait = 16;
  return o;
}

TrackOptions TrackOptions::preset(TrackerMode mode) { return mode == TrackerMode::Fast ? fast() : best(); }

void TrackOptions::check() const {
  // Written so that NaN fails every test.
  const auto fail = [](const char* field, double v, const char* want) { throwBadOption("TrackOptions", field, v, want); };
  if (workMaxSide != 0 && workMaxSide < 32) fail("workMaxSide", workMaxSide, "0 (never downscale) or at least 32");
  if (points.maxPoints < 1) fail("points.maxPoints", points.maxPoints, "at least 1");
  if (!(points.bandRadius >= 0 && std::isfinite(points.bandRadius)))
    fail("points.bandRadius", points.bandRadius, "finite and >= 0 (0: automatic)");
  if (!(points.neighbourhoodRadius >= 0 && std::isfinite(points.neighbourhoodRadius)))
    fail("points.neighbourhoodRadius", points.neighbourhoodRadius, "finite and >= 0 (0: automatic)");
  if (!(flow.fbThreshold > 0 && std::isfinite(flow.fbThreshold))) fail("flow.fbThreshold", flow.fbThreshold, "finite and > 0");
  if (flow.rematchInterval < 1) fail("flow.rematchInterval", flow.rematchInterval, "at least 1");
  if (search.coarseShift && mode != TrackerMode::Best)
    throw std::invalid_argument(
        "TrackOptions::search.coarseShift must be off with mode fast (it is verified against the dense flow; "
        "TrackOptions::fast() turns it off)");
  if (!(visibility.regionWholeBoneRatio >= 0))
    fail("visibility.regionWholeBoneRatio", visibility.regionWholeBoneRatio, ">= 0 (0: off)");
  if (!(visibility.regionMaxReach >= 0)) fail("visibility.regionMaxReach", visibility.regionMaxReach, ">= 0 (0: off)");
  if (!(visibility.lostAgreeGrey > 0)) fail("visibility.lostAgreeGrey", visibility.lostAgreeGrey, "> 0");
  if (!(visibility.lostAgreeFraction >= 0 && visibility.lostAgreeFraction <= 1))
    fail("visibility.lostAgreeFraction", visibility.lostAgreeFraction, "in [0, 1]");
  if (!(redetect.stepDegrees > 0 && redetect.stepDegrees <= 60))
    fail("redetect.stepDegrees", redetect.stepDegrees, "in (0, 60]");
  if (redetect.maxWait < 1) fail("redetect.maxWait", redetect.maxWait, "at least 1");
  camera.estimate.check();
}

}  // namespace sketchanim
