// Tests of sketch and frame segmentation on pictures drawn here with known
// masks: paper with uneven light and noise, outlines with gaps, uncoloured
// bodies, detached parts and specks, alpha, frames on clutter; and the CLI.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sketchanim/eval/metrics.h"
#include "sketchanim/segment/segment.h"
#include "sketchanim/core/skeleton.h"
#include "sketchanim/eval/synth.h"
#include "test_util.h"

namespace sketchanim {
namespace {

using testing::freshTempDir;
using testing::runCli;

// Paper: off-white with a strong lighting gradient, a soft shadow and noise.
cv::Mat paper(int w, int h, unsigned seed) {
  cv::Mat img(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double light = 250 - 70.0 * x / w - 30.0 * y / h;                            // gradient
      double shadow = 45 * std::exp(-std::pow((x - 0.85 * w) / (0.12 * w), 2.0));  // a soft band
      double v = light - shadow;
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(v - 12), cv::saturate_cast<uchar>(v - 4),
                                          cv::saturate_cast<uchar>(v));
    }
  cv::Mat noise(h, w, CV_16SC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0, 6);
  cv::Mat out;
  img.convertTo(out, CV_16SC3);
  out += noise;
  out.convertTo(img, CV_8UC3);
  return img;
}

struct Drawn {
  cv::Mat image;  // BGR
  cv::Mat mask;   // the truth, 255 inside
};

// A character: a filled body with an outline, an UNCOLOURED head (outline
// only, with a small gap), arms as thick strokes, a ball held near a hand
// (detached by a few pixels), a far speck of dirt.
Drawn drawCharacter(int w, int h, unsigned seed) {
  Drawn d;
  d.image = paper(w, h, seed);
  d.mask = cv::Mat::zeros(h, w, CV_8UC1);
  const cv::Scalar ink(50, 50, 55), fill(60, 140, 230), red(40, 40, 200);
  const int t = 5;  // outline thickness
  cv::Point body(w / 2, h / 2 + 30), head(w / 2, h / 2 - 70);
  cv::Size bodyAxes(70, 95);
  // Truth: the outer edge of each outline.
  cv::ellipse(d.mask, body, bodyAxes + cv::Size(t / 2, t / 2), 0, 0, 360, cv::Scalar(255), cv::FILLED);
  cv::circle(d.mask, head, 42 + t / 2, cv::Scalar(255), cv::FILLED);
  cv::line(d.mask, {w / 2 - 60, h / 2}, {w / 2 - 150, h / 2 - 40}, cv::Scalar(255), 12);
  cv::line(d.mask, {w / 2 + 60, h / 2}, {w / 2 + 150, h / 2 - 40}, cv::Scalar(255), 12);
  cv::circle(d.mask, {w / 2 + 150 + 24, h / 2 - 40 - 8}, 16, cv::Scalar(255), cv::FILLED);
  // Drawing.
  cv::ellipse(d.image, body, bodyAxes, 0, 0, 360, fill, cv::FILLED, cv::LINE_AA);
  cv::ellipse(d.image, body, bodyAxes, 0, 0, 360, ink, t, cv::LINE_AA);
  cv::ellipse(d.image, head, cv::Size(42, 42), 0, 10, 355, ink, t, cv::LINE_AA);  // 5-degree gap (~4 px)
  cv::line(d.image, {w / 2 - 60, h / 2}, {w / 2 - 150, h / 2 - 40}, red, 12, cv::LINE_AA);
  cv::line(d.image, {w / 2 + 60, h / 2}, {w / 2 + 150, h / 2 - 40}, red, 12, cv::LINE_AA);
  cv::circle(d.image, {w / 2 + 150 + 24, h / 2 - 40 - 8}, 16, cv::Scalar(40, 200, 40), cv::FILLED, cv::LINE_AA);
  // Dirt far away (not part of the truth).
  cv::circle(d.image, {25, h - 25}, 3, ink, cv::FILLED);
  return d;
}

bool isBinary(const cv::Mat& m) {
  if (m.type() != CV_8UC1) return false;
  return cv::countNonZero((m != 0) & (m != 255)) == 0;
}

TEST(SegmentSketch, PaperWithUnevenLightMatchesTruth) {
  for (unsigned seed : {1u, 2u}) {
    Drawn d = drawCharacter(480, 420, seed);
    SegmentResult r = segmentSketch(d.image, false);
    ASSERT_EQ(r.status, SegmentStatus::Ok) << r.message;
    EXPECT_EQ(r.method, "paper");
    EXPECT_TRUE(isBinary(r.mask));
    EXPECT_EQ(r.mask.size(), d.image.size());
    // Measured 0.92-0.94: the strong shadow band eats into the ball's edge.
    double iou = maskIoU(r.mask, d.mask);
    EXPECT_GE(iou, 0.90) << "seed " << seed;
    // The uncoloured head (outline with a gap) is filled.
    EXPECT_EQ(r.mask.at<uchar>(420 / 2 - 70, 480 / 2), 255);
    // The ball held near the hand is kept, the far speck dropped.
    EXPECT_EQ(r.mask.at<uchar>(420 / 2 - 48, 480 / 2 + 174), 255);
    EXPECT_EQ(r.mask.at<uchar>(420 - 25, 25), 0);
    EXPECT_TRUE(r.warnings.empty());
  }
}

TEST(SegmentSketch, BlankPaperGivesAnEmptyMask) {
  cv::Mat img = paper(300, 200, 7);
  SegmentResult r = segmentSketch(img, false);
  EXPECT_EQ(r.status, SegmentStatus::EmptyMask);
  EXPECT_EQ(cv::countNonZero(r.mask), 0);
}

TEST(SegmentSketch, RealOpeningBetweenThickPartsStaysOpen) {
  // A thick ring (like a bench's back, seat and posts around a gap): the
  // gap is paper surrounded by drawing on every side but is not a body.
  cv::Mat img(300, 300, CV_8UC3, cv::Scalar(245, 245, 245));
  cv::Mat truth = cv::Mat::zeros(300, 300, CV_8UC1);
  cv::rectangle(img, cv::Rect(40, 40, 220, 220), cv::Scalar(120, 60, 30), cv::FILLED);
  cv::rectangle(img, cv::Rect(90, 130, 120, 40), cv::Scalar(245, 245, 245), cv::FILLED);
  cv::rectangle(truth, cv::Rect(40, 40, 220, 220), cv::Scalar(255), cv::FILLED);
  cv::rectangle(truth, cv::Rect(90, 130, 120, 40), cv::Scalar(0), cv::FILLED);
  SegmentResult r = segmentSketch(img, false);
  ASSERT_EQ(r.status, SegmentStatus::Ok);
  EXPECT_EQ(r.mask.at<uchar>(150, 150), 0);
  EXPECT_GE(maskIoU(r.mask, truth), 0.97);
}

TEST(SegmentSketch, LightFillEnclosedByThickPartsIsFilled) {
  // A pot: a thick dark rim around a wide light-grey fill with darker
  // stripes. The fill is wider than the paper estimate's disk, so it passes
  // for paper pixel by pixel; as a hole it is enclosed by thick parts (like
  // an opening) but is not the paper's colour, so it is filled. The same
  // shape with the paper showing through stays open, under uneven light.
  for (bool paperInside : {false, true}) {
    cv::Mat img = paper(360, 320, 3);
    cv::Mat truth = cv::Mat::zeros(img.size(), CV_8UC1);
    const cv::Rect outer(50, 40, 260, 240), inner(80, 70, 200, 180);
    cv::Mat under = img(inner).clone();
    cv::rectangle(img, outer, cv::Scalar(60, 50, 50), cv::FILLED);
    cv::rectangle(truth, outer, cv::Scalar(255), cv::FILLED);
    if (paperInside) {
      under.copyTo(img(inner));
      truth(inner).setTo(0);
    } else {
      cv::Mat fill = img(inner);  // drawing into the view clips to it
      fill.setTo(cv::Scalar(150, 150, 150));
      for (int k = -200; k < 200; k += 14)
        cv::line(fill, {k, 0}, {k + 180, inner.height}, cv::Scalar(128, 128, 128), 2);
    }
    SegmentResult r = segmentSketch(img, false);
    ASSERT_EQ(r.status, SegmentStatus::Ok) << r.message;
    EXPECT_EQ(r.mask.at<uchar>(160, 180), paperInside ? 0 : 255) << "paper inside: " << paperInside;
    // Measured 0.998 filled, 0.962 open (the closing rounds the opening's corners).
    EXPECT_GE(maskIoU(r.mask, truth), paperInside ? 0.95 : 0.98) << "paper inside: " << paperInside;
    // Without the colour test the fill is taken for an opening.
    SketchSegmentOptions off;
    off.paper.holeDarkness = 0;
    if (!paperInside) {
      EXPECT_EQ(segmentSketch(img, false, off).mask.at<uchar>(160, 180), 0);
    }
  }
}

// A large scan (issue 4 item 7): a synthetic drawing on paper, 2048 px drawn
// and scaled to 2500 px, is segmented on a reduced copy (maxSide) and its
// mask comes back at the image's full size against the known mask.
// Measured: IoU 0.984 reduced (as at full resolution), ~1/10 of the time.
TEST(SegmentSketch, LargeSketchIsSegmentedReducedAtFullSize) {
  SynthOptions so;
  so.seed = 1;
  so.kind = SynthKind::Biped;
  so.sketchSide = 2048;
  so.transparentSketch = false;
  SynthCase c = makeSynthCase(so);
  const double f = 2500.0 / std::max(c.sketch.cols, c.sketch.rows);
  cv::Mat img, truth;
  cv::resize(c.sketch, img, cv::Size(), f, f, cv::INTER_CUBIC);
  cv::resize(c.sketchMask, truth, img.size(), 0, 0, cv::INTER_NEAREST);
  ASSERT_EQ(std::max(img.cols, img.rows), 2500);
  SegmentResult r = segmentSketch(img, false);
  ASSERT_EQ(r.status, SegmentStatus::Ok) << r.message;
  EXPECT_EQ(r.mask.size(), img.size());
  EXPECT_TRUE(isBinary(r.mask));
  EXPECT_GE(maskIoU(r.mask, truth), 0.97);
  // The reduced copy is what was segmented: the full-resolution model
  // (maxSide 0) gives a mask of the same quality, not the same bits.
  SketchSegmentOptions full;
  full.paper.maxSide = 0;
  SegmentResult rf = segmentSketch(img, false, full);
  ASSERT_EQ(rf.status, SegmentStatus::Ok);
  EXPECT_GE(maskIoU(rf.mask, truth), 0.97);
  EXPECT_GT(cv::countNonZero(r.mask != rf.mask), 0);
  // An image no larger than maxSide is segmented as it is, bit for bit.
  SynthOptions small = so;
  small.sketchSide = 800;
  SynthCase cs = makeSynthCase(small);
  SketchSegmentOptions exact;
  exact.paper.maxSide = 800;
  EXPECT_EQ(cv::countNonZero(segmentSketch(cs.sketch, false).mask != segmentSketch(cs.sketch, false, full).mask), 0);
  EXPECT_EQ(cv::countNonZero(segmentSketch(cs.sketch, false, exact).mask != segmentSketch(cs.sketch, false, full).mask), 0);
}

TEST(SegmentSketch, AlphaChannelIsUsed) {
  cv::Mat img(200, 240, CV_8UC4, cv::Scalar(255, 255, 255, 0));
  cv::Mat truth = cv::Mat::zeros(200, 240, CV_8UC1);
  // White colour on transparent: colour alone could never find it.
  cv::ellipse(img, {120, 100}, {60, 40}, 20, 0, 360, cv::Scalar(255, 255, 255, 255), cv::FILLED);
  cv::ellipse(truth, {120, 100}, {60, 40}, 20, 0, 360, cv::Scalar(255), cv::FILLED);
  img.at<cv::Vec4b>(10, 10) = cv::Vec4b(0, 0, 0, 255);  // a stray opaque pixel
  SegmentResult r = segmentSketch(img, true);
  ASSERT_EQ(r.status, SegmentStatus::Ok);
  EXPECT_EQ(r.method, "alpha");
  EXPECT_TRUE(isBinary(r.mask));
  EXPECT_GE(maskIoU(r.mask, truth), 0.99);
  EXPECT_EQ(r.mask.at<uchar>(10, 10), 0);
}

TEST(SegmentSketch, CharacterTouchingTheBorderWarns) {
  cv::Mat img(200, 200, CV_8UC3, cv::Scalar(240, 240, 240));
  cv::rectangle(img, cv::Rect(0, 60, 120, 80), cv::Scalar(30, 30, 200), cv::FILLED);
  SegmentResult r = segmentSketch(img, false);
  ASSERT_EQ(r.status, SegmentStatus::Ok);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_EQ(r.warnings[0], "character touches the image border");
}

TEST(SegmentSketch, BadInputIsReported) {
  EXPECT_EQ(segmentSketch(cv::Mat(), false).status, SegmentStatus::BadInput);
  EXPECT_EQ(segmentSketch(cv::Mat::zeros(10, 10, CV_32FC3), false).status, SegmentStatus::BadInput);
}

// A frame: a cluttered background (blocks of colour, texture) with a
// character (torso, head, limbs) and the skeleton drawn on it.
struct Frame {
  cv::Mat image, mask;
  Skeleton skeleton;
};

Skeleton figureSkeleton(double dx) {
  Skeleton s;
  s.joints.resize(6, 2);
  s.joints << 160 + dx, 80,  // head
      160 + dx, 120,         // neck
      160 + dx, 190,         // pelvis
      110 + dx, 140,         // left hand
      210 + dx, 140,         // right hand
      160 + dx, 250;         // foot
  s.bones.resize(5, 2);
  s.bones << 0, 1, 1, 2, 1, 3, 1, 4, 2, 5;
  for (int j = 0; j < 6; ++j) s.names.push_back("j" + std::to_string(j));
  return s;
}

void drawFigure(cv::Mat& img, cv::Mat& mask, double dx) {
  auto P = [&](double x, double y) { return cv::Point(static_cast<int>(x + dx), static_cast<int>(y)); };
  const cv::Scalar skin(120, 170, 230), shirt(200, 60, 40), legs(40, 40, 40);
  cv::circle(img, P(160, 80), 24, skin, cv::FILLED);
  cv::circle(mask, P(160, 80), 24, cv::Scalar(255), cv::FILLED);
  cv::rectangle(img, cv::Rect(P(130, 105), P(190, 195)), shirt, cv::FILLED);
  cv::rectangle(mask, cv::Rect(P(130, 105), P(190, 195)), cv::Scalar(255), cv::FILLED);
  for (auto [a, b] : {std::pair{P(135, 120), P(110, 140)}, std::pair{P(185, 120), P(210, 140)}}) {
    cv::line(img, a, b, shirt, 14);
    cv::line(mask, a, b, cv::Scalar(255), 14);
  }
  cv::rectangle(img, cv::Rect(P(145, 190), P(175, 255)), legs, cv::FILLED);
  cv::rectangle(mask, cv::Rect(P(145, 190), P(175, 255)), cv::Scalar(255), cv::FILLED);
}

cv::Mat clutter(int w, int h, unsigned seed) {
  cv::Mat img(h, w, CV_8UC3);
  cv::RNG rng(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(90 + 40 * std::sin(x * 0.05)),
                                          static_cast<uchar>(150 + 30 * std::cos(y * 0.04)), 110);
  for (int k = 0; k < 25; ++k) {
    cv::Point a(rng.uniform(0, w), rng.uniform(0, h));
    cv::Size s(rng.uniform(10, 60), rng.uniform(10, 60));
    cv::Scalar c(rng.uniform(60, 200), rng.uniform(120, 220), rng.uniform(60, 160));
    cv::rectangle(img, cv::Rect(a, s), c, cv::FILLED);
  }
  cv::Mat noise(h, w, CV_8UC3);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 12);
  img += noise;
  return img;
}

