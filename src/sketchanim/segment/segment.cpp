// Sketch and video-frame segmentation (see segment.h).
#include "sketchanim/segment/segment.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "sketchanim/core/option_check.h"
#include "sketchanim/geometry/segment_point.h"
#include "sketchanim/vision/camera_motion.h"

namespace sketchanim {

namespace {

// The paper model's fixed tuning; sizes are fractions of the image diagonal D.
namespace paper_model {
constexpr double kStrokeScale = 0.035;       // closing disk of the paper estimate: wider than strokes, narrower than shadows
constexpr double kCloseScale = 0.012;        // gaps in outlines up to this are bridged to find what they enclose
constexpr double kEdgeCloseScale = 0.004;    // the edge follows the ink closed only this much: concavities stay open
constexpr double kKeepHoleFraction = 0.004;  // holes up to this fraction of the drawing's area are filled
constexpr double kHoleRingScale = 0.025;     // a ring this wide around a larger hole ...
constexpr double kHoleOutlineFraction = 0.2; // ... reaching the paper outside on this much of it: a thin outline's inside
constexpr double kHolePaperScale = 0.08;     // a hole's colour is compared with the paper within this of it
constexpr double kPartMinFraction = 0.002;   // parts of at least this fraction of the largest component ...
constexpr double kPartMaxDistance = 0.04;    // ... within this of it are kept (a held ball, a detached hat)
constexpr double kSmoothScale = 0.002;       // Gaussian edge smoothing
static_assert(kEdgeCloseScale <= kCloseScale);
}  // namespace paper_model

// The frame segmentation's fixed tuning.
namespace frame_model {
constexpr double kBoneThickness = 0.03;       // bones drawn this thick (of the skeleton box's diagonal, >= 3 px)
constexpr double kFgMargin = 0.05;            // probable foreground within this (of that diagonal) of a bone
constexpr double kBoxMargin = 0.25;           // like-background pixels outside the skeleton box grown by this are sure background
constexpr int kBorderWidth = 3;               // border band of sure background, px
constexpr int kGrabCutIterations = 5;         // without a background model
constexpr int kGrabCutIterationsWithModel = 2;
constexpr double kFlatBorderTolerance = 12;   // 3/4 of the border this near its median colour (0..255): maybe flat
constexpr double kFlatThreshold = 20;         // farther from the flat colour: probable foreground
constexpr double kMedianThreshold = 30;       // farther from the median background: probable foreground
constexpr int kAlignMinCorners = 12;          // fewer agreeing background corners: a sample used unaligned
constexpr double kAlignMinMotion = 0.75;      // a fit moving no image corner this far (px): a still camera
constexpr double kAlignMargin = 0.25;         // corners outside the skeleton box grown by this
constexpr double kEdgeContrast = 40;          // matting: colours F and B nearer than this keep the label
constexpr double kEdgeMixTolerance = 0.25;    // matting: farther than this |F - B| from their line (an outline) keeps it
constexpr int kEdgePasses = 2;                // each moves the edge by up to the band
constexpr double kKeepHoleFraction = 0.002;   // holes up to this fraction of the mask are filled
constexpr double kKeepHoleFractionNoModel = 0.02;  // without a model, larger holes stay open
constexpr double kSmoothScale = 0.002;        // Gaussian edge smoothing
constexpr double kPartMinFraction = 0.002;    // the component rule as for sketches ...
constexpr double kPartMaxDistance = 0.03;     // ... with a shorter reach
}  // namespace frame_model

int scaled(double fraction, double diagonal, int minimum) {
  return std::max(minimum, static_cast<int>(std::lround(fraction * diagonal)));
}

cv::Mat disk(int radius) {
  radius = std::max(0, radius);
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

// The colour channels of a BGRA, BGR or grey image as BGR: alpha dropped (not
// composited), grey repeated; a BGR image is returned as it is (shared).
cv::Mat dropAlpha(const cv::Mat& img) {
  if (img.channels() == 3) return img;
  cv::Mat out;
  if (img.channels() == 4)
    cv::cvtColor(img, out, cv::COLOR_BGRA2BGR);
  else
    cv::cvtColor(img, out, cv::COLOR_GRAY2BGR);
  return out;
}

// Fills holes of bin (0/255): regions of 0 not connected to the image border.
// A hole is left open when keep(holeMask, area) says so.
template <class Keep>
cv::Mat fillHoles(const cv::Mat& bin, Keep keep) {
  cv::Mat padded;
  cv::copyMakeBorder(bin, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat background = padded == 0;
  cv::Mat labels, stats, centroids;
  int count = cv::connectedComponentsWithStats(background, labels, stats, centroids, 4, CV_32S);
  int outside = labels.at<int>(0, 0);
  cv::Mat out = padded.clone();
  for (int l = 1; l < count; ++l) {
    if (l == outside) continue;
    cv::Rect box(stats.at<int>(l, cv::CC_STAT_LEFT), stats.at<int>(l, cv::CC_STAT_TOP),
                 stats.at<int>(l, cv::CC_STAT_WIDTH), stats.at<int>(l, cv::CC_STAT_HEIGHT));
    cv::Mat hole = labels(box) == l;
    cv::Rect inner = box - cv::Point(1, 1);
    if (keep(hole, inner, stats.at<int>(l, cv::CC_STAT_AREA))) continue;
    out(box).setTo(255, hole);
  }
  return out(cv::Rect(1, 1, bin.cols, bin.rows)).clone();
}

// Per-channel median of the BGR pixels of img under mask (both the same size).
cv::Vec3f medianColour(const cv::Mat& img, const cv::Mat& mask) {
  std::array<std::vector<uchar>, 3> v;
  for (int y = 0; y < img.rows; ++y) {
    const cv::Vec3b* ir = img.ptr<cv::Vec3b>(y);
    const uchar* mr = mask.ptr<uchar>(y);
    for (int x = 0; x < img.cols; ++x)
      if (mr[x])
        for (int c = 0; c < 3; ++c) v[static_cast<size_t>(c)].push_back(ir[x][c]);
  }
  cv::Vec3f out(0, 0, 0);
  for (int c = 0; c < 3; ++c) {
    auto& ch = v[static_cast<size_t>(c)];
    if (ch.empty()) continue;
    std::nth_element(ch.begin(), ch.begin() + static_cast<long>(ch.size() / 2), ch.end());
    out[c] = ch[ch.size() / 2];
  }
  return out;
}

cv::Mat fillAllHoles(const cv::Mat& bin) {
  return fillHoles(bin, [](const cv::Mat&, const cv::Rect&, int) { return false; });
}

// The component rule: the largest component (or those touching `seeds`) plus
// components of at least minFraction of its area within maxDistance px of
// what is kept. Returns the kept mask.
cv::Mat selectComponents(const cv::Mat& bin, double minFraction, double maxDistance,
                         const cv::Mat& seeds = cv::Mat()) {
  cv::Mat labels, stats, centroids;
  int count = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  if (count <= 1) return cv::Mat::zeros(bin.size(), CV_8UC1);
  std::vector<char> kept(static_cast<size_t>(count), 0);
  int largest = 1;
  for (int l = 2; l < count; ++l)
    if (stats.at<int>(l, cv::CC_STAT_AREA) > stats.at<int>(largest, cv::CC_STAT_AREA)) largest = l;
  int mainArea = 0;
  if (!seeds.empty()) {
    std::vector<int> hits(static_cast<size_t>(count), 0);
    for (int y = 0; y < bin.rows; ++y) {
      const int* lr = labels.ptr<int>(y);
      const uchar* sr = seeds.ptr<uchar>(y);
      for (int x = 0; x < bin.cols; ++x)
        if (sr[x] && lr[x] > 0) ++hits[static_cast<size_t>(lr[x])];
    }
    for (int l = 1; l < count; ++l)
      if (hits[static_cast<size_t>(l)] > 0) {
        kept[static_cast<size_t>(l)] = 1;
        mainArea = std::max(mainArea, stats.at<int>(l, cv::CC_STAT_AREA));
      }
  }
  if (mainArea == 0) {
    kept[static_cast<size_t>(largest)] = 1;
    mainArea = stats.at<int>(largest, cv::CC_STAT_AREA);
  }
  auto keptMask = [&]() {
    cv::Mat m = cv::Mat::zeros(bin.size(), CV_8UC1);
    for (int y = 0; y < bin.rows; ++y) {
      const int* lr = labels.ptr<int>(y);
      uchar* mr = m.ptr<uchar>(y);
      for (int x = 0; x < bin.cols; ++x)
        if (lr[x] > 0 && kept[static_cast<size_t>(lr[x])]) mr[x] = 255;
    }
    return m;
  };
  const double minArea = minFraction * mainArea;
  for (int round = 0; round < 4; ++round) {
    cv::Mat dist;
    cv::distanceTransform(keptMask() == 0, dist, cv::DIST_L2, cv::DIST_MASK_5);
    std::vector<float> nearest(static_cast<size_t>(count), 1e30f);
    for (int y = 0; y < bin.rows; ++y) {
      const int* lr = labels.ptr<int>(y);
      const float* dr = dist.ptr<float>(y);
      for (int x = 0; x < bin.cols; ++x) {
        int l = lr[x];
        if (l > 0 && !kept[static_cast<size_t>(l)]) nearest[static_cast<size_t>(l)] = std::min(nearest[static_cast<size_t>(l)], dr[x]);
      }
    }
    bool added = false;
    for (int l = 1; l < count; ++l) {
      if (kept[static_cast<size_t>(l)]) continue;
      if (stats.at<int>(l, cv::CC_STAT_AREA) >= minArea && nearest[static_cast<size_t>(l)] <= maxDistance) {
        kept[static_cast<size_t>(l)] = 1;
        added = true;
      }
    }
    if (!added) break;
  }
  return keptMask();
}

// Gaussian smoothing of a 0/255 mask's edge, re-thresholded at half.
cv::Mat smoothEdge(const cv::Mat& bin, double sigma) {
  if (sigma < 0.5) return bin.clone();
  cv::Mat f;
  cv::GaussianBlur(bin, f, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  return f >= 128;
}

bool touchesBorder(const cv::Mat& bin) {
  if (bin.empty()) return false;
  return cv::countNonZero(bin.row(0)) > 0 || cv::countNonZero(bin.row(bin.rows - 1)) > 0 ||
         cv::countNonZero(bin.col(0)) > 0 || cv::countNonZero(bin.col(bin.cols - 1)) > 0;
}

void finish(SegmentResult& res) {
  if (cv::countNonZero(res.mask) == 0) {
    res.status = SegmentStatus::EmptyMask;
    res.message = "mask is empty";
    res.warnings.push_back("mask is empty");
  } else if (touchesBorder(res.mask)) {
    res.warnings.push_back("character touches the image border");
  }
}

// The Gaussian-smoothed 0/255 mask before its cut at half (smoothEdge cuts it).
cv::Mat softEdge(const cv::Mat& bin, double sigma) {
  cv::Mat f = bin.clone();
  if (sigma >= 0.5) cv::GaussianBlur(bin, f, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  return f;
}

// Paper background per channel (CV_32FC3), estimated on a reduced copy: a
// closing (max then min filter) with a disk of `scale` times the diagonal,
// which removes strokes thinner than the disk but follows shadows wider than
// it, then blurred.
cv::Mat estimatePaper(const cv::Mat& bgr, double scale) {
  const double longSide = std::max(bgr.cols, bgr.rows);
  const double factor = std::min(1.0, 256.0 / longSide);
  cv::Mat small;
  cv::resize(bgr, small, cv::Size(), factor, factor, cv::INTER_AREA);
  const double diag = std::hypot(small.cols, small.rows);
  int r = scaled(scale, diag, 1);
  cv::Mat bg;
  cv::morphologyEx(small, bg, cv::MORPH_CLOSE, disk(r), cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  cv::GaussianBlur(bg, bg, cv::Size(0, 0), std::max(1.0, 0.5 * r), 0, cv::BORDER_REPLICATE);
  cv::Mat bgF;
  bg.convertTo(bgF, CV_32F);
  cv::resize(bgF, bgF, bgr.size(), 0, 0, cv::INTER_LINEAR);
  return bgF;
}

// Colour of the nearest pixel where `from` is non-zero, for every pixel (CV_8UC3).
cv::Mat nearestColour(const cv::Mat& bgr, const cv::Mat& from, cv::Mat* distance = nullptr) {
  cv::Mat dist, labels;
  cv::distanceTransform(from == 0, dist, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  if (distance) *distance = dist;
  std::vector<cv::Vec3b> colourOf(static_cast<size_t>(cv::countNonZero(from)) + 2, cv::Vec3b(0, 0, 0));
  for (int y = 0; y < bgr.rows; ++y) {
    const uchar* fr = from.ptr<uchar>(y);
    const int* lr = labels.ptr<int>(y);
    for (int x = 0; x < bgr.cols; ++x)
      if (fr[x]) {
        size_t l = static_cast<size_t>(lr[x]);
        if (l >= colourOf.size()) colourOf.resize(l + 1);
        colourOf[l] = bgr.at<cv::Vec3b>(y, x);
      }
  }
  cv::Mat out(bgr.size(), CV_8UC3);
  for (int y = 0; y < bgr.rows; ++y) {
    const int* lr = labels.ptr<int>(y);
    cv::Vec3b* orow = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      size_t l = static_cast<size_t>(lr[x]);
      orow[x] = l < colourOf.size() ? colourOf[l] : cv::Vec3b(0, 0, 0);
    }
  }
  return out;
}

// Edge refinement by matting: in a band of `band` px on both sides of the
// mask's edge, an edge pixel mixes the character's colour F (its nearest
// pixel well inside the mask) with the background's B (the model, or the
// nearest pixel well outside): I = B + alpha (F - B), the compositing
// equation (Porter & Duff 1984, "Compositing digital images"), alpha its
// least-squares solution for known F and B as in Chuang, Curless, Salesin,
// Szeliski 2001, "A Bayesian approach to digital matting". It is inside when
// alpha >= minAlpha (1/2: the edge lands where an anti-aliased or
// motion-blurred edge is half covered). Pixels that are no such mix (farther
// than mixTolerance |F - B| from the line: a dark outline), where F and B
// differ by less than minContrast (Euclidean, 0..255), or far from any inner
// pixel (thin parts) keep their label.
cv::Mat refineEdge(const cv::Mat& bgr, const cv::Mat& bin, const cv::Mat& model, int band, double minContrast,
                   double mixTolerance, double minAlpha) {
  cv::Mat inner, outer;
  cv::erode(bin, inner, disk(band));
  cv::dilate(bin, outer, disk(band));
  outer = outer == 0;
  if (cv::countNonZero(inner) == 0 || cv::countNonZero(outer) == 0) return bin;
  cv::Mat innerDist;
  cv::Mat F = nearestColour(bgr, inner, &innerDist);
  cv::Mat B = model.empty() ? nearestColour(bgr, outer) : model;
  cv::Mat out = bin.clone();
  const double minC2 = minContrast * minContrast;
  for (int y = 0; y < bgr.rows; ++y) {
    const uchar* ir = inner.ptr<uchar>(y);
    const uchar* orow = outer.ptr<uchar>(y);
    const cv::Vec3b* pr = bgr.ptr<cv::Vec3b>(y);
    const cv::Vec3b* fr = F.ptr<cv::Vec3b>(y);
    const cv::Vec3b* br = B.ptr<cv::Vec3b>(y);
    uchar* res = out.ptr<uchar>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      if (ir[x] || orow[x]) continue;
      if (innerDist.at<float>(y, x) > 2 * band + 1) continue;  // a thin part: no colour of its own nearby
      double ib = 0, fb = 0, dot = 0;
      for (int c = 0; c < 3; ++c) {
        double f = static_cast<double>(fr[x][c]) - br[x][c];
        double i = static_cast<double>(pr[x][c]) - br[x][c];
        fb += f * f;
        ib += i * i;
        dot += i * f;
      }
      if (fb < minC2) continue;
      const double alpha = dot / fb;
      const double residual2 = std::max(0.0, ib - alpha * alpha * fb);  // |I - B - alpha (F - B)|^2
      if (residual2 > mixTolerance * mixTolerance * fb) continue;      // not a mix of F and B (an outline)
      res[x] = alpha >= minAlpha ? 255 : 0;
    }
  }
  return out;
}

SegmentResult segmentAlpha(const cv::Mat& bgra, const SketchSegmentOptions& opt) {
  SegmentResult res;
  res.method = "alpha";
  std::vector<cv::Mat> ch;
  cv::split(bgra, ch);
  cv::Mat bin = ch[3] >= opt.alphaThreshold;
  const double diag = std::hypot(bgra.cols, bgra.rows);
  // Drop specks only; keep every sizeable part (the alpha is the artist's intent).
  res.mask = selectComponents(bin, paper_model::kPartMinFraction, 0.25 * diag);
  finish(res);
  return res;
}

// Grows (or, negative, shrinks) a 0/255 mask by a disk of `by` px, rounded.
void growMask(cv::Mat& bin, double by) {
  const int grow = static_cast<int>(std::lround(by));
  if (grow > 0) cv::dilate(bin, bin, disk(grow));
  if (grow < 0) cv::erode(bin, bin, disk(-grow));
}

// ---- The paper model (see SketchSegmentOptions) ----

// The paper's tint: the median chroma of a reduced copy (paper covers most of a page).
float paperTint(const cv::Mat& denoised) {
  cv::Mat small;
  cv::resize(denoised, small, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
  std::vector<float> c;
  c.reserve(small.total());
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x) {
      cv::Vec3b p = small.at<cv::Vec3b>(y, x);
      c.push_back(static_cast<float>(std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]})));
    }
  if (c.empty()) return 0;
  std::nth_element(c.begin(), c.begin() + static_cast<long>(c.size() / 2), c.end());
  return c[c.size() / 2];
}

// Ink: darker than the paper under it (follows shadows) in any channel, or
// more chroma than the paper's tint (a shadow has none).
cv::Mat inkMask(const cv::Mat& denoised, const cv::Mat& paper, float paperChroma,
                const SketchSegmentOptions::Paper& opt) {
  cv::Mat img;
  denoised.convertTo(img, CV_32F);
  cv::Mat ink(denoised.size(), CV_8UC1);
  for (int y = 0; y < denoised.rows; ++y) {
    const cv::Vec3f* ir = img.ptr<cv::Vec3f>(y);
    const cv::Vec3f* pr = paper.ptr<cv::Vec3f>(y);
    uchar* out = ink.ptr<uchar>(y);
    for (int x = 0; x < denoised.cols; ++x) {
      float dark = 0;
      for (int c = 0; c < 3; ++c) dark = std::max(dark, 1.0f - ir[x][c] / std::max(pr[x][c], 1.0f));
      float chroma = std::max({ir[x][0], ir[x][1], ir[x][2]}) - std::min({ir[x][0], ir[x][1], ir[x][2]});
      out[x] = (dark > opt.darkThreshold || chroma - paperChroma > opt.chromaThreshold) ? 255 : 0;
    }
  }
  return ink;
}

// The ink closed with a disk of scale / 2 times the diagonal (neutral border:
// parts at the edge stay), then opened with a tiny disk so that isolated
// noise pixels bridge nothing.
cv::Mat closeInk(const cv::Mat& ink, double scale, double diag) {
  cv::Mat out;
  int r = scaled(scale * 0.5, diag, 1);
  cv::morphologyEx(ink, out, cv::MORPH_CLOSE, disk(r));
  cv::morphologyEx(out, out, cv::MORPH_OPEN, disk(1));
  return out;
}

// Whether a hole of the closed ink (larger than the small ones always
// filled) is a real opening (between legs whose feet touch, under a bench's
// back) that stays open. An uncoloured body's inside is enclosed by a thin
// outline: a ring around it soon reaches the paper outside. An opening is
// enclosed by thick parts and shows the paper; a light fill (a grey pot, a
// pale shirt, wider than the paper estimate's disk) does not: its median
// colour is compared with the paper outside the drawing around it.
struct HoleJudge {
  const cv::Mat& closed;    // the closed ink
  const cv::Mat& filled;    // closed with every hole filled
  const cv::Mat& denoised;  // the image
  double area, diag;
  int ringWidth;
  const SketchSegmentOptions::Paper& opt;

  bool isOpening(const cv::Mat& hole, const cv::Rect& box) const {
    cv::Rect grown(box.x - ringWidth, box.y - ringWidth, box.width + 2 * ringWidth, box.height + 2 * ringWidth);
    grown &= cv::Rect(0, 0, closed.cols, closed.rows);
    cv::Mat holeFull = cv::Mat::zeros(grown.size(), CV_8UC1);
    hole.copyTo(holeFull(box - grown.tl()));
    cv::Mat ring;
    cv::dilate(holeFull, ring, disk(ringWidth));
    ring &= ~holeFull;
    double ringArea = cv::countNonZero(ring);
    double outside = cv::countNonZero(ring & (filled(grown) == 0));
    if (outside >= paper_model::kHoleOutlineFraction * ringArea) return false;
    if (opt.holeDarkness <= 0) return true;
    const int reach = std::max(ringWidth, scaled(paper_model::kHolePaperScale, diag, 4));
    cv::Rect around(box.x - reach, box.y - reach, box.width + 2 * reach, box.height + 2 * reach);
    around &= cv::Rect(0, 0, closed.cols, closed.rows);
    const cv::Mat paperAround = filled(around) == 0;
    if (cv::countNonZero(paperAround) < 16) return true;
    const cv::Vec3f holeColour = medianColour(denoised(box), hole);
    const cv::Vec3f paperColour = medianColour(denoised(around), paperAround);
    float dark = 0;
    for (int c = 0; c < 3; ++c) dark = std::max(dark, 1.0f - holeColour[c] / std::max(paperColour[c], 1.0f));
    const auto chroma = [](const cv::Vec3f& v) { return std::max({v[0], v[1], v[2]}) - std::min({v[0], v[1], v[2]}); };
    const bool fill = dark > opt.holeDarkness || chroma(holeColour) - chroma(paperColour) > opt.chromaThreshold;
    return !fill;
  }
};

// The paper model on a BGR image: its mask before the edge is smoothed.
// Two closings: a wide one bridges gaps in outlines so that enclosed areas
// can be found, a narrow one makes the edge. The wide closing also fills
// every concavity narrower than its disk (between fingers, stems and
// leaves); only its pixels next to enclosed areas (the bridged gaps) are
// kept. Wide dark fills without colour are found from their edges: their
// inside is enclosed by what was found and is filled as a hole.
cv::Mat paperModel(const cv::Mat& bgr, const SketchSegmentOptions::Paper& opt) {
  using namespace paper_model;
  const double diag = std::hypot(bgr.cols, bgr.rows);
  cv::Mat denoised;
  cv::GaussianBlur(bgr, denoised, cv::Size(0, 0), std::max(0.8, 0.0012 * diag));
  const cv::Mat paper = estimatePaper(denoised, kStrokeScale);
  const cv::Mat ink = inkMask(denoised, paper, paperTint(denoised), opt);
  const int closeR = scaled(kCloseScale * 0.5, diag, 1);
  const cv::Mat closed = selectComponents(closeInk(ink, kCloseScale, diag), kPartMinFraction, kPartMaxDistance * diag);
  const cv::Mat tight = closeInk(ink, kEdgeCloseScale, diag) & closed;
  const double area = cv::countNonZero(closed);
  const cv::Mat filled = fillAllHoles(closed);
  const HoleJudge judge{closed, filled, denoised, area, diag, scaled(kHoleRingScale, diag, 2), opt};
  const cv::Mat withHoles = fillHoles(closed, [&](const cv::Mat& hole, const cv::Rect& box, int holeArea) {
    return holeArea > kKeepHoleFraction * area && judge.isOpening(hole, box);
  });
  const cv::Mat holes = withHoles & ~closed;
  cv::Mat nearHoles;
  cv::dilate(holes, nearHoles, disk(closeR + 1));
  return tight | holes | (closed & nearHoles);
}

}  // namespace

void SketchSegmentOptions::check() const {
  const auto fail = [](const char* field, double v, const char* want) { throwBadOption("SketchSegmentOptions", field, v, want); };
  if (alphaThreshold < 0 || alphaThreshold > 255) fail("alphaThreshold", alphaThreshold, "in 0..255");
  if (!(paper.darkThreshold > 0 && paper.darkThreshold < 1)) fail("paper.darkThreshold", paper.darkThreshold, "in (0, 1)");
  if (!(paper.chromaThreshold >= 0 && paper.chromaThreshold <= 255))
    fail("paper.chromaThreshold", paper.chromaThreshold, "in 0..255");
  if (!(paper.holeDarkness >= 0 && paper.holeDarkness < 1)) fail("paper.holeDarkness", paper.holeDarkness, "in [0, 1)");
  if (!(std::abs(paper.growScale) <= 0.25)) fail("paper.growScale", paper.growScale, "in [-0.25, 0.25]");
  if (paper.maxSide != 0 && paper.maxSide < 64) fail("paper.maxSide", paper.maxSide, "0 or at least 64");
}

SegmentResult segmentSketch(const cv::Mat& image, bool hasAlpha, const SketchSegmentOptions& opt) {
  opt.check();
  SegmentResult res;
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 3 && image.channels() != 4 && image.channels() != 1)) {
    res.status = SegmentStatus::BadInput;
    res.message = "expected a non-empty 8-bit BGR or BGRA image";
    return res;
  }
  if (hasAlpha && image.channels() == 4) return segmentAlpha(image, opt);

