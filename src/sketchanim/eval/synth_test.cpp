// Synthetic ground truth: determinism, truth consistency, topology, proportions.
#include "sketchanim/eval/synth.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "sketchanim/core/skeleton.h"
#include "sketchanim/core/tracks.h"
#include "sketchanim/io/json_files.h"
#include "test_util.h"

namespace sketchanim {
namespace {

SynthOptions small(std::uint64_t seed, SynthKind kind) {
  SynthOptions o;
  o.seed = seed;
  o.kind = kind;
  o.frames = 10;
  o.videoWidth = 192;
  o.videoHeight = 160;
  o.sketchSide = 220;
  return o;
}

bool sameMat(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  return true;
}

TEST(Synth, SameSeedSameCase) {
  for (SynthKind k : {SynthKind::Biped, SynthKind::Quadruped, SynthKind::Inanimate}) {
    SynthCase a = makeSynthCase(small(7, k)), b = makeSynthCase(small(7, k));
    EXPECT_TRUE(sameMat(a.sketch, b.sketch));
    EXPECT_TRUE(sameMat(a.sketchMask, b.sketchMask));
    EXPECT_TRUE(sameMat(a.frameMask, b.frameMask));
    EXPECT_TRUE(sameMat(a.frameCutout, b.frameCutout));
    EXPECT_EQ(skeletonToJson(a.sketchSkeleton), skeletonToJson(b.sketchSkeleton));
    EXPECT_EQ(skeletonToJson(a.videoSkeleton), skeletonToJson(b.videoSkeleton));
    EXPECT_EQ(tracksToJson(a.tracks), tracksToJson(b.tracks));
    EXPECT_EQ(synthCaseJson(a), synthCaseJson(b));
    EXPECT_TRUE(sameMat(renderSynthFrame(a, 5), renderSynthFrame(b, 5)));
    // Frames can be rendered in any order.
    cv::Mat f3 = renderSynthFrame(a, 3);
    renderSynthFrame(a, 9);
    EXPECT_TRUE(sameMat(f3, renderSynthFrame(a, 3)));
  }
}

TEST(Synth, BgrFramesAreTheRenderedFramesWithoutAlpha) {
  SynthCase c = makeSynthCase(small(3, SynthKind::Inanimate));
  std::vector<cv::Mat> every = renderSynthFramesBgr(c), third = renderSynthFramesBgr(c, 3);
  ASSERT_EQ(int(every.size()), c.frames);
  ASSERT_EQ(int(third.size()), (c.frames + 2) / 3);
  for (int f : {0, c.frames - 1}) {
    std::vector<cv::Mat> ch;
    cv::split(renderSynthFrame(c, f), ch);
    ch.pop_back();
    cv::Mat bgr;
    cv::merge(ch, bgr);
    EXPECT_EQ(every[std::size_t(f)].type(), CV_8UC3);
    EXPECT_TRUE(sameMat(every[std::size_t(f)], bgr)) << "frame " << f;
  }
  EXPECT_TRUE(sameMat(third[1], every[3]));
  EXPECT_THROW(renderSynthFramesBgr(c, 0), std::invalid_argument);
}

// A blurred frame's cut-out is the frame as the camera saw it: the smear of
// the moving parts over the shutter is inside, the sharp frame-0 shape too;
// the shape (frameMask) does not change with the blur.
TEST(Synth, BlurredFrameCutoutCoversTheSmear) {
  SynthOptions o = small(2, SynthKind::Biped);
  o.motion = SynthMotion::Jump;
  o.motionBlur = true;
  SynthCase blurred = makeSynthCase(o);
  o.motionBlur = false;
  SynthCase sharp = makeSynthCase(o);
  EXPECT_TRUE(sameMat(sharp.frameMask, blurred.frameMask));
  cv::Mat inside = sharp.frameCutout > 0, smear = blurred.frameCutout > 0;
  EXPECT_LE(cv::countNonZero(inside & ~smear), cv::countNonZero(inside) / 100);
  EXPECT_GT(cv::countNonZero(smear & ~inside), cv::countNonZero(inside) / 50);
}

TEST(Synth, DifferentSeedDifferentCase) {
  SynthCase a = makeSynthCase(small(1, SynthKind::Biped)), b = makeSynthCase(small(2, SynthKind::Biped));
  EXPECT_FALSE(sameMat(a.sketch, b.sketch));
  EXPECT_NE(skeletonToJson(a.sketchSkeleton), skeletonToJson(b.sketchSkeleton));
  EXPECT_NE(tracksToJson(a.tracks), tracksToJson(b.tracks));
}

TEST(Synth, KindsHaveTheirTopology) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SynthCase b = makeSynthCase(small(seed, SynthKind::Biped));
    EXPECT_EQ(b.sketchSkeleton.jointCount(), 15);
    SynthCase q = makeSynthCase(small(seed, SynthKind::Quadruped));
    EXPECT_EQ(q.sketchSkeleton.jointCount(), 17);
  }
  for (const char* v : {"lamp", "tree", "plant"}) {
    SynthOptions o = small(4, SynthKind::Inanimate);
    o.inanimateVariant = v;
    SynthCase c = makeSynthCase(o);
    EXPECT_EQ(c.variant, v);
    EXPECT_GE(c.sketchSkeleton.jointCount(), 4);
    EXPECT_LE(c.sketchSkeleton.jointCount(), 6);
  }
  for (SynthKind k : {SynthKind::Biped, SynthKind::Quadruped, SynthKind::Inanimate}) {
    SynthCase c = makeSynthCase(small(11, k));
    EXPECT_EQ(skeletonProblem(c.sketchSkeleton), "");
    EXPECT_EQ(skeletonProblem(c.videoSkeleton), "");
    EXPECT_EQ(tracksProblem(c.tracks), "");
    EXPECT_EQ(jointOutsideImage(c.sketchSkeleton, c.sketch.cols, c.sketch.rows), "");
    EXPECT_EQ(c.sketchSkeleton.names, c.videoSkeleton.names);
    EXPECT_TRUE((c.sketchSkeleton.bones.array() == c.videoSkeleton.bones.array()).all());
    EXPECT_EQ(c.tracks.frameCount(), 10);
    EXPECT_EQ(c.sketch.type(), CV_8UC4);
    EXPECT_EQ(c.sketchMask.size(), c.sketch.size());
    EXPECT_EQ(c.frameMask.size(), cv::Size(192, 160));
    EXPECT_EQ(static_cast<int>(c.sketchPoses.size()), 10);
  }
}

