// The tracker's presets and the options' check.
#include "sketchanim/tracking/track_options.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "sketchanim/tracking/test_scenes.h"
#include "sketchanim/tracking/track.h"
#include "test_util.h"

namespace sketchanim {
namespace {

TEST(TrackOptions, BestIsTheDefaultsAndFastDiffersWhereItShould) {
  const TrackOptions d, best = TrackOptions::best(), fast = TrackOptions::fast();
  EXPECT_EQ(d.mode, TrackerMode::Best);
  EXPECT_EQ(best.mode, TrackerMode::Best);
  EXPECT_EQ(best.points.maxPoints, d.points.maxPoints);
  EXPECT_EQ(best.flow.rematchInterval, d.flow.rematchInterval);
  EXPECT_EQ(best.redetect.maxWait, d.redetect.maxWait);
  EXPECT_EQ(fast.mode, TrackerMode::Fast);
  // Fast: fewer points, re-matched less often, no coarse shift, no re-detection
  // (and a coarser, backing-off one should it be turned on).
  EXPECT_LT(fast.points.maxPoints, best.points.maxPoints);
  EXPECT_GT(fast.flow.rematchInterval, best.flow.rematchInterval);
  EXPECT_TRUE(best.search.coarseShift);
  EXPECT_FALSE(fast.search.coarseShift);
  EXPECT_TRUE(best.redetect.enabled);
  EXPECT_FALSE(fast.redetect.enabled);
  EXPECT_GT(fast.redetect.stepDegrees, best.redetect.stepDegrees);
  EXPECT_GT(fast.redetect.maxWait, best.redetect.maxWait);
  // The same elsewhere.
  EXPECT_EQ(fast.workMaxSide, best.workMaxSide);
  EXPECT_EQ(fast.flow.fbThreshold, best.flow.fbThreshold);
  EXPECT_EQ(fast.visibility.byCover, best.visibility.byCover);
  EXPECT_EQ(fast.visibility.regionMaxReach, best.visibility.regionMaxReach);
  EXPECT_EQ(fast.camera.enabled, best.camera.enabled);
  EXPECT_EQ(fast.camera.estimate.maxCorners, best.camera.estimate.maxCorners);
  EXPECT_EQ(TrackOptions::preset(TrackerMode::Fast).points.maxPoints, fast.points.maxPoints);
  EXPECT_EQ(TrackOptions::preset(TrackerMode::Best).points.maxPoints, best.points.maxPoints);
  EXPECT_EQ(testing::invalidArgumentMessage([&] { best.check(); }), "");
  EXPECT_EQ(testing::invalidArgumentMessage([&] { fast.check(); }), "");
}

TEST(TrackOptions, CheckRefusesNonsenseNamingTheOption) {
  struct Bad {
    const char* option;
    std::function<void(TrackOptions&)> set;
  };
  const double nan = std::nan("");
  const std::vector<Bad> bad = {
      {"workMaxSide", [](TrackOptions& o) { o.workMaxSide = -1; }},
      {"workMaxSide", [](TrackOptions& o) { o.workMaxSide = 10; }},
      {"points.maxPoints", [](TrackOptions& o) { o.points.maxPoints = 0; }},
      {"points.bandRadius", [](TrackOptions& o) { o.points.bandRadius = -2; }},
      {"points.neighbourhoodRadius", [nan](TrackOptions& o) { o.points.neighbourhoodRadius = nan; }},
      {"flow.fbThreshold", [](TrackOptions& o) { o.flow.fbThreshold = 0; }},
      {"flow.fbThreshold", [nan](TrackOptions& o) { o.flow.fbThreshold = nan; }},
      {"flow.rematchInterval", [](TrackOptions& o) { o.flow.rematchInterval = 0; }},
      {"search.coarseShift", [](TrackOptions& o) { o.mode = TrackerMode::Fast; }},
      {"visibility.regionWholeBoneRatio", [](TrackOptions& o) { o.visibility.regionWholeBoneRatio = -0.1; }},
      {"visibility.regionMaxReach", [nan](TrackOptions& o) { o.visibility.regionMaxReach = nan; }},
      {"visibility.lostAgreeGrey", [](TrackOptions& o) { o.visibility.lostAgreeGrey = 0; }},
      {"visibility.lostAgreeFraction", [](TrackOptions& o) { o.visibility.lostAgreeFraction = 1.5; }},
      {"redetect.stepDegrees", [](TrackOptions& o) { o.redetect.stepDegrees = 0; }},
      {"redetect.stepDegrees", [](TrackOptions& o) { o.redetect.stepDegrees = 90; }},
      {"redetect.maxWait", [](TrackOptions& o) { o.redetect.maxWait = 0; }},
  };
  for (const Bad& b : bad) {
    TrackOptions o;
    b.set(o);
    const std::string problem = testing::invalidArgumentMessage([&] { o.check(); });
    EXPECT_EQ(problem.rfind(std::string("TrackOptions::") + b.option + " must be", 0), 0u) << b.option << ": " << problem;
    EXPECT_EQ(problem.find('\n'), std::string::npos) << problem;
  }
  // The camera estimate's options are checked as camera_motion.h checks them.
  TrackOptions cam;
  cam.camera.estimate.lkWindow = 1;
  EXPECT_EQ(testing::invalidArgumentMessage([&] { cam.check(); }), "CameraMotionOptions::lkWindow must be at least 3 (got 1)");
  // Off switches and automatic values are fine.
  TrackOptions o;
  o.workMaxSide = 0;
  o.points.bandRadius = 0;
  o.visibility.regionMaxReach = 0;
  o.redetect.enabled = o.camera.enabled = o.search.boneSearch = false;
  EXPECT_EQ(testing::invalidArgumentMessage([&] { o.check(); }), "");
}

TEST(TrackOptions, TheTrackerRefusesWhatCheckRefuses) {
  const Skeleton s = testing::chainSkeleton({{20, 30}, {40, 30}}, 64, 64);
  const cv::Mat frame = testing::noiseTexture({64, 64}, 1, CV_8UC3);
  TrackOptions o;
  o.flow.fbThreshold = -1;
  const std::string refused = testing::invalidArgumentMessage([&] { o.check(); });
  EXPECT_NE(refused, "");
  EXPECT_EQ(testing::invalidArgumentMessage([&] { SkeletonTracker t(s, frame, cv::Mat(), o); }), refused);
  o = TrackOptions::best();
  o.mode = TrackerMode::Fast;  // a mode without its preset
  EXPECT_THROW(SkeletonTracker(s, frame, cv::Mat(), o), std::invalid_argument);
  EXPECT_NO_THROW(SkeletonTracker(s, frame, cv::Mat(), TrackOptions::fast()));
}

}  // namespace
}  // namespace sketchanim