  res.method = "paper";
  const cv::Mat bgr = dropAlpha(image);
  const double diag = std::hypot(bgr.cols, bgr.rows);
  const int longSide = std::max(bgr.cols, bgr.rows);
  if (opt.paper.maxSide > 0 && longSide > opt.paper.maxSide) {
    // A large sketch: the model on a reduced copy (its sizes are fractions of
    // the diagonal), the smoothed mask scaled back with its edge interpolated.
    const double f = static_cast<double>(opt.paper.maxSide) / longSide;
    const cv::Size reduced(std::max(1, static_cast<int>(std::lround(bgr.cols * f))),
                           std::max(1, static_cast<int>(std::lround(bgr.rows * f))));
    cv::Mat small, up;
    cv::resize(bgr, small, reduced, 0, 0, cv::INTER_AREA);
    const double smallDiag = std::hypot(small.cols, small.rows);
    cv::resize(softEdge(paperModel(small, opt.paper), paper_model::kSmoothScale * smallDiag), up, bgr.size(), 0, 0,
               cv::INTER_LINEAR);
    res.mask = up >= 128;
  } else {
    res.mask = smoothEdge(paperModel(bgr, opt.paper), paper_model::kSmoothScale * diag);
  }
  growMask(res.mask, opt.paper.growScale * diag);
  finish(res);
  return res;
}

