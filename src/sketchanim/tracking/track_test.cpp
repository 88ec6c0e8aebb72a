// Tests for stage 6 (skeleton tracking). Every clip is made here in memory:
// textured layers (smoothed noise) moved by known rigid motions and
// composited back to front, so the true joint positions are known exactly.
#include "sketchanim/tracking/track.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "sketchanim/eval/metrics.h"
#include "sketchanim/core/skeleton.h"
#include "sketchanim/eval/synth.h"
#include "sketchanim/core/tracks.h"
#include "sketchanim/io/json_files.h"
#include "sketchanim/tracking/smooth_tracks.h"
#include "sketchanim/tracking/track_loop.h"
#include "test_util.h"

namespace sketchanim {
namespace {

namespace fs = std::filesystem;

/// A smooth random colour texture (deterministic for a seed).
cv::Mat texture(cv::Size size, int seed, double blur = 2.0) {
  cv::RNG rng(seed);
  cv::Mat t(size, CV_8UC3);
  rng.fill(t, cv::RNG::UNIFORM, cv::Scalar::all(20), cv::Scalar::all(235));
  cv::GaussianBlur(t, t, cv::Size(0, 0), blur);
  cv::normalize(t, t, 20, 235, cv::NORM_MINMAX);
  return t;
}

/// A layer: colour and coverage in frame-0 coordinates, moved by a 2x3 affine.
struct Layer {
  cv::Mat colour;  // CV_8UC3
  cv::Mat mask;    // CV_8UC1 255 inside
};

/// Composites layers (moved by their affines, frame 0 -> frame f) over bg.
cv::Mat composite(const cv::Mat& bg, const std::vector<Layer>& layers, const std::vector<cv::Mat>& affines) {
  cv::Mat out = bg.clone();
  for (size_t k = 0; k < layers.size(); ++k) {
    cv::Mat c, m;
    cv::warpAffine(layers[k].colour, c, affines[k], bg.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::warpAffine(layers[k].mask, m, affines[k], bg.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    for (int y = 0; y < out.rows; ++y)
      for (int x = 0; x < out.cols; ++x) {
        float a = m.at<unsigned char>(y, x) / 255.f;
        if (a <= 0) continue;
        cv::Vec3b& o = out.at<cv::Vec3b>(y, x);
        const cv::Vec3b& s = c.at<cv::Vec3b>(y, x);
        for (int ch = 0; ch < 3; ++ch) o[ch] = cv::saturate_cast<unsigned char>(o[ch] * (1 - a) + s[ch] * a);
      }
  }
  return out;
}

cv::Mat rigid(double angleRad, cv::Point2d centre, cv::Point2d shift) {
  // Rotation by angle about centre, then translation by shift.
  double c = std::cos(angleRad), s = std::sin(angleRad);
  cv::Mat m = (cv::Mat_<double>(2, 3) << c, -s, centre.x - c * centre.x + s * centre.y + shift.x, s, c,
               centre.y - s * centre.x - c * centre.y + shift.y);
  return m;
}

Eigen::Vector2d apply(const cv::Mat& m, Eigen::Vector2d p) {
  return {m.at<double>(0, 0) * p.x() + m.at<double>(0, 1) * p.y() + m.at<double>(0, 2),
          m.at<double>(1, 0) * p.x() + m.at<double>(1, 1) * p.y() + m.at<double>(1, 2)};
}

Skeleton makeSkeleton(const std::vector<Eigen::Vector2d>& joints, const std::vector<std::pair<int, int>>& bones,
                      int w, int h) {
  Skeleton s;
  s.joints.resize(joints.size(), 2);
  for (size_t j = 0; j < joints.size(); ++j) {
    s.joints.row(j) = joints[j].transpose();
    s.names.push_back("j" + std::to_string(j));
  }
  s.bones.resize(bones.size(), 2);
  for (size_t k = 0; k < bones.size(); ++k) s.bones.row(k) << bones[k].first, bones[k].second;
  s.imageWidth = w;
  s.imageHeight = h;
  s.depth.assign(joints.size(), std::nullopt);
  return s;
}

/// A textured body (rectangle) and arm (rectangle from the shoulder to the
/// hand). Skeleton: 0 pelvis, 1 neck (shoulder), 2 hand; bones (0,1), (1,2).
struct Character {
  cv::Size size{160, 160};
  cv::Mat bg;
  Layer body, arm;
  Skeleton skel;
  cv::Mat mask0;
};

Character makeCharacter() {
  Character c;
  c.bg = cv::Mat(c.size, CV_8UC3, cv::Scalar(235, 235, 235));
  Eigen::Vector2d pelvis(60, 110), neck(60, 50), hand(110, 50);
  c.skel = makeSkeleton({pelvis, neck, hand}, {{0, 1}, {1, 2}}, c.size.width, c.size.height);
  c.body.colour = texture(c.size, 7);
  c.body.mask = cv::Mat::zeros(c.size, CV_8UC1);
  cv::rectangle(c.body.mask, cv::Rect(45, 40, 30, 80), 255, cv::FILLED);
  c.arm.colour = texture(c.size, 11);
  c.arm.mask = cv::Mat::zeros(c.size, CV_8UC1);
  cv::rectangle(c.arm.mask, cv::Rect(62, 43, 56, 14), 255, cv::FILLED);
  cv::bitwise_or(c.body.mask, c.arm.mask, c.mask0);
  return c;
}

double maxError(const Tracks& t, const std::vector<Eigen::MatrixX2d>& truth, int joint) {
  double e = 0;
  for (int f = 0; f < t.frameCount(); ++f)
    e = std::max(e, (t.positions[f].row(joint) - truth[f].row(joint)).norm());
  return e;
}

class TrackModes : public ::testing::TestWithParam<TrackerMode> {};

TEST_P(TrackModes, StillVideoStaysStillAndVisible) {
  Character c = makeCharacter();
  cv::Mat f0 = composite(c.bg, {c.body, c.arm}, {rigid(0, {}, {}), rigid(0, {}, {})});
  std::vector<cv::Mat> frames(8, f0);
  TrackOptions o = TrackOptions::preset(GetParam());
  Tracks t = trackFrames(c.skel, frames, c.mask0, 10, o);
  ASSERT_EQ(t.frameCount(), 8);
  for (int f = 0; f < 8; ++f)
    for (int j = 0; j < 3; ++j) {
      EXPECT_LT((t.positions[f].row(j) - c.skel.joints.row(j)).norm(), 0.5) << "frame " << f << " joint " << j;
      EXPECT_TRUE(t.visible[f][j]) << "frame " << f << " joint " << j;
    }
}

TEST_P(TrackModes, ConstantVelocityTranslation) {
  Character c = makeCharacter();
  const cv::Point2d v(1.5, 0.75);  // pixels per frame
  std::vector<cv::Mat> frames;
  std::vector<Eigen::MatrixX2d> truth;
  for (int f = 0; f < 20; ++f) {
    cv::Mat m = rigid(0, {}, {v.x * f, v.y * f});
    frames.push_back(composite(c.bg, {c.body, c.arm}, {m, m}));
    Eigen::MatrixX2d p = c.skel.joints;
    p.col(0).array() += v.x * f;
    p.col(1).array() += v.y * f;
    truth.push_back(p);
  }
  TrackOptions o = TrackOptions::preset(GetParam());
  Tracks t = trackFrames(c.skel, frames, c.mask0, 10, o);
  for (int j = 0; j < 3; ++j) EXPECT_LT(maxError(t, truth, j), 1.0) << "joint " << j;
  for (int f = 0; f < t.frameCount(); ++f)
    for (int j = 0; j < 3; ++j) EXPECT_TRUE(t.visible[f][j]);
}

// The character's arm turned about the neck by anglesRad[f] in frame f (the
// body stays), with the true joint positions of every frame.
struct ArmClip {
  std::vector<cv::Mat> frames;
  std::vector<Eigen::MatrixX2d> truth;
};
ArmClip turningArm(const Character& c, const std::vector<double>& anglesRad) {
  const cv::Point2d neck(60, 50);
  ArmClip clip;
  for (double angle : anglesRad) {
    cv::Mat still = rigid(0, {}, {}), turn = rigid(angle, neck, {});
    clip.frames.push_back(composite(c.bg, {c.body, c.arm}, {still, turn}));
    Eigen::MatrixX2d p = c.skel.joints;
    p.row(2) = apply(turn, c.skel.joints.row(2).transpose()).transpose();
    clip.truth.push_back(p);
  }
  return clip;
}

TEST_P(TrackModes, RotatingLimb) {
  // The arm turns about the neck by up to 50 degrees; the body stays.
  Character c = makeCharacter();
  std::vector<double> angles;
  for (int f = 0; f < 25; ++f) angles.push_back(-50.0 * M_PI / 180.0 * f / 24.0);  // negative: hand goes up
  auto [frames, truth] = turningArm(c, angles);
  TrackOptions o = TrackOptions::preset(GetParam());
  Tracks t = trackFrames(c.skel, frames, c.mask0, 10, o);
  EXPECT_LT(maxError(t, truth, 0), 1.5);
  EXPECT_LT(maxError(t, truth, 1), 2.5);
  EXPECT_LT(maxError(t, truth, 2), 4.0);
}

TEST_P(TrackModes, OccluderHidesAndReacquires) {
  // A textured block slides over the hand from the right, rests on it, and leaves.
  Character c = makeCharacter();
  Layer occ;
  occ.colour = texture(c.size, 23, 1.5);
  occ.mask = cv::Mat::zeros(c.size, CV_8UC1);
  cv::rectangle(occ.mask, cv::Rect(120, 20, 36, 60), 255, cv::FILLED);  // x 120..156 at rest
  // Offsets: start right of the hand (far), come over it (covering x 92..128), go back.
  std::vector<double> shift;
  for (int f = 0; f < 8; ++f) shift.push_back(30.0);                       // off: x 150..186
  for (int f = 0; f < 8; ++f) shift.push_back(30.0 - 58.0 * (f + 1) / 8);  // moving in
  for (int f = 0; f < 8; ++f) shift.push_back(-28.0);                     // covering the hand
  for (int f = 0; f < 8; ++f) shift.push_back(-28.0 + 58.0 * (f + 1) / 8);
  for (int f = 0; f < 8; ++f) shift.push_back(30.0);
  std::vector<cv::Mat> frames;
  cv::Mat still = rigid(0, {}, {});
  for (double s : shift) frames.push_back(composite(c.bg, {c.body, c.arm, occ}, {still, still, rigid(0, {}, {s, 0})}));
  TrackOptions o = TrackOptions::preset(GetParam());
  Tracks t = trackFrames(c.skel, frames, c.mask0, 10, o);
  // Covered: the block spans x 92..128, the hand is at x 110.
  for (int f = 17; f < 24; ++f) EXPECT_FALSE(t.visible[f][2]) << "frame " << f;
  for (int f = 0; f < 8; ++f) EXPECT_TRUE(t.visible[f][2]) << "frame " << f;
  for (int f = 36; f < 40; ++f) EXPECT_TRUE(t.visible[f][2]) << "frame " << f;
  // The body joints never get covered.
  for (int f = 0; f < 40; ++f) EXPECT_TRUE(t.visible[f][0]);
  // Carried and re-acquired in place (nothing moved but the block).
  for (int f = 0; f < 40; ++f)
    EXPECT_LT((t.positions[f].row(2) - c.skel.joints.row(2)).norm(), 2.0) << "frame " << f;
}

TEST_P(TrackModes, FrameZeroIsInputAndDeterministic) {
  Character c = makeCharacter();
  Skeleton s = c.skel;
  s.joints(2, 0) = 110.37;  // not on a pixel centre
  std::vector<cv::Mat> frames;
  for (int f = 0; f < 10; ++f) {
    cv::Mat m = rigid(0.01 * f, {60, 80}, {double(f), -0.5 * f});
    frames.push_back(composite(c.bg, {c.body, c.arm}, {m, m}));
  }
  TrackOptions o = TrackOptions::preset(GetParam());
  Tracks a = trackFrames(s, frames, c.mask0, 10, o);
  Tracks b = trackFrames(s, frames, c.mask0, 10, o);
  EXPECT_TRUE(a.positions[0] == s.joints);
  for (int f = 0; f < a.frameCount(); ++f) {
    EXPECT_TRUE(a.positions[f] == b.positions[f]) << "frame " << f;
    EXPECT_EQ(a.visible[f], b.visible[f]);
  }
  // Without a mask (band around the bones) it still follows the motion.
  Tracks n = trackFrames(s, frames, cv::Mat(), 10, o);
  EXPECT_TRUE(n.positions[0] == s.joints);
  EXPECT_LT((n.positions[9].row(0) - a.positions[9].row(0)).norm(), 3.0);
}

TEST_P(TrackModes, LimbTurningFasterThanTheFlow) {
  // The arm swings 100 degrees in 4 frames (the hand moves ~30 px a frame):
  // the bone search about the neck has to find it.
  Character c = makeCharacter();
  std::vector<double> angles;
  for (int f = 0; f < 8; ++f) angles.push_back(-25.0 * M_PI / 180.0 * std::min(f, 4));
  auto [frames, truth] = turningArm(c, angles);
  TrackOptions o = TrackOptions::preset(GetParam());
  Tracks t = trackFrames(c.skel, frames, c.mask0, 10, o);
  EXPECT_LT(maxError(t, truth, 0), 1.5);
  EXPECT_LT(maxError(t, truth, 2), 4.0);
  EXPECT_TRUE(t.visible[7][2]);
}

INSTANTIATE_TEST_SUITE_P(Modes, TrackModes, ::testing::Values(TrackerMode::Best, TrackerMode::Fast),
                         [](const auto& info) { return std::string(trackerModeName(info.param)); });

// The character in its frame-0 place on a larger frame with background bg.
void enlarge(Character& c, const cv::Size& size, const cv::Mat& bg) {
  c.size = size;
  c.bg = bg;
  for (Layer* l : {&c.body, &c.arm}) {
    cv::Mat col = texture(c.size, l == &c.body ? 7 : 11), m = cv::Mat::zeros(c.size, CV_8UC1);
    l->mask.copyTo(m(cv::Rect(0, 0, 160, 160)));
    l->colour = col;
    l->mask = m;
  }
  c.mask0 = cv::Mat::zeros(c.size, CV_8UC1);
  cv::bitwise_or(c.body.mask, c.arm.mask, c.mask0);
  c.skel.imageWidth = c.size.width;
  c.skel.imageHeight = c.size.height;
}

TEST(TrackBest, JumpFasterThanTheFlow) {
  // The whole character moves 24 px a frame (a jump), then stops.
  Character c = makeCharacter();
  enlarge(c, cv::Size(220, 300), cv::Mat(cv::Size(220, 300), CV_8UC3, cv::Scalar(235, 235, 235)));
  std::vector<cv::Mat> frames;
  std::vector<Eigen::MatrixX2d> truth;
  for (int f = 0; f < 10; ++f) {
    double dy = 24.0 * std::min(f, 5);
    cv::Mat m = rigid(0, {}, {0.5 * dy, dy});
    frames.push_back(composite(c.bg, {c.body, c.arm}, {m, m}));
    Eigen::MatrixX2d p = c.skel.joints;
    p.col(0).array() += 0.5 * dy;
    p.col(1).array() += dy;
    truth.push_back(p);
  }
  TrackOptions o = TrackOptions::best();
  Tracks t = trackFrames(c.skel, frames, c.mask0, 10, o);
  for (int j = 0; j < 3; ++j) EXPECT_LT(maxError(t, truth, j), 2.0) << "joint " << j;
}

TEST_P(TrackModes, LostAfterATeleportAndReDetected) {
  // The character jumps 150 px right and 110 px down and turns 20 degrees
  // between two frames (far beyond the flow and the coarse shift), on a
  // textured background, then stays: the whole-skeleton re-detection has to
  // find it again; without it the track stays lost.
  Character c = makeCharacter();
  enlarge(c, cv::Size(360, 320), texture(cv::Size(360, 320), 31, 3.0));
  std::vector<cv::Mat> frames;
  std::vector<Eigen::MatrixX2d> truth;
  for (int f = 0; f < 10; ++f) {
    cv::Mat m = f < 4 ? rigid(0, {}, {1.0 * f, 0}) : rigid(20 * M_PI / 180, {75, 80}, {150, 110});
    frames.push_back(composite(c.bg, {c.body, c.arm}, {m, m}));
    Eigen::MatrixX2d p = c.skel.joints;
    for (int j = 0; j < 3; ++j) p.row(j) = apply(m, c.skel.joints.row(j).transpose()).transpose();
    truth.push_back(p);
  }
  TrackOptions o = TrackOptions::preset(GetParam());
  o.redetect.enabled = true;  // off in the fast preset (cost); the mechanism is the same
  Tracks t = trackFrames(c.skel, frames, c.mask0, 10, o);
  for (int f = 5; f < 10; ++f)
    for (int j = 0; j < 3; ++j) {
      EXPECT_LT((t.positions[f].row(j) - truth[f].row(j)).norm(), 3.0) << "frame " << f << " joint " << j;
      EXPECT_TRUE(t.visible[f][j]) << "frame " << f << " joint " << j;
    }
  o.redetect.enabled = false;
  Tracks lost = trackFrames(c.skel, frames, c.mask0, 10, o);
  EXPECT_GT((lost.positions[9].row(0) - truth[9].row(0)).norm(), 20.0);
}

// A hand-held camera: the world (a textured background larger than the
// view, the character) seen through a similarity per frame that pans,
// zooms in by 18% and rolls by 4.5 degrees, while the character drifts.
struct CameraClip {
  std::vector<cv::Mat> frames;
  std::vector<Eigen::MatrixX2d> truth;
  std::vector<cv::Mat> camera;  // frame 0 view -> frame f view
};
CameraClip handHeld(Character& c, int frames) {
  enlarge(c, cv::Size(240, 220), cv::Mat());
  const int pad = 60;
  const cv::Size world(c.size.width + 2 * pad, c.size.height + 2 * pad);
  const cv::Mat bg = texture(world, 41, 2.5);
  auto compose = [](const cv::Mat& a, const cv::Mat& b) {  // a after b
    cv::Mat A = cv::Mat::eye(3, 3, CV_64F), B = cv::Mat::eye(3, 3, CV_64F);
    a.copyTo(A(cv::Rect(0, 0, 3, 2)));
    b.copyTo(B(cv::Rect(0, 0, 3, 2)));
    return cv::Mat(A * B)(cv::Rect(0, 0, 3, 2)).clone();
  };
  CameraClip clip;
  for (int f = 0; f < frames; ++f) {
    cv::Mat m = rigid(0, {}, {0.5 * f, 0});
    cv::Mat toWorld = compose(rigid(0, {}, {pad, pad}), m);
    cv::Mat big = composite(bg, {c.body, c.arm}, {toWorld, toWorld});
    // Zoom and roll about the character's middle (82, 80), then pan.
    const double s = 1 + 0.012 * f, a = 0.3 * M_PI / 180 * f, px = 1.5 * f, py = -0.8 * f;
    cv::Mat C = rigid(a, {}, {});
    C(cv::Rect(0, 0, 2, 2)) *= s;
    C.at<double>(0, 2) = 82 - (C.at<double>(0, 0) * 82 + C.at<double>(0, 1) * 80) + px;
    C.at<double>(1, 2) = 80 - (C.at<double>(1, 0) * 82 + C.at<double>(1, 1) * 80) + py;
    cv::Mat view;
    cv::warpAffine(big, view, compose(C, rigid(0, {}, {-pad, -pad})), c.size, cv::INTER_LINEAR, cv::BORDER_REFLECT);
    clip.frames.push_back(view);
    Eigen::MatrixX2d p = c.skel.joints;
    for (int j = 0; j < 3; ++j) p.row(j) = apply(C, apply(m, c.skel.joints.row(j).transpose())).transpose();
    clip.truth.push_back(p);
    clip.camera.push_back(C);
  }
  return clip;
}

TEST_P(TrackModes, MovingCameraIsMeasuredAndFollowed) {
  Character c = makeCharacter();
  const int F = 16;
  CameraClip clip = handHeld(c, F);
  TrackOptions o = TrackOptions::preset(GetParam());
  Tracks t = trackFrames(c.skel, clip.frames, c.mask0, 10, o);
  for (int j = 0; j < 3; ++j) EXPECT_LT(maxError(t, clip.truth, j), 2.0) << "joint " << j;
  // The camera itself: the streaming tracker reports it (frame 0 -> frame f).
  SkeletonTracker tk(c.skel, clip.frames[0], c.mask0, o);
  for (int f = 1; f < F; ++f) {
    TrackStep st = tk.step(clip.frames[f]);
    EXPECT_EQ(st.cameraStatus, CameraMotionStatus::Moved) << "frame " << f;
    for (Eigen::Vector2d q : {Eigen::Vector2d(0, 0), Eigen::Vector2d(240, 220)}) {
      Eigen::Vector2d a = st.camera.leftCols<2>() * q + st.camera.col(2);
      EXPECT_LT((a - apply(clip.camera[f], q)).norm(), 1.0) << "frame " << f;
    }
  }
  // Off: the identity.
  o.camera.enabled = false;
  SkeletonTracker still(c.skel, clip.frames[0], c.mask0, o);
  EXPECT_TRUE(still.step(clip.frames[5]).camera == identitySimilarity());
}

// The synthetic benchmark's hand-held camera (pan, zoom +-10%, roll +-5
// degrees) on a jumping biped (Best): without the compensation the
// character is lost in the jump and never found again (the re-detection and
// the re-match against frame 0 do not model the zoom); with it the clip is
// tracked as under a still camera. Measured: <delta>avg 0.54 vs 0.06.
TEST(TrackCamera, SyntheticJumpUnderPanZoom) {
  SynthOptions so;
  so.seed = 4;
  so.kind = SynthKind::Biped;
  so.frames = 30;
  so.camera = SynthCamera::PanZoom;
  SynthCase c = makeSynthCase(so);
  std::vector<cv::Mat> frames = renderSynthFramesBgr(c);
  TrackOptions o;
  TapVidMetrics on = tapVidMetrics(c.tracks, trackFrames(c.videoSkeleton, frames, c.frameMask, c.fps, o));
  o.camera.enabled = false;
  TapVidMetrics off = tapVidMetrics(c.tracks, trackFrames(c.videoSkeleton, frames, c.frameMask, c.fps, o));
  std::printf("<delta>avg %.3f with camera compensation, %.3f without\n", on.positionAccuracy, off.positionAccuracy);
  EXPECT_GT(on.positionAccuracy, 0.45);
  EXPECT_GT(on.positionAccuracy, off.positionAccuracy + 0.25);
}

TEST(TrackVisibility, CoveredByAnotherPartOfTheCharacter) {
  // A second arm (its own bone from the neck, drawn in front) swings down
  // over the first arm's hand and back: the hand is hidden while the other
  // arm covers it (the other arm's points are what is seen there); the neck
  // and pelvis, covered only by their own parts, stay visible.
  Character c = makeCharacter();
  c.size = cv::Size(200, 200);
  c.bg = cv::Mat(c.size, CV_8UC3, cv::Scalar(235, 235, 235));
  const int dy = 40;  // everything 40 px lower than in makeCharacter
  for (Layer* l : {&c.body, &c.arm}) {
    cv::Mat m = cv::Mat::zeros(c.size, CV_8UC1);
    l->mask.copyTo(m(cv::Rect(0, dy, 160, 160)));
    l->colour = texture(c.size, l == &c.body ? 7 : 11);
    l->mask = m;
  }
  Layer arm2;
  arm2.colour = texture(c.size, 41);
  arm2.mask = cv::Mat::zeros(c.size, CV_8UC1);
  cv::rectangle(arm2.mask, cv::Rect(52, 24, 16, 68), 255, cv::FILLED);  // up from the neck, 66 px
  Skeleton s = makeSkeleton({{60, 110 + dy}, {60, 50 + dy}, {110, 50 + dy}, {60, 28}}, {{0, 1}, {1, 2}, {1, 3}},
                            c.size.width, c.size.height);
  c.mask0 = cv::Mat::zeros(c.size, CV_8UC1);
  cv::bitwise_or(c.body.mask, c.arm.mask, c.mask0);
  cv::bitwise_or(arm2.mask, c.mask0, c.mask0);
  // The second arm's angle about the neck: up, turning to 90 degrees (lying
  // over the first arm, its end beyond the hand), and back.
  std::vector<double> deg = {0, 0, 15, 30, 45, 60, 75, 90, 90, 90, 90, 90, 75, 60, 45, 30, 15, 0, 0, 0};
  std::vector<cv::Mat> frames;
  cv::Mat still = rigid(0, {}, {});
  for (double d : deg)
    frames.push_back(composite(c.bg, {c.body, c.arm, arm2}, {still, still, rigid(d * M_PI / 180, {60, 50.0 + dy}, {})}));
  for (TrackerMode mode : {TrackerMode::Best, TrackerMode::Fast}) {
    TrackOptions o = TrackOptions::preset(mode);
    Tracks t = trackFrames(s, frames, c.mask0, 10, o);
    for (int f = 8; f <= 11; ++f) EXPECT_FALSE(t.visible[f][2]) << trackerModeName(mode) << " frame " << f;
    for (int f = 0; f < 20; ++f) {
      EXPECT_TRUE(t.visible[f][0]) << trackerModeName(mode) << " frame " << f;
      EXPECT_TRUE(t.visible[f][1]) << trackerModeName(mode) << " frame " << f;
    }
    for (int f = 0; f < 3; ++f) EXPECT_TRUE(t.visible[f][2]) << trackerModeName(mode) << " frame " << f;
  }
}

// An outlined flat-coloured body (an ellipse) with an outlined capsule part
// (from a to b, radius r) drawn over it, on a plain background, moving
// rigidly by (1.5, 0.5) px per frame for 10 frames.
struct OverdrawScene {
  std::vector<cv::Mat> frames;
  cv::Mat mask0;
};

OverdrawScene bodyWithPartDrawnOver(cv::Point centre, cv::Size axes, cv::Scalar bodyColour, cv::Point2d a,
                                    cv::Point2d b, int r, cv::Scalar partColour) {
  const cv::Size size(200, 200);
  Layer body, part;
  body.colour = cv::Mat(size, CV_8UC3, bodyColour);
  body.mask = cv::Mat::zeros(size, CV_8UC1);
  cv::ellipse(body.mask, centre, axes, 0, 0, 360, 255, cv::FILLED);
  cv::ellipse(body.colour, centre, axes - cv::Size(2, 2), 0, 0, 360, cv::Scalar(20, 20, 20), 2);
  part.colour = cv::Mat(size, CV_8UC3, partColour);
  part.mask = cv::Mat::zeros(size, CV_8UC1);
  cv::line(part.mask, a, b, 255, 2 * r + 1);
  cv::line(part.colour, a, b, cv::Scalar(20, 20, 20), 2 * r + 1);
  cv::line(part.colour, a, b, partColour, 2 * (r - 2) + 1);
  OverdrawScene sc;
  cv::bitwise_or(body.mask, part.mask, sc.mask0);
  cv::Mat bg(size, CV_8UC3, cv::Scalar(235, 235, 235));
  for (int f = 0; f < 10; ++f) {
    cv::Mat m = rigid(0, {}, {1.5 * f, 0.5 * f});
    sc.frames.push_back(composite(bg, {body, part}, {m, m}));
  }
  return sc;
}

// In both presets joint `hidden` is hidden on every frame after the first
// and every other joint visible; with `off` applied to the options the
// hidden joint shows (frame 5).
void expectOnlyJointHidden(const Skeleton& s, const OverdrawScene& sc, int hidden,
                           const std::function<void(TrackOptions&)>& off) {
  for (TrackerMode mode : {TrackerMode::Best, TrackerMode::Fast}) {
    TrackOptions o = TrackOptions::preset(mode);
    Tracks t = trackFrames(s, sc.frames, sc.mask0, 10, o);
    for (int f = 1; f < 10; ++f)
      for (int j = 0; j < s.jointCount(); ++j)
        EXPECT_EQ(t.visible[f][j], j != hidden) << trackerModeName(mode) << " frame " << f << " joint " << j;
    off(o);
    Tracks n = trackFrames(s, sc.frames, sc.mask0, 10, o);
    EXPECT_TRUE(n.visible[5][hidden]) << trackerModeName(mode);
  }
}

TEST(TrackVisibility, LimbDrawnOverItsParentHidesTheParentsJoint) {
  // A body (bone withers -> hips) and a leg drawn over it (bone shoulder ->
  // knee, joined to the withers by a short bone): the leg's rounded top
  // covers the withers, as a quadruped's near leg does. The points there are
  // nearest to the short bone (withers -> shoulder) and move with the body,
  // but they show the leg: the withers is hidden; the hips (body) and the
  // shoulder and knee (leg) are visible. Without the regions every point
  // belongs to its nearest bone and the withers stays visible.
  const cv::Point2d withers(66, 88), hips(136, 88), shoulder(70, 98), knee(70, 152);
  const OverdrawScene sc = bodyWithPartDrawnOver({100, 90}, {46, 22}, cv::Scalar(70, 170, 210), shoulder, knee, 14,
                                                 cv::Scalar(60, 110, 200));
  Skeleton s = makeSkeleton({{withers.x, withers.y}, {hips.x, hips.y}, {shoulder.x, shoulder.y}, {knee.x, knee.y}},
                            {{0, 1}, {0, 2}, {2, 3}}, 200, 200);
  expectOnlyJointHidden(s, sc, 0, [](TrackOptions& o) { o.visibility.byRegion = false; });
}

TEST(TrackVisibility, NeckDrawnOverAShoulderHidesIt) {
  // Three bones hang off the withers: the torso (longest), the neck and a
  // short one to the shoulder; the neck's rounded base is drawn over the
  // shoulder. Only the longest sibling (the torso) keeps the short bones'
  // points; the neck's region takes them: the shoulder is hidden, the
  // withers, hips and neck are visible. With every sibling keeping them the
  // shoulder stays visible.
  const cv::Point2d withers(70, 90), hips(136, 90), neck(45, 55), shoulder(78, 97);
  const OverdrawScene sc = bodyWithPartDrawnOver({103, 92}, {44, 22}, cv::Scalar(70, 170, 210), withers, neck, 14,
                                                 cv::Scalar(60, 150, 200));
  Skeleton s = makeSkeleton({{withers.x, withers.y}, {hips.x, hips.y}, {neck.x, neck.y}, {shoulder.x, shoulder.y}},
                            {{0, 1}, {0, 2}, {0, 3}}, 200, 200);
  expectOnlyJointHidden(s, sc, 3, [](TrackOptions& o) { o.visibility.regionSiblingLongestOnly = false; });
}

TEST(TrackVisibility, FlatPartWhosePointsDieStaysVisible) {
  // A large flat-coloured disc (no texture: Fast's Lucas-Kanade loses every
  // point inside it) sliding right, with a joint at its centre and one on a
  // textured bar. The centre's neighbourhood points all die, but the disc
  // still shows there (its frame-0 points, placed by the bone, keep their
  // grey values): visible. Without the appearance check it is lost.
  const cv::Size size(240, 200);
  Layer disc, bar;
  disc.colour = cv::Mat(size, CV_8UC3, cv::Scalar(60, 140, 220));
  disc.mask = cv::Mat::zeros(size, CV_8UC1);
  cv::circle(disc.mask, cv::Point(90, 100), 60, 255, cv::FILLED);
  bar.colour = texture(size, 31, 1.5);
  bar.mask = cv::Mat::zeros(size, CV_8UC1);
  cv::rectangle(bar.mask, cv::Rect(140, 90, 60, 20), 255, cv::FILLED);
  cv::Mat mask0;
  cv::bitwise_or(disc.mask, bar.mask, mask0);
  Skeleton s = makeSkeleton({{90, 100}, {190, 100}}, {{0, 1}}, size.width, size.height);
  cv::Mat bg(size, CV_8UC3, cv::Scalar(235, 235, 235));
  std::vector<cv::Mat> frames;
  for (int f = 0; f < 10; ++f) {
    cv::Mat m = rigid(0, {}, {1.0 * f, 0.0});
    frames.push_back(composite(bg, {disc, bar}, {m, m}));
  }
  TrackOptions o = TrackOptions::fast();
  Tracks t = trackFrames(s, frames, mask0, 10, o);
  for (int f = 1; f < 10; ++f) {
    EXPECT_TRUE(t.visible[f][0]) << "frame " << f;
    EXPECT_TRUE(t.visible[f][1]) << "frame " << f;
    EXPECT_LT((t.positions[f].row(0) - Eigen::RowVector2d(90 + f, 100)).norm(), 1.5) << "frame " << f;
  }
  o.visibility.lostAppearanceCheck = false;
  Tracks n = trackFrames(s, frames, mask0, 10, o);
  EXPECT_FALSE(n.visible[5][0]);
}

TEST(TrackVisibility, PartsMergedIntoOneRegionKeepTheirPoints) {
  // A painted character whose parts have no edges between them (one
  // low-contrast texture): tail, torso and head fall into one region whose
  // main bone is the long tail. Head and withers points lie far from the
  // tail (no part is that thick), so they keep their own bones: every joint
  // is visible. Without that guard and the whole-bone rule the head's
  // points go to the tail and the head reads as covered.
  const cv::Size size(240, 180);
  Layer body;
  body.colour = texture(size, 41, 4.0);
  cv::normalize(body.colour, body.colour, 105, 140, cv::NORM_MINMAX);
  body.mask = cv::Mat::zeros(size, CV_8UC1);
  const cv::Point2d tail(20, 100), hips(140, 100), withers(190, 100), head(215, 75);
  cv::line(body.mask, tail, hips, 255, 21);
  cv::line(body.mask, hips, withers, 255, 37);
  cv::line(body.mask, withers, head, 255, 29);
  Skeleton s = makeSkeleton({{tail.x, tail.y}, {hips.x, hips.y}, {withers.x, withers.y}, {head.x, head.y}},
                            {{0, 1}, {1, 2}, {2, 3}}, size.width, size.height);
  cv::Mat bg(size, CV_8UC3, cv::Scalar(235, 235, 235));
  std::vector<cv::Mat> frames;
  for (int f = 0; f < 10; ++f) frames.push_back(composite(bg, {body}, {rigid(0, {}, {1.0 * f, 0.5 * f})}));
  TrackOptions o;
  Tracks t = trackFrames(s, frames, body.mask, 10, o);
  for (int f = 1; f < 10; ++f)
    for (int j = 0; j < 4; ++j) EXPECT_TRUE(t.visible[f][j]) << "frame " << f << " joint " << j;
  o.visibility.regionMaxReach = 0;
  o.visibility.regionWholeBoneRatio = 0;
  Tracks n = trackFrames(s, frames, body.mask, 10, o);
  EXPECT_FALSE(n.visible[5][3]);
}

TEST(TrackSmooth, KeepsFrameZeroAndConstantVelocityAndReducesNoise) {
  Tracks t;
  t.width = t.height = 100;
  t.fps = 10;
  t.joints = {"a"};
  cv::RNG rng(3);
  Tracks noisy = t;
  for (int f = 0; f < 30; ++f) {
    Eigen::MatrixX2d p(1, 2);
    p << 10 + 2.0 * f, 50 - 1.0 * f;
    t.positions.push_back(p);
    t.visible.push_back({true});
    Eigen::MatrixX2d q = p;
    if (f > 0) q.array() += Eigen::Array<double, 1, 2>(rng.gaussian(1.0), rng.gaussian(1.0));
    noisy.positions.push_back(q);
    noisy.visible.push_back({true});
  }
  Tracks s = t;
  smoothTracks(s, 1.5);
  for (int f = 0; f < 30; ++f) EXPECT_LT((s.positions[f] - t.positions[f]).norm(), 1e-9) << "frame " << f;
  Tracks n = noisy;
  smoothTracks(n, 1.5);
  EXPECT_TRUE(n.positions[0] == noisy.positions[0]);
  double before = 0, after = 0;
  for (int f = 1; f < 30; ++f) {
    before += (noisy.positions[f] - t.positions[f]).norm();
    after += (n.positions[f] - t.positions[f]).norm();
  }
  EXPECT_LT(after, 0.7 * before);
  Tracks z = noisy;
  smoothTracks(z, 0);
  for (int f = 0; f < 30; ++f) EXPECT_TRUE(z.positions[f] == noisy.positions[f]);
}

TEST(TrackApi, RejectsBadInput) {
  Character c = makeCharacter();
  cv::Mat f0 = composite(c.bg, {c.body, c.arm}, {rigid(0, {}, {}), rigid(0, {}, {})});
  EXPECT_THROW(SkeletonTracker(c.skel, cv::Mat(), cv::Mat()), std::invalid_argument);
  EXPECT_THROW(SkeletonTracker(c.skel, f0, cv::Mat::zeros(10, 10, CV_8UC1)), std::invalid_argument);
  SkeletonTracker t(c.skel, f0, c.mask0);
  cv::Mat small(20, 20, CV_8UC3, cv::Scalar::all(0));
  EXPECT_THROW(t.step(small), std::invalid_argument);
  EXPECT_EQ(trackerModeFromString("fast"), TrackerMode::Fast);
  EXPECT_EQ(trackerModeFromString("best"), TrackerMode::Best);
  EXPECT_ANY_THROW(trackerModeFromString("slow"));
}

// ---- CLI ----

std::string skeletonJson(const Skeleton& s) { return skeletonToJson(s); }

void writeClip(const fs::path& dir, const std::vector<cv::Mat>& frames) {
  fs::create_directories(dir);
  for (size_t f = 0; f < frames.size(); ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%03zu.png", f);
    cv::imwrite((dir / name).string(), frames[f]);
  }
}

TEST(TrackCli, TracksAClipAndRefusesBadInput) {
  fs::path dir = testing::freshTempDir();
  Character c = makeCharacter();
  std::vector<cv::Mat> frames;
  for (int f = 0; f < 6; ++f) {
    cv::Mat m = rigid(0, {}, {double(f), 0});
    frames.push_back(composite(c.bg, {c.body, c.arm}, {m, m}));
  }
  writeClip(dir / "clip", frames);
  testing::writeFile(dir / "k.json", skeletonJson(c.skel));
  cv::imwrite((dir / "mask.png").string(), c.mask0);

  for (std::string mode : {"best", "fast"}) {
    fs::path out = dir / ("tracks_" + mode + ".json");
    auto r = testing::runCli({"track", "--video", (dir / "clip").string(), "--skeleton", (dir / "k.json").string(),
                              "--out", out.string(), "--tracker", mode, "--mask", (dir / "mask.png").string()});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    Tracks t = readTracks(out.string());
    ASSERT_EQ(t.frameCount(), 6);
    EXPECT_EQ(t.width, 160);
    EXPECT_TRUE(t.positions[0] == c.skel.joints);
    EXPECT_NEAR(t.positions[5](0, 0), c.skel.joints(0, 0) + 5, 1.0);
  }
  // No mask: band around the bones.
  {
    auto r = testing::runCli({"track", "--video", (dir / "clip").string(), "--skeleton", (dir / "k.json").string(),
                              "--out", (dir / "t.json").string()});
    EXPECT_EQ(r.exitCode, 0) << r.err;
  }
  // A joint outside the frame: exit 1, naming the skeleton file and the joint.
  Skeleton bad = c.skel;
  bad.joints(2, 0) = 500;
  testing::writeFile(dir / "bad.json", skeletonJson(bad));
  {
    auto r = testing::runCli({"track", "--video", (dir / "clip").string(), "--skeleton", (dir / "bad.json").string(),
                              "--out", (dir / "t2.json").string()});
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("j2"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "t2.json"));
  }
  // Output equal to an input: refused.
  {
    auto r = testing::runCli({"track", "--video", (dir / "clip").string(), "--skeleton", (dir / "k.json").string(),
                              "--out", (dir / "k.json").string()});
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_EQ(testing::readFile(dir / "k.json"), skeletonJson(c.skel));
  }
  // Unknown tracker: usage error or bad input, never success.
  {
    auto r = testing::runCli({"track", "--video", (dir / "clip").string(), "--skeleton", (dir / "k.json").string(),
                              "--out", (dir / "t3.json").string(), "--tracker", "slow"});
    EXPECT_NE(r.exitCode, 0);
  }
  // Missing video: exit 1.
  {
    auto r = testing::runCli({"track", "--video", (dir / "nope.mp4").string(), "--skeleton",
                              (dir / "k.json").string(), "--out", (dir / "t4.json").string()});
    EXPECT_EQ(r.exitCode, 1);
  }
  // A mask of the wrong size: exit 1.
  {
    cv::imwrite((dir / "small.png").string(), cv::Mat::zeros(10, 10, CV_8UC1));
    auto r = testing::runCli({"track", "--video", (dir / "clip").string(), "--skeleton", (dir / "k.json").string(),
                              "--out", (dir / "t5.json").string(), "--mask", (dir / "small.png").string()});
    EXPECT_EQ(r.exitCode, 1);
  }
}

}  // namespace
}  // namespace sketchanim
