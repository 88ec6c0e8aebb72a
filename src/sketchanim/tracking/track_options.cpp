#include "sketchanim/tracking/track_options.h"

#include <cmath>
#include <sstream>

#include "sketchanim/core/error.h"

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
  // Measured worse with Lucas-Kanade's sparse points (-0.07 <delta>avg).
  o.search.coarseShift = false;
  o.redetect.enabled = false;
  // Should it be turned on: a coarser search, backing off to 16 frames
  // (without the back-off 25 fps instead of 65 at 512 x 512).
  o.redetect.stepDegrees = 15;
  o.redetect.maxWait = 16;
  return o;
}

TrackOptions TrackOptions::preset(TrackerMode mode) { return mode == TrackerMode::Fast ? fast() : best(); }

namespace {

template <class T>
std::string must(const char* name, const char* rule, T value) {
  std::ostringstream s;
  s << name << " must be " << rule << ", got " << value;
  return s.str();
}

}  // namespace

std::string TrackOptions::check() const {
  // Written so that NaN fails every test.
  if (workMaxSide != 0 && workMaxSide < 32) return must("workMaxSide", "0 (never downscale) or at least 32", workMaxSide);
  if (points.maxPoints < 1) return must("points.maxPoints", "at least 1", points.maxPoints);
  if (!(points.bandRadius >= 0) || !std::isfinite(points.bandRadius))
    return must("points.bandRadius", ">= 0 (0: automatic)", points.bandRadius);
  if (!(points.neighbourhoodRadius >= 0) || !std::isfinite(points.neighbourhoodRadius))
    return must("points.neighbourhoodRadius", ">= 0 (0: automatic)", points.neighbourhoodRadius);
  if (!(flow.fbThreshold > 0) || !std::isfinite(flow.fbThreshold)) return must("flow.fbThreshold", "> 0", flow.fbThreshold);
  if (flow.rematchInterval < 1) return must("flow.rematchInterval", "at least 1", flow.rematchInterval);
  if (search.coarseShift && mode != TrackerMode::Best)
    return "search.coarseShift needs mode best (it is verified against the dense flow); TrackOptions::fast() turns it off";
  if (!(visibility.regionWholeBoneRatio >= 0))
    return must("visibility.regionWholeBoneRatio", ">= 0 (0: off)", visibility.regionWholeBoneRatio);
  if (!(visibility.regionMaxReach >= 0)) return must("visibility.regionMaxReach", ">= 0 (0: off)", visibility.regionMaxReach);
  if (!(visibility.lostAgreeGrey > 0)) return must("visibility.lostAgreeGrey", "> 0", visibility.lostAgreeGrey);
  if (!(visibility.lostAgreeFraction >= 0 && visibility.lostAgreeFraction <= 1))
    return must("visibility.lostAgreeFraction", "in [0, 1]", visibility.lostAgreeFraction);
  if (!(redetect.stepDegrees > 0 && redetect.stepDegrees <= 60))
    return must("redetect.stepDegrees", "in (0, 60]", redetect.stepDegrees);
  if (redetect.maxWait < 1) return must("redetect.maxWait", "at least 1", redetect.maxWait);
  if (camera.estimate.maxCorners < 1) return must("camera.estimate.maxCorners", "at least 1", camera.estimate.maxCorners);
  if (camera.estimate.lkWindow < 3) return must("camera.estimate.lkWindow", "at least 3", camera.estimate.lkWindow);
  if (camera.estimate.lkLevels < 0) return must("camera.estimate.lkLevels", ">= 0", camera.estimate.lkLevels);
  return "";
}

}  // namespace sketchanim