namespace {

// GrabCut on the part of the image that is not sure background (plus a
// margin, so the pairwise terms at its edge still see their sure-background
// neighbours): with a background model most of a frame is fixed, and the cut
// there cannot change. The colour models are then learnt from the pixels
// around the character, which is where they matter.
void cutInside(const cv::Mat& bgr, cv::Mat& gc, cv::Mat& bgdModel, cv::Mat& fgdModel, int iterations, int mode) {
  // GrabCut seeds its colour models' k-means from the thread's cv::theRNG(),
  // whose state depends on everything that ran before on the thread: a fixed
  // state makes the cut depend on its inputs only (docs/experiments/segmentation.md).
  struct FixedRng {
    std::uint64_t saved = cv::theRNG().state;
    FixedRng() { cv::theRNG().state = 0x5eed5eedULL; }
    ~FixedRng() { cv::theRNG().state = saved; }
  } fixedRng;
  const int margin = 8;
  cv::Rect roi = cv::boundingRect(gc != cv::GC_BGD);
  roi = cv::Rect(roi.x - margin, roi.y - margin, roi.width + 2 * margin, roi.height + 2 * margin) &
        cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (roi.area() >= 0.9 * bgr.total()) {
    cv::grabCut(bgr, gc, cv::Rect(), bgdModel, fgdModel, iterations, mode);
    return;
  }
  cv::Mat part = gc(roi).clone();
  cv::grabCut(bgr(roi), part, cv::Rect(), bgdModel, fgdModel, iterations, mode);
  part.copyTo(gc(roi));
}

// ---- Frame segmentation (see FrameSegmentOptions) ----

// Max channel |a - b| per pixel, CV_32F.
cv::Mat maxAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  std::vector<cv::Mat> ch;
  cv::split(d, ch);
  cv::Mat m = cv::max(cv::max(ch[0], ch[1]), ch[2]);
  cv::Mat f;
  m.convertTo(f, CV_32F);
  return f;
}