TEST(Synth, UnsuitedMotionIsRefused) {
  SynthOptions o = small(1, SynthKind::Inanimate);
  o.inanimateVariant = "tree";
  o.motion = SynthMotion::Walk;
  EXPECT_THROW(makeSynthCase(o), std::invalid_argument);
  SynthOptions p = small(1, SynthKind::Biped);
  p.videoWidth = 10;
  EXPECT_THROW(makeSynthCase(p), std::invalid_argument);
}

TEST(Synth, ProportionsDifferAtLeast15Percent) {
  for (SynthKind k : {SynthKind::Biped, SynthKind::Quadruped, SynthKind::Inanimate}) {
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      SynthCase c = makeSynthCase(small(seed, k));
      std::vector<double> ls, lv;
      for (int b = 0; b < c.sketchSkeleton.boneCount(); ++b) {
        int p = c.sketchSkeleton.bones(b, 0), q = c.sketchSkeleton.bones(b, 1);
        ls.push_back((c.sketchSkeleton.joints.row(p) - c.sketchSkeleton.joints.row(q)).norm());
        lv.push_back((c.videoSkeleton.joints.row(p) - c.videoSkeleton.joints.row(q)).norm());
      }
      EXPECT_GE(boneLengthRatioDifference(ls, lv), 0.15) << "seed " << seed;
      EXPECT_NEAR(boneLengthRatioDifference(ls, lv), c.boneRatioDifference, 1e-9);
    }
  }
}

TEST(Synth, BoneRatioDifferenceKnownAnswer) {
  // Normalised: a = (0.5, 0.5), b = (0.25, 0.75): ratios 2 and 2/3.
  EXPECT_NEAR(boneLengthRatioDifference({1, 1}, {1, 3}), 1.0, 1e-12);
  EXPECT_NEAR(boneLengthRatioDifference({2, 4}, {1, 2}), 0.0, 1e-12);
}

