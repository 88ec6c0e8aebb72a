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
/// image diagonal D, so the result does not depend on the resolution. The
/// paper model (segment.cpp) finds strokes darker than the paper under them
/// or more coloured than its tint, bridges gaps in outlines to find what they
/// enclose, fills the holes that are not openings and keeps the largest
/// component with the parts near it.
struct SketchSegmentOptions {
  /// Alpha path: pixels with alpha >= alphaThreshold are inside; 1 keeps
  /// every visible pixel, soft edges included, since the renderer keeps the
  /// alpha and the mesh must cover all of it.
  int alphaThreshold = 1;
  struct Paper {
    /// A pixel is ink when its darkening 1 - I/B (B the paper under it) in
    /// any channel exceeds this: how faint a stroke still counts.
    double darkThreshold = 0.16;
    /// A pixel is ink when its chroma (max - min channel, 0..255) exceeds the
    /// paper's tint by this: colour fills count, grey shadows never do.
    double chromaThreshold = 40;
    /// A hole enclosed by thick parts is filled when its median colour is
    /// darker than the paper around it by more than this (1 - I/B): a light
    /// fill is no opening; 0 leaves such holes open.
    double holeDarkness = 0.16;
    /// The mask is grown (or, negative, shrunk) by this fraction of D, for a
    /// caller that wants a margin around the ink.
    double growScale = 0;
    /// A sketch whose longest side exceeds this is segmented on a copy
    /// reduced to it (the smoothed mask scaled back before its cut): large
    /// scans in a fraction of the time; 0 works at full resolution.
    int maxSide = 1024;
  } paper;

  /// Throws std::invalid_argument naming the first field out of range.
  void check() const;
};

/// Segments a sketch. bgra: CV_8UC4 (or CV_8UC3 BGR, treated as opaque).
/// hasAlpha: the image has a meaningful alpha channel (LoadedImage::hasAlpha);
/// then the mask is alpha >= alphaThreshold with specks dropped by the
/// component rule; otherwise the paper model above is used. Throws
/// std::invalid_argument when options.check() does.
SegmentResult segmentSketch(const cv::Mat& bgra, bool hasAlpha, const SketchSegmentOptions& options = {});

/// Options of segmentFrame: GrabCut (Rother, Kolmogorov, Blake 2004,
/// "GrabCut: interactive foreground extraction using iterated graph cuts";
/// OpenCV's cv::grabCut) seeded by the skeleton (bones sure foreground,
/// near them probable foreground),
/// with a background model when the background is flat or the camera still
/// (or moving, the sample frames aligned to the first), a second cut with
/// the skeleton prior, and the edge matted at full resolution (segment.cpp).
struct FrameSegmentOptions {
  /// GrabCut is slow: it works on a copy whose longest side is at most this,
  /// the mask scaled back and its edge matted at full resolution.
  int maxSide = 384;
  struct Background {
    /// The border test alone is fooled by a cluttered background with a
    /// uniform border: the background is flat only when the pixels unlike
    /// the border's colour, apart from those touching a bone, are at most
    /// this fraction of the rest of the image (1: the border test alone).
    double flatOutlierFraction = 0.02;
    /// A moving camera (pan, zoom, roll): each sample frame is aligned to the
    /// image by the background's motion before the median background.
    bool alignSamples = true;
  } background;
  struct Seeds {
    /// A bone drawn across the background is no proof of foreground: bone
    /// pixels nearer to the background model than this fraction of its
    /// threshold are only probable foreground (0: every bone pixel sure).
    double boneBackgroundFraction = 0.35;
    /// Skeleton prior: pixels farther than this many bone radii from every
    /// bone (and like the background) become sure background and the cut is
    /// redone, so a part of the background GrabCut took stays out; 0 off.
    double farFactor = 2.0;
  } seeds;
  struct Edge {
    /// Edge matting: within this many px of the mask's edge a pixel is a mix
    /// of the character's and the background's colours (0: no matting).
    double band = 3;
    /// The mixing fraction from which an edge pixel is inside: 0.1 keeps the
    /// soft edge, as cut-outs and the sketch masks do; 0.5 cuts at half cover.
    double alpha = 0.1;
  } edge;

  /// Throws std::invalid_argument naming the first field out of range.
  void check() const;
};

/// Segments the video's first frame bgr (CV_8UC3, or CV_8UC4) seeded by the
/// user skeleton drawn on it. sampleFrames: optional frames of the same video
/// (CV_8UC3, same size), used to build a still-camera median background;
/// pass {} when not available. Throws std::invalid_argument if a joint lies
/// outside the image (callers check with jointOutsideImage first) or when
/// options.check() does.
SegmentResult segmentFrame(const cv::Mat& bgr, const Skeleton& skeleton,
                           const std::vector<cv::Mat>& sampleFrames = {},
                           const FrameSegmentOptions& options = {});

}  // namespace sketchanim
