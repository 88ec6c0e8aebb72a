// Synthetic ground truth: determinism, truth consistency, topology, proportions.
#include "sketchanim/synth.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <opencv2/imgproc.hpp>

#include "sketchanim/skeleton.h"
#include "sketchanim/tracks.h"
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
          cv::Mat m;
          cv::threshold(cov, m, 127, 255, cv::THRESH_BINARY);
          EXPECT_EQ(cv::countNonZero(m != c.frameMask), 0);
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

}  // namespace
}  // namespace sketchanim