// Truth consistency: frame 0 = input skeleton; a visible joint lies inside the
// rendered silhouette; a hidden one is covered by a part it does not belong to;
// bones keep their lengths (up to the global scale).
TEST(Synth, TruthIsConsistent) {
  int hiddenSeen = 0;
  for (SynthKind k : {SynthKind::Biped, SynthKind::Quadruped, SynthKind::Inanimate}) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      SynthCase c = makeSynthCase(small(seed, k));
      EXPECT_TRUE((c.tracks.positions[0].array() == c.videoSkeleton.joints.array()).all());
      auto owners = synthPartOwners(c);
      for (int f = 0; f < c.frames; ++f) {
        cv::Mat labels;
        cv::Mat cov = renderSynthCoverage(c, f, &labels);
        if (f == 0) {
          // The shape: half covered at the instant; the cut-out: every
          // pixel the character touches as rendered (without blur, the
          // frame's coverage), a superset.
          cv::Mat m, seen;
          cv::threshold(cov, m, 127, 255, cv::THRESH_BINARY);
          EXPECT_EQ(cv::countNonZero(m != c.frameMask), 0);
          renderSynthFrame(c, 0, &seen);
          EXPECT_EQ(cv::countNonZero((seen > 0) != c.frameCutout), 0);
          if (!c.motionBlur) {
            EXPECT_EQ(cv::countNonZero((cov > 0) != c.frameCutout), 0);
          }
          EXPECT_EQ(cv::countNonZero(c.frameMask & ~c.frameCutout), 0);
        }
        for (int j = 0; j < c.tracks.jointCount(); ++j) {
          double x = c.tracks.positions[f](j, 0), y = c.tracks.positions[f](j, 1);
          ASSERT_TRUE(x >= 0 && y >= 0 && x < c.width && y < c.height) << "joint " << j << " frame " << f;
          int px = static_cast<int>(x), py = static_cast<int>(y);
          int lab = labels.at<uchar>(py, px);
          if (c.tracks.visible[f][j]) {
            // Inside the silhouette (within one pixel of the joint).
            cv::Rect r(std::max(0, px - 1), std::max(0, py - 1), 3, 3);
            r &= cv::Rect(0, 0, c.width, c.height);
            double mx;
            cv::minMaxLoc(cov(r), nullptr, &mx);
            EXPECT_GT(mx, 127) << c.variant << " seed " << seed << " joint " << j << " frame " << f;
          } else {
            ++hiddenSeen;
            ASSERT_GT(lab, 0);
            const auto& own = owners[lab - 1];
            EXPECT_EQ(std::find(own.begin(), own.end(), j), own.end());
          }
        }
      }
    }
  }
  EXPECT_GT(hiddenSeen, 0) << "no case has an occluded joint";
}

// A moving camera (issue 10): identity at frame 0 (same truth, mask and
// picture as without), truth moved by C_f, visibility and world motion
// unchanged, coverage drawn through the camera, real background where the
// camera reveals new area.
TEST(Synth, CameraMovesTheTruthByItsSimilarity) {
  for (SynthKind k : {SynthKind::Biped, SynthKind::Quadruped}) {
    SynthOptions o = small(4, k);
    o.frames = 30;
    o.fps = 12;
    o.background = 2;  // noise texture: no blur, content everywhere
    o.noiseSigma = 0;
    o.motionBlur = false;
    SynthCase still = makeSynthCase(o);
    for (SynthCamera cam : {SynthCamera::Pan, SynthCamera::PanZoom}) {
      o.camera = cam;
      SynthCase c = makeSynthCase(o);
      ASSERT_EQ(c.frames, still.frames);
      ASSERT_EQ(c.cameraPath.size(), std::size_t(c.frames));
      EXPECT_EQ(skeletonToJson(c.videoSkeleton), skeletonToJson(still.videoSkeleton));
      EXPECT_TRUE(sameMat(c.frameMask, still.frameMask));
      EXPECT_TRUE(c.cameraPath[0].isApprox(Eigen::Matrix<double, 2, 3>::Identity()));
      // Frame 0: the same picture (up to float rounding of the composite).
      cv::Mat d;
      cv::absdiff(renderSynthFrame(c, 0), renderSynthFrame(still, 0), d);
      double mx;
      cv::minMaxLoc(d.reshape(1), nullptr, &mx);
      EXPECT_LE(mx, 1.0);
      double maxMove = 0;
      for (int f = 0; f < c.frames; ++f) {
        const Eigen::Matrix<double, 2, 3>& C = c.cameraPath[f];
        EXPECT_TRUE(C.isApprox(synthCameraAt(c, f)));
        EXPECT_EQ(c.tracks.visible[f], still.tracks.visible[f]);
        for (int j = 0; j < c.tracks.jointCount(); ++j) {
          Eigen::Vector2d w = still.tracks.positions[f].row(j).transpose();
          Eigen::Vector2d q = C.leftCols<2>() * w + C.col(2);
          EXPECT_LT((c.tracks.positions[f].row(j).transpose() - q).norm(), 1e-9);
          maxMove = std::max(maxMove, (q - w).norm());
        }
        if (cam == SynthCamera::PanZoom && f > 0) {
          double sc = std::sqrt(C.leftCols<2>().determinant());
          EXPECT_GT(std::abs(sc - 1) + std::abs(C(1, 0)), 1e-4) << "frame " << f;
        }
      }
      EXPECT_GT(maxMove, 10.0);
      // Coverage through the camera: the still coverage warped by C_f.
      const int f = c.frames - 1;
      const Eigen::Matrix<double, 2, 3>& C = c.cameraPath[f];
      cv::Mat M = (cv::Mat_<double>(2, 3) << C(0, 0), C(0, 1), C(0, 2) + 0.5 * (C(0, 0) + C(0, 1)) - 0.5, C(1, 0),
                   C(1, 1), C(1, 2) + 0.5 * (C(1, 0) + C(1, 1)) - 0.5);
      cv::Mat warped, cov = renderSynthCoverage(c, f), a, b;
      cv::warpAffine(renderSynthCoverage(still, f), warped, M, cov.size());
      cv::threshold(cov, a, 127, 255, cv::THRESH_BINARY);
      cv::threshold(warped, b, 127, 255, cv::THRESH_BINARY);
      double inter = cv::countNonZero(a & b), uni = cv::countNonZero(a | b);
      EXPECT_GT(inter / uni, 0.95);
      // Revealed area: real content, no replicated border (the noise
      // texture differs between neighbouring columns and rows).
      cv::Mat g;
      cv::cvtColor(renderSynthFrame(c, f), g, cv::COLOR_BGRA2GRAY);
      for (cv::Rect r : {cv::Rect(0, 0, 1, g.rows), cv::Rect(g.cols - 1, 0, 1, g.rows)}) {
        cv::Rect r2 = r + cv::Point(r.x == 0 ? 1 : -1, 0);
        EXPECT_GT(cv::norm(g(r), g(r2), cv::NORM_L1), 0.0);
      }
    }
  }
}