// The skeleton drawn at the working size: the seeds of the cut.
struct SkeletonSeeds {
  std::vector<cv::Point> joints;  // at the working size
  cv::Rect box;                   // the joints' bounding box
  double diag = 8;                // its diagonal (at least 8)
  int thick = 3;                  // bone line thickness
  cv::Mat bones;                  // CV_8UC1, 255 on the bones
  cv::Rect grownBox;              // box grown by kBoxMargin, inside the image
};

SkeletonSeeds drawSeeds(const Skeleton& skeleton, double factor, cv::Size size) {
  SkeletonSeeds s;
  for (int j = 0; j < skeleton.jointCount(); ++j)
    s.joints.emplace_back(static_cast<int>(std::floor(skeleton.joints(j, 0) * factor)),
                          static_cast<int>(std::floor(skeleton.joints(j, 1) * factor)));
  s.box = cv::boundingRect(s.joints);
  s.diag = std::max(8.0, std::hypot(s.box.width, s.box.height));
  s.thick = std::max(3, static_cast<int>(std::lround(frame_model::kBoneThickness * s.diag)));
  s.bones = cv::Mat::zeros(size, CV_8UC1);
  for (int b = 0; b < skeleton.boneCount(); ++b)
    cv::line(s.bones, s.joints[static_cast<size_t>(skeleton.bones(b, 0))],
             s.joints[static_cast<size_t>(skeleton.bones(b, 1))], cv::Scalar(255), s.thick, cv::LINE_8);
  const int margin = static_cast<int>(std::lround(frame_model::kBoxMargin * s.diag));
  s.grownBox = cv::Rect(s.box.x - margin, s.box.y - margin, s.box.width + 2 * margin, s.box.height + 2 * margin) &
               cv::Rect(0, 0, size.width, size.height);
  return s;
}