TEST(SegmentFrame, CharacterOnClutterWithSkeleton) {
  cv::Mat img = clutter(320, 300, 3), mask = cv::Mat::zeros(300, 320, CV_8UC1);
  drawFigure(img, mask, 0);
  SegmentResult r = segmentFrame(img, figureSkeleton(0));
  ASSERT_EQ(r.status, SegmentStatus::Ok) << r.message;
  EXPECT_EQ(r.method, "grabcut");
  EXPECT_TRUE(isBinary(r.mask));
  EXPECT_GE(maskIoU(r.mask, mask), 0.85);  // measured 0.88 (clutter with the character's colours)
}

TEST(SegmentFrame, FlatBackgroundIsModelledDirectly) {
  cv::Mat img(300, 320, CV_8UC3, cv::Scalar(250, 250, 250)), mask = cv::Mat::zeros(300, 320, CV_8UC1);
  drawFigure(img, mask, 0);
  SegmentResult r = segmentFrame(img, figureSkeleton(0));
  ASSERT_EQ(r.status, SegmentStatus::Ok);
  EXPECT_EQ(r.method, "background");
  EXPECT_GE(maskIoU(r.mask, mask), 0.97);
}

TEST(SegmentFrame, BoneAcrossTheBackgroundIsNotForcedIn) {
  // A bent arm drawn with one straight bone from the shoulder to the hand:
  // the bone crosses the flat background inside the bend. Those pixels are
  // background; with the old rule (every bone pixel sure foreground) they
  // were kept.
  cv::Mat img(300, 320, CV_8UC3, cv::Scalar(250, 250, 250)), mask = cv::Mat::zeros(300, 320, CV_8UC1);
  drawFigure(img, mask, 0);
  const cv::Scalar shirt(200, 60, 40);
  for (auto [a, b] : {std::pair{cv::Point(185, 120), cv::Point(250, 110)}, std::pair{cv::Point(250, 110), cv::Point(290, 60)}}) {
    cv::line(img, a, b, shirt, 12);
    cv::line(mask, a, b, cv::Scalar(255), 12);
  }
  Skeleton s = figureSkeleton(0);
  s.joints(4, 0) = 290;  // the right hand at the end of the bent arm
  s.joints(4, 1) = 60;
  const cv::Point inBend(228, 95);  // on the bone, off the arm
  ASSERT_EQ(mask.at<uchar>(inBend), 0);
  SegmentResult r = segmentFrame(img, s);
  ASSERT_EQ(r.status, SegmentStatus::Ok);
  EXPECT_EQ(r.method, "background");
  EXPECT_EQ(r.mask.at<uchar>(inBend), 0);
  EXPECT_GE(maskIoU(r.mask, mask), 0.96);
  FrameSegmentOptions old;
  old.seeds.boneBackgroundFraction = 0;
  EXPECT_EQ(segmentFrame(img, s, {}, old).mask.at<uchar>(inBend), 255);
}

