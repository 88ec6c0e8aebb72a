// Segmentation (stages 1 and 2): a binary mask of the character in a sketch
// (paper/background model, or the alpha channel) and in the first frame of
// the driving video (GrabCut seeded by the user skeleton, or a background
// model when the background is flat or the camera is still).
// Masks are CV_8UC1, 255 inside and 0 outside, the size of the input image;
// pixel (x, y) is mask.at<uchar>(y, x). Skeleton points are pixels (x, y),
// origin at the top-left pixel corner, y down. A user-supplied mask always
// wins: callers skip these functions when the user gives one.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sketchanim/core/skeleton.h"

namespace sketchanim {

enum class SegmentStatus {
  Ok,          ///< a mask was found (warnings may still be set)
  EmptyMask,   ///< nothing was found: the mask is all 0
  BadInput,    ///< empty image or wrong type (message says which)
};

struct SegmentResult {
  cv::Mat mask;                       ///< CV_8UC1, 255 inside, 0 outside
  SegmentStatus status = SegmentStatus::Ok;
  std::string message;                ///< why, when status != Ok
  std::vector<std::string> warnings;  ///< e.g. "character touches the image border"
  std::string method;                 ///< what was used: "alpha", "paper", "grabcut", "background", "median-background"
};

/// Options of segmentSketch. Sizes given as a fraction are relative to the
/// image diagonal D, so the result does not depend on the resolution.
struct SketchSegmentOptions {
  /// Alpha path: pixels with alpha >= alphaThreshold are inside. Default 1:
  /// every visible pixel, soft edges included (the renderer keeps the alpha,
  /// so the mesh must cover all of it).
  int alphaThreshold = 1;
  /// Paper model, two estimates on a reduced copy:
  /// - the paper under strokes: the image closed (max then min filter) with a
  ///   disk of strokeScale * D, then blurred; it follows uneven light and
  ///   shadows wider than the disk. A pixel is a stroke when its darkening
  ///   1 - I/B in any colour channel exceeds darkThreshold;
  /// - the paper's tint: the median chroma (max - min channel, 0..255) of
  ///   the page. A pixel is colour when its chroma exceeds the tint's by
  ///   chromaThreshold; shadows are grey, so they never count.
  /// Wide dark fills without colour are found from their edges: their inside
  /// is enclosed by what was found and is filled as a hole (below).
  double strokeScale = 0.035;
  double darkThreshold = 0.16;
  double chromaThreshold = 40;
  /// Gaps in outlines up to closeScale * D are bridged (morphological close)
  /// to find the areas they enclose; the mask's edge follows the ink closed
  /// only by edgeCloseScale * D, so concavities (between fingers or stems)
  /// are not filled.
  double closeScale = 0.012;
  double edgeCloseScale = 0.004;
  /// Holes (paper enclosed by the drawing): holes up to keepHoleFraction of
  /// the drawing's area are filled. A larger hole is filled when it is the
  /// inside of an uncoloured body: a ring of holeRingScale * D around it
  /// reaches the paper outside the drawing on at least holeOutlineFraction of
  /// its area (the body is enclosed by a thin outline). Otherwise it is a real
  /// opening (between legs whose feet touch, under a bench's back) and stays
  /// open. keepHoleFraction = 1 fills every hole.
  double keepHoleFraction = 0.004;
  double holeRingScale = 0.025;
  double holeOutlineFraction = 0.2;
  /// A hole enclosed by thick parts is still filled when it is not the
  /// paper: its median colour is darker than the median paper outside the
  /// drawing within holePaperScale * D of it by more than holePaperDarkness
  /// (1 - I/B in any channel), or has chromaThreshold more chroma (a light
  /// grey or pastel fill wider than the paper estimate's disk). 0 turns the
  /// test off.
  double holePaperDarkness = 0.16;
  double holePaperScale = 0.08;
  /// Component rule: the largest component is the character. Another component
  /// is kept when its area is at least partMinFraction of the largest and its
  /// distance to the kept mask is at most partMaxDistance * D (a ball held in
  /// a hand, a detached hat); everything else (specks, page marks, text far
  /// away) is dropped.
  double partMinFraction = 0.002;
  double partMaxDistance = 0.04;
  /// The edge is smoothed by a Gaussian of this fraction of D and re-thresholded.
  double smoothScale = 0.002;
  /// The final mask is grown (or, negative, shrunk) by this fraction of D.
  double growScale = 0;
  /// Paper model only: a sketch whose longest side exceeds maxSide is
  /// segmented on a copy reduced (INTER_AREA) to that side; the smoothed mask
  /// is scaled back to the full size (linear) before its cut at half, then
  /// grown (growScale). The image (the texture) is untouched; a sketch no
  /// larger than maxSide is segmented as before, bit for bit. 0 works at full
  /// resolution. Session 8: 2500x2500 bench sketch 1.37 s -> 0.16 s; 30
  /// synthetic 2048 px sketches mean IoU 0.9843 at full resolution, 0.9838 /
  /// 0.9843 / 0.9841 at 800 / 1024 / 1280; the 10 real sketches scaled 3x
  /// 0.9812 at full resolution, 0.9810 / 0.9804 / 0.9807 (a few-pixel gap
  /// closed or not decides two of them).
  int maxSide = 1024;
};

/// Segments a sketch. bgra: CV_8UC4 (or CV_8UC3 BGR, treated as opaque).
/// hasAlpha: the image has a meaningful alpha channel (LoadedImage::hasAlpha);
/// then the mask is alpha >= alphaThreshold with specks dropped by the
/// component rule; otherwise the paper model above is used.
SegmentResult segmentSketch(const cv::Mat& bgra, bool hasAlpha, const SketchSegmentOptions& options = {});

struct FrameSegmentOptions {
  /// Bones are drawn as sure foreground with this thickness, a fraction of the
  /// skeleton's bounding-box diagonal (at least 3 px).
  double boneThickness = 0.03;
  /// With a background model (flat or median), bone pixels nearer to it than
  /// boneBackgroundFraction * its threshold are probable foreground only (a
  /// bone drawn across the background). 0 keeps every bone pixel sure.
  double boneBackgroundFraction = 0.35;
  /// Probable foreground: within fgMargin * (skeleton box diagonal) of a
  /// bone; elsewhere probable background; a border band of borderWidth px is
  /// sure background. With a background model, pixels like the background
  /// outside the skeleton's box grown by boxMargin are sure background.
  double fgMargin = 0.05;
  double boxMargin = 0.25;
  int borderWidth = 3;
  /// GrabCut iterations without / with a background model.
  int grabCutIterations = 5;
  int grabCutIterationsWithModel = 2;
  /// Work on an image whose longest side is at most this (GrabCut is slow);
  /// the mask is scaled back and its edge matted at full resolution.
  /// Measured on 60 synthetic frames (seeds 1-20, 3 kinds, H.264): mean IoU
  /// 0.948 at 512, 0.950 at 384, 0.950 at 256, at 1 : 0.5 : 0.27 the time.
  int maxSide = 384;
  /// Flat background: when 3/4 of the border pixels are within
  /// flatBorderTolerance (max channel difference, 0..255) of the border's
  /// median colour, that colour is the background: pixels farther than
  /// flatThreshold from it are probable foreground, pixels nearer than
  /// 0.35 * flatThreshold outside the skeleton's grown box sure background.
  /// The border test alone is fooled by a cluttered background with a
  /// uniform border: the background is flat only when the pixels farther
  /// than flatThreshold from that colour, apart from the regions of them
  /// that touch a bone (the character), are at most flatOutlierFraction of
  /// the rest of the image.
  double flatBorderTolerance = 12;
  double flatThreshold = 20;
  double flatOutlierFraction = 0.02;
  /// Still camera: with sampleFrames, the per-pixel median of the frames is the
  /// background when 90% of a border band agrees with it (no flat background
  /// found first); pixels farther than medianThreshold from it are probable
  /// foreground, as for the flat background.
  double medianThreshold = 30;
  /// A moving camera (pan, zoom, roll): before the median, each sample frame
  /// is aligned to the image by the background's motion, a similarity
  /// fitted (RANSAC) to pyramidal-LK tracks of corners outside the
  /// character's box; a frame whose fitted motion moves no image corner by
  /// alignMinMotion px (a still camera), or with fewer than alignMinCorners
  /// agreeing corners (a flat background, where alignment hardly matters),
  /// is used as it is.
  bool alignSamples = true;
  int alignMinCorners = 12;
  double alignMinMotion = 0.75;
  double alignMargin = 0.25;
  /// Skeleton prior: a bone's radius is twice the median distance to it of
  /// the first cut's pixels nearest to it; pixels farther than farFactor
  /// radii from every bone (and, with a background model, like the
  /// background) become sure background and the cut is redone. 0 turns it off.
  double farFactor = 2.0;
  /// With a background model, pixels next to the GrabCut mask that differ
  /// from the background by more than rimThreshold (anti-aliased edge pixels)
  /// are added; 0 turns this off.
  double rimThreshold = 0;
  /// Edge matting at full resolution: within edgeBand px of the mask's edge
  /// a pixel is a mix I = B + alpha (F - B) of the character's colour F
  /// (nearest pixel edgeBand px inside) and the background's B (the model,
  /// or the nearest pixel edgeBand px outside), inside when alpha >=
  /// edgeAlpha; where those two colours
  /// differ by less than edgeContrast (Euclidean, 0..255), or where the
  /// pixel is no mix of the two (farther than edgeMixTolerance |F - B| from
  /// their line: a dark outline), the label stays. edgeBand 0 turns it off.
  double edgeBand = 3;
  double edgeContrast = 40;
  double edgeMixTolerance = 0.25;
  /// The mixing fraction from which an edge pixel is inside: 0.1 keeps the
  /// soft edge, as cut-outs and the sketch masks do (every pixel the
  /// character touches; the real cases' frame masks are cut-outs). Session 8,
  /// 30 synthetic frames (seeds 1-10, H.264) against their cut-outs
  /// (SynthCase::frameCutout): 0.5 -> IoU 0.930, 0.25 -> 0.947, 0.1 -> 0.958,
  /// 0.05 -> 0.957; real s1 / s4 0.920 / 0.968 at 0.5, 0.934 / 0.970 at 0.1.
  /// 0.5 cuts at half cover (the shape, SynthCase::frameMask: 0.959).
  double edgeAlpha = 0.1;
  /// Matting passes (each moves the edge by up to edgeBand px).
  int edgePasses = 2;
  /// Holes of the GrabCut mask up to keepHoleFraction of its area are filled;
  /// larger ones stay open when most of their pixels have the background
  /// model's colour (a gap between legs), or, without a background model,
  /// when they are larger than keepHoleFractionNoModel.
  double keepHoleFraction = 0.002;
  double keepHoleFractionNoModel = 0.02;
  /// The mask's edge smoothing and component rule as in SketchSegmentOptions.
  double smoothScale = 0.002;
  double partMinFraction = 0.002;
  double partMaxDistance = 0.03;
};

/// Segments the video's first frame bgr (CV_8UC3, or CV_8UC4) seeded by the
/// user skeleton drawn on it. sampleFrames: optional frames of the same video
/// (CV_8UC3, same size), used to build a still-camera median background;
/// pass {} when not available. Throws std::invalid_argument if a joint lies
/// outside the image (callers check with jointOutsideImage first).
SegmentResult segmentFrame(const cv::Mat& bgr, const Skeleton& skeleton,
                           const std::vector<cv::Mat>& sampleFrames = {},
                           const FrameSegmentOptions& options = {});

}  // namespace sketchanim