// A background model at the working size, when there is one.
struct BackgroundModel {
  cv::Mat diff;        // CV_32F, max channel |I - B|; empty: no model
  cv::Mat colour;      // CV_8UC3, B
  double threshold = 0;  // diff above it: probable foreground
  std::string method;  // "background" (flat) or "median-background"
  bool found() const { return !diff.empty(); }
};

// Flat background: when 3/4 of the border pixels are near the border's
// median colour, that colour, unless a cluttered background has a uniform
// border: the background is flat only when little differs from it apart
// from the regions that touch the skeleton (the character).
BackgroundModel flatBackground(const cv::Mat& bgr, const cv::Mat& bones, const FrameSegmentOptions& opt) {
  using namespace frame_model;
  const int W = bgr.cols, H = bgr.rows;
  std::vector<cv::Vec3b> border;
  for (int x = 0; x < W; ++x) border.push_back(bgr.at<cv::Vec3b>(0, x)), border.push_back(bgr.at<cv::Vec3b>(H - 1, x));
  for (int y = 0; y < H; ++y) border.push_back(bgr.at<cv::Vec3b>(y, 0)), border.push_back(bgr.at<cv::Vec3b>(y, W - 1));
  cv::Vec3b med;
  for (int c = 0; c < 3; ++c) {
    std::vector<uchar> v;
    for (const auto& p : border) v.push_back(p[c]);
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    med[c] = v[v.size() / 2];
  }
  std::vector<int> dev;
  for (const auto& p : border)
    dev.push_back(std::max({std::abs(p[0] - med[0]), std::abs(p[1] - med[1]), std::abs(p[2] - med[2])}));
  std::nth_element(dev.begin(), dev.begin() + static_cast<long>(dev.size() * 3 / 4), dev.end());
  if (!(dev[dev.size() * 3 / 4] <= kFlatBorderTolerance)) return {};
  cv::Mat flat(H, W, CV_8UC3, cv::Scalar(med[0], med[1], med[2]));
  cv::Mat d = maxAbsDiff(bgr, flat);
  cv::Mat differs = d > kFlatThreshold, labels;
  const int count = cv::connectedComponents(differs, labels, 8, CV_32S);
  std::vector<char> character(static_cast<size_t>(count), 0);
  for (int y = 0; y < H; ++y) {
    const uchar* br = bones.ptr<uchar>(y);
    const int* lr = labels.ptr<int>(y);
    for (int x = 0; x < W; ++x)
      if (br[x]) character[static_cast<size_t>(lr[x])] = 1;
  }
  character[0] = 0;
  int other = 0, characterArea = 0;
  for (int y = 0; y < H; ++y) {
    const int* lr = labels.ptr<int>(y);
    for (int x = 0; x < W; ++x) {
      if (lr[x] == 0) continue;
      if (character[static_cast<size_t>(lr[x])])
        ++characterArea;
      else
        ++other;
    }
  }
  if (other > opt.background.flatOutlierFraction * std::max(1, W * H - characterArea)) return {};
  return {d, flat, kFlatThreshold, "background"};
}