TEST(SegmentFrame, StillCameraMedianBackground) {
  const cv::Mat bg = clutter(480, 300, 5);
  std::vector<cv::Mat> frames;
  cv::Mat truth;
  for (int k = 0; k < 7; ++k) {  // the character walks 50 px per frame
    cv::Mat f = bg.clone(), m = cv::Mat::zeros(300, 480, CV_8UC1);
    drawFigure(f, m, -70 + 50.0 * k);
    if (k == 3) truth = m;
    frames.push_back(f);
  }
  SegmentResult r = segmentFrame(frames[3], figureSkeleton(80), frames);
  ASSERT_EQ(r.status, SegmentStatus::Ok);
  EXPECT_EQ(r.method, "median-background");
  EXPECT_GE(maskIoU(r.mask, truth), 0.93);
}

// A panning camera: each frame is a window moved 7 px right and 3 px down
// per frame over a larger cluttered scene. The sample frames are aligned to
// the image by the background's motion before the median; without that
// the median blurs the clutter and shapes all over the frame are taken in.
TEST(SegmentFrame, PanningCameraAlignsTheSamplesBeforeTheMedian) {
  const cv::Mat scene = clutter(560, 340, 7);
  std::vector<cv::Mat> frames;
  cv::Mat truth;
  for (int k = 0; k < 7; ++k) {
    cv::Mat f = scene(cv::Rect(7 * k, 3 * k, 480, 300)).clone(), m = cv::Mat::zeros(300, 480, CV_8UC1);
    drawFigure(f, m, -70 + 50.0 * k);
    if (k == 3) truth = m;
    frames.push_back(f);
  }
  SegmentResult r = segmentFrame(frames[3], figureSkeleton(80), frames);
  ASSERT_EQ(r.status, SegmentStatus::Ok);
  EXPECT_EQ(r.method, "median-background");
  const double aligned = maskIoU(r.mask, truth);
  EXPECT_GE(aligned, 0.93);
  FrameSegmentOptions off;
  off.background.alignSamples = false;
  const double unaligned = maskIoU(segmentFrame(frames[3], figureSkeleton(80), frames, off).mask, truth);
  EXPECT_LT(unaligned, aligned - 0.05) << "aligned " << aligned << " unaligned " << unaligned;
}