TEST(Synth, CameraNames) {
  for (SynthCamera cam : {SynthCamera::None, SynthCamera::Pan, SynthCamera::PanZoom})
    EXPECT_EQ(parseSynthCamera(synthCameraName(cam)), cam);
  EXPECT_THROW(parseSynthCamera("dolly"), std::invalid_argument);
}

TEST(Synth, SketchPosesKeepSketchBoneLengthsAtFrameZero) {
  SynthCase c = makeSynthCase(small(5, SynthKind::Biped));
  EXPECT_LT((c.sketchPoses[0] - c.sketchSkeleton.joints).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Synth, CommandWritesTheCaseDeterministically) {
  auto dir = testing::freshTempDir();
  std::vector<std::string> args = {"synth", "--seed", "3", "--kind", "quadruped", "--frames", "6",
                                   "--width", "128", "--height", "128"};
  auto a = args, b = args;
  a.insert(a.end(), {"--out", (dir / "a").string()});
  b.insert(b.end(), {"--out", (dir / "b" / "nested").string()});
  auto ra = testing::runCli(a), rb = testing::runCli(b);
  ASSERT_EQ(ra.exitCode, 0) << ra.err;
  ASSERT_EQ(rb.exitCode, 0) << rb.err;
  std::vector<std::string> expected = {"case.json",      "frame_mask.png", "sketch.png", "sketch_mask.png",
                                       "sketch_skeleton.json", "tracks.json", "video.mp4",  "video_skeleton.json"};
  EXPECT_EQ(testing::listDir(dir / "a"), expected);
  for (const auto& f : expected) {
    if (f == "video.mp4") continue;
    EXPECT_EQ(testing::readFile(dir / "a" / f), testing::readFile(dir / "b" / "nested" / f)) << f;
  }
  EXPECT_NO_THROW(readSkeleton((dir / "a" / "sketch_skeleton.json").string()));
  Tracks t = readTracks((dir / "a" / "tracks.json").string());
  EXPECT_EQ(t.frameCount(), 6);
  EXPECT_FALSE(testing::readFile(dir / "a" / "video.mp4").empty());

  testing::writeFile(dir / "file", "x");
  auto rc = testing::runCli({"synth", "--out", (dir / "file").string()});
  EXPECT_EQ(rc.exitCode, 1);
  auto rd = testing::runCli({"synth", "--kind", "fish", "--out", (dir / "c").string()});
  EXPECT_EQ(rd.exitCode, 2);
}

TEST(SynthOptions, CheckNamesTheFieldAndTheValue) {
  using sketchanim::testing::invalidArgumentMessage;
  EXPECT_EQ(invalidArgumentMessage([] { SynthOptions{}.check(); }), "");
  SynthOptions o;
  o.frames = 1;
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "SynthOptions::frames must be in 2..10000 (got 1)");
  o = {};
  o.videoWidth = 10;
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "SynthOptions::videoWidth must be in 64..2048 (got 10)");
  o = {};
  o.noiseSigma = -2;
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "SynthOptions::noiseSigma must be in [0, 64] (got -2)");
  o = {};
  o.inanimateVariant = "cactus";
  EXPECT_EQ(invalidArgumentMessage([&] { o.check(); }), "SynthOptions::inanimateVariant must be lamp, tree or plant (got 'cactus')");
  EXPECT_THROW(makeSynthCase(o), std::invalid_argument);
}

}  // namespace
}  // namespace sketchanim