// The sample frames that fit, as BGR at the working size.
std::vector<cv::Mat> workingSamples(const std::vector<cv::Mat>& sampleFrames, cv::Size fullSize, cv::Size workSize) {
  std::vector<cv::Mat> frames;
  for (const auto& f : sampleFrames) {
    if (f.empty()) continue;
    cv::Mat g = dropAlpha(f);
    if (g.size() != fullSize) continue;
    if (workSize != fullSize) cv::resize(g, g, workSize, 0, 0, cv::INTER_AREA);
    frames.push_back(g);
  }
  return frames;
}

// A moving camera: each frame is brought onto bgr by the background's motion
// (camera_motion.h), from corners outside the skeleton's box grown by
// kAlignMargin (the character's own corners that remain move differently and
// fall out in the fit). valid[k]: the pixels frame k covers after the warp
// (left empty for a frame used as it is).
void alignSamples(const cv::Mat& bgr, const SkeletonSeeds& seeds, std::vector<cv::Mat>& frames,
                  std::vector<cv::Mat>& valid) {
  using namespace frame_model;
  const int W = bgr.cols, H = bgr.rows;
  const int am = static_cast<int>(std::lround(kAlignMargin * seeds.diag));
  const cv::Rect& sb = seeds.box;
  cv::Mat away = cv::Mat::ones(H, W, CV_8UC1) * 255;
  away(cv::Rect(sb.x - am, sb.y - am, sb.width + 2 * am, sb.height + 2 * am) & cv::Rect(0, 0, W, H)).setTo(0);
  CameraMotionOptions cam;
  cam.minCorners = kAlignMinCorners;
  cam.minMotion = kAlignMinMotion;
  cv::Mat g0;
  cv::cvtColor(bgr, g0, cv::COLOR_BGR2GRAY);
  const std::vector<cv::Point2f> p0 = backgroundCorners(g0, away, cam);
  for (size_t k = 0; k < frames.size(); ++k) {
    cv::Mat g1;
    cv::cvtColor(frames[k], g1, cv::COLOR_BGR2GRAY);
    const CameraMotionResult m = estimateCameraMotion(g0, p0, g1, cam);
    if (m.status != CameraMotionStatus::Moved) continue;
    const cv::Mat A = similarityToCv(m.similarity);
    cv::Mat warped, cover;
    cv::warpAffine(frames[k], warped, A, bgr.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
    cv::warpAffine(cv::Mat(frames[k].size(), CV_8UC1, cv::Scalar(255)), cover, A, bgr.size(),
                   cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, cv::Scalar(0));
    frames[k] = warped;
    valid[k] = cover;
  }
}

// Per-pixel, per-channel median of the frames where they are valid (bgr's
// own pixel where none is).
cv::Mat medianOf(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& valid, const cv::Mat& bgr) {
  const int W = bgr.cols, H = bgr.rows;
  cv::Mat median(H, W, CV_8UC3);
  std::vector<uchar> v(frames.size());
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) {
        size_t n = 0;
        for (size_t k = 0; k < frames.size(); ++k)
          if (valid[k].empty() || valid[k].at<uchar>(y, x)) v[n++] = frames[k].at<cv::Vec3b>(y, x)[c];
        if (n == 0) v[n++] = bgr.at<cv::Vec3b>(y, x)[c];
        std::nth_element(v.begin(), v.begin() + static_cast<long>(n / 2), v.begin() + static_cast<long>(n));
        median.at<cv::Vec3b>(y, x)[c] = v[n / 2];
      }
  return median;
}

// Still (or aligned) camera: the per-pixel median of the sample frames, when
// 90% of a border band agrees with it.
BackgroundModel medianBackground(const cv::Mat& bgr, std::vector<cv::Mat> frames, const SkeletonSeeds& seeds,
                                 const FrameSegmentOptions& opt) {
  using namespace frame_model;
  if (frames.size() < 3) return {};
  const int W = bgr.cols, H = bgr.rows;
  std::vector<cv::Mat> valid(frames.size());
  if (opt.background.alignSamples) alignSamples(bgr, seeds, frames, valid);
  const cv::Mat median = medianOf(frames, valid, bgr);
  cv::Mat d = maxAbsDiff(bgr, median);
  cv::Mat borderMask = cv::Mat::ones(H, W, CV_8UC1) * 255;
  int bw = std::max(2, W / 20);
  borderMask(cv::Rect(bw, bw, std::max(1, W - 2 * bw), std::max(1, H - 2 * bw))).setTo(0);
  cv::Mat stable = (d < kMedianThreshold) & borderMask;
  if (!(cv::countNonZero(stable) > 0.9 * cv::countNonZero(borderMask))) return {};
  return {d, median, kMedianThreshold, "median-background"};
}