// A synthetic case on a cluttered background whose border is mostly one
// colour (the flat-background test alone is fooled): the median of spread
// frames must be used, and shapes touching the character must stay out.
// With the old rule (the border test alone, checked below) the flat model
// was used and the shapes were taken in (IoU 0.65 on this case's H.264
// version); now about 0.96.
TEST(SegmentFrame, ClutteredSyntheticCaseUsesTheMedianBackground) {
  SynthOptions so;
  so.seed = 1;
  so.kind = SynthKind::Biped;
  so.frames = 30;
  SynthCase c = makeSynthCase(so);
  ASSERT_EQ(c.background, 3);  // cluttered shapes
  std::vector<cv::Mat> frames = renderSynthFramesBgr(c, 3);
  SegmentResult r = segmentFrame(frames[0], c.videoSkeleton, frames);
  ASSERT_EQ(r.status, SegmentStatus::Ok) << r.message;
  EXPECT_EQ(r.method, "median-background");
  EXPECT_TRUE(isBinary(r.mask));
  EXPECT_GE(maskIoU(r.mask, c.frameCutout), 0.90);
  // The old rule (the border test alone) takes the flat model and the clutter.
  FrameSegmentOptions old;
  old.background.flatOutlierFraction = 1;
  old.seeds.farFactor = 0;
  old.edge.band = 0;
  SegmentResult before = segmentFrame(frames[0], c.videoSkeleton, frames, old);
  EXPECT_EQ(before.method, "background");
  EXPECT_LT(maskIoU(before.mask, c.frameCutout), maskIoU(r.mask, c.frameCutout) - 0.05)
      << "new " << maskIoU(r.mask, c.frameCutout);
}