// GrabCut's first labels: probable foreground near the skeleton (or, with a
// model, where the image differs from it; pixels like it outside the grown
// box sure background), a sure-background border band, the bones sure
// foreground except where they lie over pixels like the background.
cv::Mat initialLabels(const SkeletonSeeds& seeds, const BackgroundModel& model, const FrameSegmentOptions& opt) {
  using namespace frame_model;
  const int W = seeds.bones.cols, H = seeds.bones.rows;
  cv::Mat gc(H, W, CV_8UC1, cv::Scalar(cv::GC_PR_BGD));
  cv::Mat nearSkeleton;
  cv::dilate(seeds.bones, nearSkeleton, disk(static_cast<int>(std::lround(kFgMargin * seeds.diag))));
  gc.setTo(cv::GC_PR_FGD, nearSkeleton);
  if (model.found()) {
    cv::Mat fg = model.diff > model.threshold;
    cv::Mat bgSure = model.diff < model.threshold * 0.35;
    gc.setTo(cv::GC_PR_BGD, ~fg);
    gc.setTo(cv::GC_PR_FGD, fg);
    cv::Mat outsideBox = cv::Mat::ones(H, W, CV_8UC1) * 255;
    outsideBox(seeds.grownBox).setTo(0);
    gc.setTo(cv::GC_BGD, bgSure & outsideBox);
  }
  const int bw = kBorderWidth;
  gc.rowRange(0, std::min(bw, H)).setTo(cv::GC_BGD);
  gc.rowRange(std::max(0, H - bw), H).setTo(cv::GC_BGD);
  gc.colRange(0, std::min(bw, W)).setTo(cv::GC_BGD);
  gc.colRange(std::max(0, W - bw), W).setTo(cv::GC_BGD);
  gc.setTo(cv::GC_FGD, seeds.bones);
  // A straight bone along a curved tail, a careless stroke: where the
  // background model matches, the bone's pixels are only probable foreground.
  if (model.found()) gc.setTo(cv::GC_PR_FGD, seeds.bones & (model.diff < model.threshold * opt.seeds.boneBackgroundFraction));
  return gc;
}

cv::Mat foreground(const cv::Mat& gc) { return (gc == cv::GC_FGD) | (gc == cv::GC_PR_FGD); }

// The nearest bone (index) and the distance to it (px) of every pixel
// centre at the working size.
void boneDistances(const Skeleton& skeleton, double factor, cv::Size size, cv::Mat& nearest, cv::Mat& distance) {
  const int W = size.width, H = size.height, nb = skeleton.boneCount();
  nearest.create(H, W, CV_32S);
  distance.create(H, W, CV_32F);
  std::vector<Eigen::Vector2d> a(static_cast<size_t>(nb)), b(static_cast<size_t>(nb));
  for (int k = 0; k < nb; ++k) {
    a[static_cast<size_t>(k)] = skeleton.joints.row(skeleton.bones(k, 0)).transpose() * factor;
    b[static_cast<size_t>(k)] = skeleton.joints.row(skeleton.bones(k, 1)).transpose() * factor;
  }
  for (int y = 0; y < H; ++y) {
    int* nr = nearest.ptr<int>(y);
    float* dr = distance.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const Eigen::Vector2d p(x + 0.5, y + 0.5);
      double best = 1e30;
      int bi = 0;
      for (int k = 0; k < nb; ++k) {
        const double d2 = (nearestOnSegment(p, a[static_cast<size_t>(k)], b[static_cast<size_t>(k)]).point - p).squaredNorm();
        if (d2 < best) best = d2, bi = k;
      }
      nr[x] = bi;
      dr[x] = static_cast<float>(std::sqrt(best));
    }
  }
}

// Each bone's radius from the cut bin: twice the median distance of the
// pixels nearest to it, at least half the drawn bone, at most 0.3 of the
// skeleton box's diagonal.
std::vector<float> boneRadii(const cv::Mat& bin, const cv::Mat& nearest, const cv::Mat& distance, int nb,
                             const SkeletonSeeds& seeds) {
  std::vector<std::vector<float>> perBone(static_cast<size_t>(nb));
  for (int y = 0; y < bin.rows; ++y) {
    const uchar* br = bin.ptr<uchar>(y);
    const int* nr = nearest.ptr<int>(y);
    const float* dr = distance.ptr<float>(y);
    for (int x = 0; x < bin.cols; ++x)
      if (br[x]) perBone[static_cast<size_t>(nr[x])].push_back(dr[x]);
  }
  std::vector<float> radius(static_cast<size_t>(nb));
  for (int k = 0; k < nb; ++k) {
    auto& v = perBone[static_cast<size_t>(k)];
    float r = 0.5f * seeds.thick;
    if (!v.empty()) {
      std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
      r = std::max(r, 2.0f * v[v.size() / 2]);
    }
    radius[static_cast<size_t>(k)] = std::min(r, static_cast<float>(0.3 * seeds.diag));
  }
  return radius;
}

// Skeleton prior: every part of the character surrounds a bone. Pixels
// farther than farFactor radii (boneRadii of the first cut) from every bone
// (and, with a model, like the background) are sure background, and the cut
// is redone from the first cut's colour models (no k-means start: one more
// iteration is enough once the far pixels are fixed).
void skeletonPrior(const cv::Mat& bgr, const Skeleton& skeleton, double factor, const SkeletonSeeds& seeds,
                   const BackgroundModel& model, double farFactor, cv::Mat& gc, cv::Mat& bgdModel, cv::Mat& fgdModel,
                   cv::Mat& bin) {
  const int W = bgr.cols, H = bgr.rows;
  cv::Mat nearest, distance;
  boneDistances(skeleton, factor, bgr.size(), nearest, distance);
  const std::vector<float> radius = boneRadii(bin, nearest, distance, skeleton.boneCount(), seeds);
  cv::Mat far(H, W, CV_8UC1);
  for (int y = 0; y < H; ++y) {
    const int* nr = nearest.ptr<int>(y);
    const float* dr = distance.ptr<float>(y);
    uchar* fr = far.ptr<uchar>(y);
    for (int x = 0; x < W; ++x) {
      bool isFar = dr[x] > farFactor * radius[static_cast<size_t>(nr[x])] + 2;
      if (isFar && model.found()) isFar = model.diff.at<float>(y, x) < model.threshold;
      fr[x] = isFar ? 255 : 0;
    }
  }
  far &= ~seeds.bones;
  if (cv::countNonZero(far & bin) == 0) return;
  gc.setTo(cv::GC_BGD, far);
  cutInside(bgr, gc, bgdModel, fgdModel, 1, cv::GC_EVAL);
  bin = foreground(gc);
}