// Matting of the edge: a blurred disc (like a motion-blurred or defocused
// edge) on a flat background is cut where the disc covers edge.alpha of the
// pixel: by default 0.1 (the soft edge inside, as in cut-outs), with 0.5
// the sharp disc, not the halo.
TEST(SegmentFrame, BlurredEdgeIsCutAtTheMixingFraction) {
  cv::Mat img(240, 240, CV_8UC3, cv::Scalar(230, 235, 240)), cover = cv::Mat::zeros(240, 240, CV_8UC1);
  cv::circle(img, {120, 120}, 50, cv::Scalar(40, 120, 200), cv::FILLED, cv::LINE_AA);
  cv::circle(cover, {120, 120}, 50, cv::Scalar(255), cv::FILLED, cv::LINE_AA);
  const cv::Mat sharp = cover >= 128;
  cv::GaussianBlur(img, img, cv::Size(0, 0), 2.0);
  cv::GaussianBlur(cover, cover, cv::Size(0, 0), 2.0);
  Skeleton s;
  s.joints.resize(2, 2);
  s.joints << 120, 90, 120, 150;
  s.bones.resize(1, 2);
  s.bones << 0, 1;
  s.names = {"a", "b"};
  const cv::Mat soft = cover >= 0.1 * 255;
  SegmentResult r = segmentFrame(img, s);
  ASSERT_EQ(r.status, SegmentStatus::Ok) << r.message;
  EXPECT_EQ(r.method, "background");
  EXPECT_GE(maskIoU(r.mask, soft), 0.97);
  EXPECT_NEAR(cv::countNonZero(r.mask) / static_cast<double>(cv::countNonZero(soft)), 1.0, 0.03);
  FrameSegmentOptions half;
  half.edge.alpha = 0.5;
  SegmentResult h = segmentFrame(img, s, {}, half);
  EXPECT_GE(maskIoU(h.mask, sharp), 0.97);
  // Area within 3% of the sharp disc's (the soft edge alone adds ~10%).
  EXPECT_NEAR(cv::countNonZero(h.mask) / static_cast<double>(cv::countNonZero(sharp)), 1.0, 0.03);
  half.edge.band = 0;
  SegmentResult plain = segmentFrame(img, s, {}, half);
  EXPECT_LT(maskIoU(plain.mask, sharp), maskIoU(h.mask, sharp));
}

TEST(SegmentFrame, JointOutsideTheImageThrows) {
  cv::Mat img(100, 100, CV_8UC3, cv::Scalar(250, 250, 250));
  EXPECT_THROW(segmentFrame(img, figureSkeleton(0)), std::invalid_argument);
}

TEST(SegmentCli, WritesABinaryMaskAndRefusesBadInput) {
  auto dir = freshTempDir();
  Drawn d = drawCharacter(480, 420, 4);
  const std::string sketch = (dir / "sketch.png").string(), out = (dir / "mask.png").string();
  ASSERT_TRUE(cv::imwrite(sketch, d.image));
  auto ok = runCli({"segment", "--image", sketch, "--out", out});
  ASSERT_EQ(ok.exitCode, 0) << ok.err;
  cv::Mat m = cv::imread(out, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(m.empty());
  EXPECT_TRUE(isBinary(m));
  EXPECT_GE(maskIoU(m, d.mask), 0.90);

  auto missing = runCli({"segment", "--image", (dir / "nope.png").string(), "--out", out});
  EXPECT_EQ(missing.exitCode, 1);
  EXPECT_NE(missing.err.find("nope.png"), std::string::npos) << missing.err;

  auto same = runCli({"segment", "--image", sketch, "--out", sketch});
  EXPECT_EQ(same.exitCode, 1);
  EXPECT_NE(same.err.find("sketch.png"), std::string::npos) << same.err;

  const std::string blank = (dir / "blank.png").string(), blankOut = (dir / "blank_mask.png").string();
  ASSERT_TRUE(cv::imwrite(blank, paper(200, 150, 9)));
  auto empty = runCli({"segment", "--image", blank, "--out", blankOut});
  EXPECT_EQ(empty.exitCode, 1);
  EXPECT_NE(empty.err.find("blank.png"), std::string::npos) << empty.err;
  EXPECT_FALSE(std::filesystem::exists(blankOut));

  auto noSkeleton = runCli({"segment", "--image", sketch, "--out", out, "--kind", "frame"});
  EXPECT_EQ(noSkeleton.exitCode, 2);
}

TEST(SegmentCli, FrameWithSkeleton) {
  auto dir = freshTempDir();
  cv::Mat img = clutter(320, 300, 3), mask = cv::Mat::zeros(300, 320, CV_8UC1);
  drawFigure(img, mask, 0);
  const std::string frame = (dir / "frame.png").string(), out = (dir / "mask.png").string();
  const std::string skel = (dir / "k.json").string(), far = (dir / "far.json").string();
  ASSERT_TRUE(cv::imwrite(frame, img));
  testing::writeFile(skel, skeletonToJson(figureSkeleton(0)));
  auto ok = runCli({"segment", "--image", frame, "--out", out, "--kind", "frame", "--skeleton", skel});
  ASSERT_EQ(ok.exitCode, 0) << ok.err;
  EXPECT_GE(maskIoU(cv::imread(out, cv::IMREAD_GRAYSCALE), mask), 0.85);

  testing::writeFile(far, skeletonToJson(figureSkeleton(400)));
  auto outside = runCli({"segment", "--image", frame, "--out", out, "--kind", "frame", "--skeleton", far});
  EXPECT_EQ(outside.exitCode, 1);
  EXPECT_NE(outside.err.find("far.json"), std::string::npos) << outside.err;
}

TEST(SegmentCli, DebugPicturesOfMaskBoundaryAndMesh) {
  auto dir = freshTempDir();
  cv::Mat img(300, 320, CV_8UC3, cv::Scalar(250, 250, 250)), mask = cv::Mat::zeros(300, 320, CV_8UC1);
  drawFigure(img, mask, 0);
  const std::string image = (dir / "sketch.png").string(), skel = (dir / "k.json").string();
  ASSERT_TRUE(cv::imwrite(image, img));
  testing::writeFile(skel, skeletonToJson(figureSkeleton(0)));
  auto r = runCli({"segment", "--image", image, "--out", (dir / "m.png").string(), "--skeleton", skel, "--debug",
                   (dir / "debug").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  cv::Mat overlay = cv::imread((dir / "debug" / "mask_overlay.png").string());
  ASSERT_EQ(overlay.size(), img.size());
  // Outside the mask the picture is tinted; inside it is the image.
  EXPECT_NE(overlay.at<cv::Vec3b>(10, 10), img.at<cv::Vec3b>(10, 10));
  EXPECT_EQ(overlay.at<cv::Vec3b>(150, 160), img.at<cv::Vec3b>(150, 160));
  EXPECT_EQ(cv::imread((dir / "debug" / "mesh.png").string()).size(), img.size());
  // Without a skeleton there is no mesh picture.
  auto plain = runCli({"segment", "--image", image, "--out", (dir / "m2.png").string(), "--debug",
                       (dir / "debug2").string()});
  ASSERT_EQ(plain.exitCode, 0) << plain.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "debug2" / "mask_overlay.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "debug2" / "mesh.png"));
}

TEST(SegmentOptions, CheckNamesTheFieldAndTheValue) {
  using sketchanim::testing::invalidArgumentMessage;
  EXPECT_EQ(invalidArgumentMessage([] { SketchSegmentOptions{}.check(); }), "");
  EXPECT_EQ(invalidArgumentMessage([] { FrameSegmentOptions{}.check(); }), "");
  SketchSegmentOptions s;
  s.alphaThreshold = 300;
  EXPECT_EQ(invalidArgumentMessage([&] { s.check(); }), "SketchSegmentOptions::alphaThreshold must be in 0..255 (got 300)");
  s = {};
  s.paper.maxSide = 10;
  EXPECT_EQ(invalidArgumentMessage([&] { s.check(); }), "SketchSegmentOptions::paper.maxSide must be 0 or at least 64 (got 10)");
  s = {};
  s.paper.darkThreshold = 0;
  EXPECT_EQ(invalidArgumentMessage([&] { s.check(); }), "SketchSegmentOptions::paper.darkThreshold must be in (0, 1) (got 0)");
  s = {};
  s.paper.maxSide = 0;  // full resolution
  s.paper.holeDarkness = 0;  // the hole colour test off
  EXPECT_EQ(invalidArgumentMessage([&] { s.check(); }), "");
  FrameSegmentOptions f;
  f.maxSide = 8;
  EXPECT_EQ(invalidArgumentMessage([&] { f.check(); }), "FrameSegmentOptions::maxSide must be at least 32 (got 8)");
  f = {};
  f.edge.alpha = 0;
  EXPECT_EQ(invalidArgumentMessage([&] { f.check(); }), "FrameSegmentOptions::edge.alpha must be in (0, 1] (got 0)");
  f = {};
  f.seeds.farFactor = -1;
  EXPECT_EQ(invalidArgumentMessage([&] { f.check(); }), "FrameSegmentOptions::seeds.farFactor must be in [0, 100] (got -1)");
  f = {};
  f.background.flatOutlierFraction = 1.5;
  EXPECT_EQ(invalidArgumentMessage([&] { f.check(); }),
            "FrameSegmentOptions::background.flatOutlierFraction must be in [0, 1] (got 1.5)");
  // The entry functions check their options.
  const cv::Mat img(64, 64, CV_8UC3, cv::Scalar(255, 255, 255));
  s = {};
  s.paper.growScale = 1;
  EXPECT_THROW(segmentSketch(img, false, s), std::invalid_argument);
  f = {};
  f.edge.band = -1;
  Skeleton k;
  k.joints.resize(2, 2);
  k.joints << 10, 10, 50, 50;
  k.bones.resize(1, 2);
  k.bones << 0, 1;
  EXPECT_THROW(segmentFrame(img, k, {}, f), std::invalid_argument);
}

}  // namespace
}  // namespace sketchanim