// The cut's mask cleaned: the component rule (seeded by the bones), small
// holes filled (a larger one stays open when it has the background's colour,
// the gap between legs, or always without a model), the edge smoothed.
cv::Mat cleanMask(const cv::Mat& cut, const cv::Mat& bones, const BackgroundModel& model, double diag) {
  using namespace frame_model;
  cv::Mat bin = selectComponents(cut, kPartMinFraction, kPartMaxDistance * diag, bones);
  const double area = cv::countNonZero(bin);
  bin = fillHoles(bin, [&](const cv::Mat& hole, const cv::Rect& box, int holeArea) {
    if (holeArea <= kKeepHoleFraction * area) return false;
    if (!model.found()) return holeArea > kKeepHoleFractionNoModel * area;
    cv::Mat d = model.diff(box);
    int backgroundLike = cv::countNonZero((d < model.threshold) & hole);
    return backgroundLike > 0.5 * holeArea;
  });
  return smoothEdge(bin, kSmoothScale * diag);
}

// Edge matting at full resolution (refineEdge), against the background model
// scaled to the full size when there is one. Each pass moves the edge by up
// to the band and takes F from farther inside a mask that was too wide (a
// wide blur).
cv::Mat matteEdge(const cv::Mat& full, const cv::Mat& bin, const BackgroundModel& model, double factor,
                  const FrameSegmentOptions::Edge& opt) {
  using namespace frame_model;
  cv::Mat bgFull;
  if (model.found()) {
    if (factor < 1)
      cv::resize(model.colour, bgFull, full.size(), 0, 0, cv::INTER_LINEAR);
    else
      bgFull = model.colour;
  }
  const int band = std::max(1, static_cast<int>(std::lround(opt.band)));
  cv::Mat out = bin;
  for (int pass = 0; pass < kEdgePasses; ++pass)
    out = refineEdge(full, out, bgFull, band, kEdgeContrast, kEdgeMixTolerance, opt.alpha);
  return smoothEdge(out, 0.8);
}

}  // namespace

void FrameSegmentOptions::check() const {
  const auto fail = [](const char* field, double v, const char* want) { throwBadOption("FrameSegmentOptions", field, v, want); };
  if (maxSide < 32) fail("maxSide", maxSide, "at least 32");
  if (!(background.flatOutlierFraction >= 0 && background.flatOutlierFraction <= 1))
    fail("background.flatOutlierFraction", background.flatOutlierFraction, "in [0, 1]");
  if (!(seeds.boneBackgroundFraction >= 0 && seeds.boneBackgroundFraction <= 1))
    fail("seeds.boneBackgroundFraction", seeds.boneBackgroundFraction, "in [0, 1]");
  if (!(seeds.farFactor >= 0 && seeds.farFactor <= 100)) fail("seeds.farFactor", seeds.farFactor, "in [0, 100]");
  if (!(edge.band >= 0 && edge.band <= 64)) fail("edge.band", edge.band, "in [0, 64]");
  if (!(edge.alpha > 0 && edge.alpha <= 1)) fail("edge.alpha", edge.alpha, "in (0, 1]");
}

SegmentResult segmentFrame(const cv::Mat& image, const Skeleton& skeleton, const std::vector<cv::Mat>& sampleFrames,
                           const FrameSegmentOptions& opt) {
  opt.check();
  SegmentResult res;
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 3 && image.channels() != 4)) {
    res.status = SegmentStatus::BadInput;
    res.message = "expected a non-empty 8-bit BGR image";
    return res;
  }
  const cv::Mat full = dropAlpha(image);
  for (int j = 0; j < skeleton.jointCount(); ++j) {
    double x = skeleton.joints(j, 0), y = skeleton.joints(j, 1);
    if (!(x >= 0 && y >= 0 && x <= full.cols && y <= full.rows))
      throw std::invalid_argument("joint " + std::to_string(j) + " lies outside the image");
  }
  // GrabCut at the working size.
  const double factor = std::min(1.0, static_cast<double>(opt.maxSide) / std::max(full.cols, full.rows));
  cv::Mat bgr;
  if (factor < 1)
    cv::resize(full, bgr, cv::Size(), factor, factor, cv::INTER_AREA);
  else
    bgr = full;
  const double diag = std::hypot(bgr.cols, bgr.rows);
  const SkeletonSeeds seeds = drawSeeds(skeleton, factor, bgr.size());

  BackgroundModel model = flatBackground(bgr, seeds.bones, opt);
  if (!model.found() && sampleFrames.size() >= 3)
    model = medianBackground(bgr, workingSamples(sampleFrames, full.size(), bgr.size()), seeds, opt);
  res.method = model.found() ? model.method : "grabcut";

  cv::Mat gc = initialLabels(seeds, model, opt);
  cv::Mat bgdModel, fgdModel;
  cv::setRNGSeed(12345);
  const int iterations = model.found() ? frame_model::kGrabCutIterationsWithModel : frame_model::kGrabCutIterations;
  cutInside(bgr, gc, bgdModel, fgdModel, iterations, cv::GC_INIT_WITH_MASK);
  cv::Mat bin = foreground(gc);
  if (opt.seeds.farFactor > 0 && skeleton.boneCount() > 0)
    skeletonPrior(bgr, skeleton, factor, seeds, model, opt.seeds.farFactor, gc, bgdModel, fgdModel, bin);

  bin = cleanMask(bin, seeds.bones, model, diag);
  if (factor < 1) {
    cv::Mat up;
    cv::resize(bin, up, full.size(), 0, 0, cv::INTER_LINEAR);
    bin = up >= 128;
  }
  if (opt.edge.band > 0) bin = matteEdge(full, bin, model, factor, opt.edge);
  res.mask = bin;
  finish(res);
  return res;
}

}  // namespace sketchanim
