// Stage 6: skeleton tracking (see track.h for the method in brief).
//
// Per frame:
//  0. a moving camera is compensated (cameraMotion; compensate()): the camera's
//     similarity C_f from frame 0 is estimated from the background
//     (camera_motion.h: frame 0's corners away from the character, LK into
//     the frame warped back by the constant-velocity prediction, RANSAC
//     similarity on the residual; the previous frame's corners, chained, when
//     frame 0's background is out of view), the frame is warped into frame
//     0's camera and everything below runs as for a still camera; the joints
//     are mapped back by C_f. A still camera costs the estimate only (no warp);
//  1. live points move by frame-to-frame flow (DIS dense flow in Best, pyramidal
//     LK in Fast); points failing the forward-backward check are lost;
//  2. each joint is placed by a Cauchy-IRLS local affine fit (frame-0 position ->
//     current position) of the live points around it, regularised towards its
//     previous affine; points far from their joint's fit are lost (they move
//     with something else);
//  3. a joint whose live weight fell below minVisibleFraction is hidden and is
//     carried with its parent (rotation of the parent's fit, bone length kept);
//     bone lengths may change only slowly;
//  4. articulated search (boneSearch): each limb bone, root outwards, is turned
//     about its parent joint over +-45 degrees and scored by the appearance of
//     its frame-0 points in this frame; a clearly better angle is adopted for
//     the bone's subtree (limbs turning faster than the flow can follow);
//  5. every rematchInterval frames all points are re-matched against frame 0,
//     warped per bone by the bone's current rotation and scale, by LK starting
//     at their current estimate (live points) or at the prediction from their
//     bone's joints (lost points), with a forward-backward check: this removes
//     drift and re-acquires points after an occlusion.
//  6. visibility from what covers each joint now (decideVisibility): live
//     points near the joint's position that belong to other bones, with few
//     of its own bones' points left, hide it (as the synthetic truth: a joint
//     is hidden when a part that does not own it is on top); the bone a point
//     belongs to here is the part it shows in frame 0's regions
//     (ownerByRegion: a limb drawn over its parent owns its pixels);
//  7. when few live points agree with frame 0 (tracking lost), the whole
//     frame-0 character is searched over the frame with rotation (redetect)
//     and adopted when it re-matches clearly more points.
// Best also finds the whole character's shift from the previous frame by
// coarse masked template matching before the flow (jumps, hops).
//
// Measured (session 4, synthetic seeds 1-10 / 11-20, 30 cases each, Best):
// visibility by cover + re-detection took <delta>avg/OA/AJ from
// 0.804/0.775/0.697 to 0.836/0.825/0.725 (seeds 1-10) and from
// 0.848/0.810/0.721 to 0.856/0.827/0.731 (11-20). Re-assigning points
// dropped by a fit to another bone that they move with (reassign) was
// neutral (0.835/0.825/0.723) and is off.
//
// Session 5: the coarse shift is verified against the flow without it
// (coarseShiftVerify): seeds 1-10 0.810/0.804/0.706 -> 0.855/0.843/0.745
// (biped seed 3 0.40 -> 0.77, quadruped 10 0.42 -> 0.94, biped 4 0.57 ->
// 0.76), seeds 11-20 unchanged (0.850 -> 0.851). Dropped: a distinctiveness
// test of the coarse match against no motion (cost < 0.6 x; rejected true
// shifts on flat bodies, quadruped 14 0.90 -> 0.84); a live-point veto on
// the articulated search (-0.02 to -0.07 on biped 3, quadruped 2, 6).
//
// Session 6 (issue 10, OA): which part a point shows, for visibility, from
// frame 0's regions (ownerByRegion): frame 0 cut at colour edges (Canny 30/60,
// dilated), each region's main bone = the bone with the most length in it; a
// point whose nearest bone has < 0.5 x that length in its region shows the
// main bone's part, unless the main bone is an ancestor or a sibling of its
// bone (the torso keeps the short bones hanging off it). Seeds 1-10
// <delta>avg/OA/AJ 0.855/0.843/0.745 -> 0.855/0.848/0.749 (biped OA 0.829 ->
// 0.835, quadruped 0.767 -> 0.776, inanimate 0.933 unchanged); seeds 11-20
// 0.851/0.833/0.727 -> 0.851/0.836/0.732 (biped 0.816 -> 0.822, quadruped
// 0.808 -> 0.810). Quadruped false-visible 1031 -> 954 (hips 223 -> 159);
// the withers (226) and the far shoulder (459) stay: the joint sits on the
// near leg's outline at a three-part junction, or the cap is lost to motion
// blur, and no region tells. Dropped: motion ownership (a point's owner is the
// bone whose similarity explains its track best, time-averaged): neutral
// (quadruped fv 1031 -> 1028; flat-coloured leg tops move with the torso in
// the flow and the re-match); regions from a Sobel threshold (fragmented,
// withers points on edges, rl_hip 0 -> 167 false hidden, OA 0.767 -> 0.754);
// undilated Canny (leaks: one region); no ancestor rule (torso points of the
// far hip's short bone went to the torso bone: rl_hip false hidden); only
// the ancestor rule, no sibling rule (seeds 1-10 0.848, 11-20 0.834: biped
// l_shoulder false hidden 61 -> 171 with the root at the neck); edge
// threshold 35 / 100 / 150 instead of 60 (quadruped OA 0.780 / 0.790 /
// 0.790, but at 100 biped OA 0.828 -> 0.816); an edge point taking the nearest
// region within 1 px instead of 3 (quadruped OA 0.773; 5 px: same as 3).
//
// Session 7 (issue 10, moving camera; quality bench --camera, seeds 1-10,
// 48 frames, Best <delta>avg/OA/AJ): camera compensation took pan+zoom+roll
// (--camera panzoom) from 0.804/0.811/0.696 to 0.813/0.813/0.703 (biped 4,
// a jump, 0.03 -> 0.6: lost for good without, the re-detection and the
// re-match against frame 0 do not model the zoom), seeds 11-20 0.836/0.815/
// 0.719 -> 0.842/0.825/0.726 (300 corners, LK 21 x 21 on 4 levels); Fast
// 0.758/0.701/0.605 -> 0.767/0.717/0.617; the still camera unchanged or
// better (Best 0.855/0.850/0.750 -> 0.857/0.853/0.752). Camera error (--dump steps.csv cam_err) <= 0.2 px at 256 px
// scale once the residual to the prediction is kept however small (a
// "still" residual dropped accumulated up to 0.75 px through the
// prediction). Still below the still camera: the camera's own motion blur
// and zoom change the picture. Dropped: losing live points the camera no
// longer sees (no change on four cases); bilinear instead of bicubic warp
// (same mean, 0.814 vs 0.815). Cost at 512 (Fast, one core, still camera):
// 300 corners with LK 21 x 21 on 4 levels doubled a step (7.2 -> 14.5 ms);
// 150 corners, 15 x 15 on 3 levels: 10.0 ms.
//
// Session 8 (speed, same bits): one LK pyramid per frame (curPyr, 15 x 15, 3
// levels), shared by the camera estimate, Fast's flow forward and backward
// and the re-match (they built six pyramids of a frame, four with
// derivatives); the RANSAC's inlier test on squared residuals and its
// two-pair fits without a pass over all pairs, stopping once every pair
// agrees (camera_motion.cpp; bit-identical, tested against the plain one).
// Synthetic seeds 1-10 byte-identical (fast still and panzoom, per-case
// metrics to the last digit). Measured and not kept: LK of frame 0's
// corners straight into the frame with the prediction as the initial guess
// (estimateCameraMotion's guess) instead of warping the frame by the
// prediction first (one cubic warp less, the costliest part of a moving
// camera): Fast panzoom 0.767/0.805/0.639 -> 0.769/0.805/0.640, quadruped
// 0.830 -> 0.821 <delta>avg; not checked on Best or held-out seeds.
//
// Measured and dropped (synthetic benchmark, 12 cases): a trunk translation +
// rotation search against frame 0 (slides on flat-coloured trunks: -0.06
// <delta>avg), the coarse shift in Fast (-0.07), offline smoothing with
// sigma 0.7 frames (-0.04: the clips are low-fps, smoothing cuts corners).
#include "sketchanim/tracking/track.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>



#include "sketchanim/core/error.h"

namespace sketchanim {

TrackerMode trackerModeFromString(const std::string& name) {
  if (name == "fast") return TrackerMode::Fast;
  if (name == "best") return TrackerMode::Best;
  throw InputError("--tracker: unknown tracker '" + name + "' (expected fast or best)");
}

const char* trackerModeName(TrackerMode mode) { return mode == TrackerMode::Fast ? "fast" : "best"; }

namespace {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

double segmentDistance(const Vec2& p, const Vec2& a, const Vec2& b, double* tOut) {
  Vec2 ab = b - a;
  double len2 = ab.squaredNorm();
  double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  if (tOut) *tOut = t;
  return (p - (a + t * ab)).norm();
}

cv::Vec2f sampleFlow(const cv::Mat& flow, float x, float y) {
  // Bilinear sample of a CV_32FC2 field, clamped at the border.
  x = std::clamp(x, 0.f, static_cast<float>(flow.cols - 1));
  y = std::clamp(y, 0.f, static_cast<float>(flow.rows - 1));
  int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  int x1 = std::min(x0 + 1, flow.cols - 1), y1 = std::min(y0 + 1, flow.rows - 1);
  float fx = x - x0, fy = y - y0;
  const cv::Vec2f a = flow.at<cv::Vec2f>(y0, x0), b = flow.at<cv::Vec2f>(y0, x1);
  const cv::Vec2f c = flow.at<cv::Vec2f>(y1, x0), d = flow.at<cv::Vec2f>(y1, x1);
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
}

Vec2 applySim(const Similarity2& S, const Vec2& p) { return S.leftCols<2>() * p + S.col(2); }
Similarity2 composeSim(const Similarity2& a, const Similarity2& b) {  // a after b
  Similarity2 r;
  r.leftCols<2>() = a.leftCols<2>() * b.leftCols<2>();
  r.col(2) = a.leftCols<2>() * b.col(2) + a.col(2);
  return r;
}
Similarity2 invertSim(const Similarity2& a) {
  Similarity2 r;
  Mat2 Mi = a.leftCols<2>().inverse();
  r.leftCols<2>() = Mi;
  r.col(2) = -Mi * a.col(2);
  return r;
}
bool isIdentitySim(const Similarity2& a) { return a == identitySimilarity(); }
/// The farthest a similarity moves a corner of a w x h image.
double cornerMotion(const Similarity2& S, cv::Size size) {
  double worst = 0;
  for (Vec2 c : {Vec2(0, 0), Vec2(size.width, 0), Vec2(0, size.height), Vec2(size.width, size.height)})
    worst = std::max(worst, (applySim(S, c) - c).norm());
  return worst;
}

/// Rotation part of a 2x2 matrix (closest rotation, via the polar decomposition).
Mat2 rotationPart(const Mat2& m) {
  double a = m(0, 0) + m(1, 1), b = m(1, 0) - m(0, 1);
  double n = std::hypot(a, b);
  if (n < 1e-12) return Mat2::Identity();
  Mat2 r;
  r << a / n, -b / n, b / n, a / n;
  return r;
}

}  // namespace

struct SkeletonTracker::Impl {
  TrackOptions opt;
  Skeleton skel;
  TreeOrder tree;
  int J = 0;
  double scale = 1;  // work = input * scale
  cv::Size workSize;
  cv::Size frameSize;  // input frame size
  int frame = 0;
  int maxPoints = 2000;
  int rematchInterval = 1;
  double pointSpacing = 1;   // grid spacing of the sampled points (work pixels)
  Vec2 lastShift = Vec2::Zero();  // previous coarse shift (velocity prior)

  cv::Mat gray0, prevGray;
  // LK pyramids (kLkWindow, kLkLevels, with derivatives) of frame 0, of the
  // previous frame (prevGray) and of the frame being tracked, each built
  // once and shared by the camera estimate, the flow (Fast) and the re-match.
  static constexpr int kLkWindow = 15, kLkLevels = 3;
  std::vector<cv::Mat> pyr0, prevPyr, curPyr;
  cv::Ptr<cv::DISOpticalFlow> dis;

  // Points (work pixels).
  std::vector<cv::Point2f> p0, cur;
  std::vector<unsigned char> alive;
  std::vector<float> quality;  // flow reliability in (0, 1]
  std::vector<int> bone;
  std::vector<int> visBone;    // the bone whose part the point shows (visibility; see ownerByRegion)
  std::vector<float> boneT;    // projection parameter along the bone, 0 at bones(b,0)
  std::vector<float> texture;  // texture weight from frame 0
  std::vector<int> homeJoint;  // nearest joint whose neighbourhood holds the point
  std::vector<float> ref0;     // frame-0 grey value at each point
  std::vector<int> dropped;    // points dropped by the fits this frame
  std::vector<double> sampleRadius;  // per joint, as used for the neighbourhoods
  int redetections = 0;        // re-detections adopted (diagnostic)
  int lastAgree = 0;           // agreeing live points at the last step (diagnostic)
  bool lastRedetected = false;  // re-detection adopted at the last step (diagnostic)
  int redetectWait = 1, redetectNext = 0;  // back-off after failed attempts

  // Camera compensation (opt.cameraMotion): the points and joints live in
  // frame 0's camera; cam maps them into the current frame (work pixels).
  bool cameraOn = false;
  Similarity2 cam = identitySimilarity(), camPrev = identitySimilarity();
  CameraMotionStatus camStatus = CameraMotionStatus::Still;
  std::vector<cv::Point2f> bgCorners0;  // frame-0 background corners (work pixels)
  cv::Mat prevRaw;                      // the previous frame as it came (work grey)
  double camMargin = 8;                 // work pixels
  static constexpr int kMaskCell = 4;   // the character mask's cell (work pixels)

  // Joint neighbourhoods.
  struct Nbr {
    std::vector<int> idx;
    std::vector<double> w;  // spatial x texture weight
    double total = 0;
  };
  std::vector<Nbr> nbr;

  // Joint state (work pixels): local affine q = A (p - J0) + b.
  std::vector<Vec2> j0;
  std::vector<Mat2> A;
  std::vector<Vec2> b;
  std::vector<Vec2> pos, prevPos;
  std::vector<bool> vis;
  std::vector<double> len0;  // frame-0 length of the bone to the parent
  std::vector<int> subtreeSize;  // joints in the subtree of each joint (itself included)
  std::vector<double> jointRadius;  // neighbourhood radius per joint (work pixels)

  cv::Mat toWorkGray(const cv::Mat& bgr) const {
    if (bgr.empty() || bgr.type() != CV_8UC3)
      throw std::invalid_argument("SkeletonTracker: frame must be a non-empty CV_8UC3 image");
    cv::Mat g;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    if (scale != 1.0) cv::resize(g, g, workSize, 0, 0, cv::INTER_AREA);
    return g;
  }

  void init(const Skeleton& s, const cv::Mat& frame0, const cv::Mat& mask0) {
    std::string problem = skeletonProblem(s);
    if (!problem.empty()) throw std::invalid_argument("SkeletonTracker: " + problem);
    if (frame0.empty()) throw std::invalid_argument("SkeletonTracker: empty frame 0");
    if (!mask0.empty() && (mask0.size() != frame0.size() || mask0.type() != CV_8UC1))
      throw std::invalid_argument("SkeletonTracker: mask must be CV_8UC1 of the frame's size");
    skel = s;
    J = s.jointCount();
    tree = bfsOrder(s, chooseRoot(s));
    const bool best = opt.mode == TrackerMode::Best;
    maxPoints = opt.maxPoints > 0 ? opt.maxPoints : (best ? 2000 : 800);
    rematchInterval = opt.rematchInterval > 0 ? opt.rematchInterval : (best ? 1 : 4);

    int side = std::max(frame0.cols, frame0.rows);
    scale = (opt.workMaxSide > 0 && side > opt.workMaxSide) ? double(opt.workMaxSide) / side : 1.0;
    workSize = scale == 1.0 ? frame0.size()
                            : cv::Size(std::max(8, int(std::lround(frame0.cols * scale))),
                                       std::max(8, int(std::lround(frame0.rows * scale))));
    gray0 = toWorkGray(frame0);
    prevGray = gray0;
    buildPyramid(gray0, pyr0);
    prevPyr = pyr0;
    if (best) {
      dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
    }

    j0.resize(J);
    for (int j = 0; j < J; ++j) j0[j] = Vec2(s.joints(j, 0), s.joints(j, 1)) * scale;
    A.assign(J, Mat2::Identity());
    b = j0;
    pos = j0;
    prevPos = j0;
    vis.assign(J, true);
    len0.assign(J, 0.0);
    for (int j = 0; j < J; ++j)
      if (tree.parent[j] >= 0) len0[j] = (j0[j] - j0[tree.parent[j]]).norm();

    subtreeSize.assign(J, 1);
    for (auto it = tree.order.rbegin(); it != tree.order.rend(); ++it)
      if (tree.parent[*it] >= 0) subtreeSize[tree.parent[*it]] += subtreeSize[*it];
    samplePoints(mask0);
    visBone = bone;
    if (opt.visibilityByRegion) ownerByRegion(frame0, mask0);
    if (opt.cameraMotion && !p0.empty()) {
      float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
      for (const auto& p : p0) x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
      camMargin = opt.cameraMargin * std::max(x1 - x0, y1 - y0) + 4;
      cv::Mat near = characterMask(identitySimilarity()), allowed;
      cv::resize(near, allowed, workSize, 0, 0, cv::INTER_NEAREST);
      if (!mask0.empty()) {
        cv::Mat m, grown;
        if (scale != 1.0) cv::resize(mask0, m, workSize, 0, 0, cv::INTER_NEAREST);
        else m = mask0;
        int r = int(std::ceil(camMargin));
        cv::dilate(m > 127, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
        allowed |= grown;
      }
      allowed = allowed == 0;
      bgCorners0 = backgroundCorners(gray0, allowed, opt.camera);
      // A flat background: nothing to measure the camera by (and little
      // for a moving camera to disturb).
      cameraOn = int(bgCorners0.size()) >= opt.camera.minCorners && spread(bgCorners0);
      prevRaw = gray0;
    }
  }

  static void buildPyramid(const cv::Mat& img, std::vector<cv::Mat>& pyr, bool derivatives = true) {
    cv::buildOpticalFlowPyramid(img, pyr, cv::Size(kLkWindow, kLkWindow), kLkLevels, derivatives);
  }

  /// Whether corners span enough of the image (cameraSpread of its width
  /// and height) to tell the camera's motion from a moving object's.
  bool spread(const std::vector<cv::Point2f>& pts) const {
    if (pts.empty()) return false;
    float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
    for (const auto& p : pts) x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
    return x1 - x0 >= opt.cameraSpread * workSize.width && y1 - y0 >= opt.cameraSpread * workSize.height;
  }

  /// Where the character is, mapped by S (its points: live at their
  /// positions, lost at their predictions; and the joints), grown by
  /// camMargin, on a grid of kMaskCell work pixels (255 inside).
  cv::Mat characterMask(const Similarity2& S) const {
    const int f = kMaskCell;
    cv::Mat m = cv::Mat::zeros((workSize.height + f - 1) / f, (workSize.width + f - 1) / f, CV_8UC1);
    const int r = std::max(1, int(std::ceil(camMargin / f)));
    // The cells holding points, grown by a disc of radius r (one dilation:
    // the union of the discs about each point's cell, at a fraction of the
    // cost of drawing them).
    cv::Mat seeds = cv::Mat::zeros(m.size(), CV_8UC1);
    for (size_t i = 0; i < cur.size(); ++i) {
      Vec2 q = alive[i] ? Vec2(cur[i].x, cur[i].y) : predict(int(i));
      if (!q.allFinite()) continue;
      Vec2 c = applySim(S, q) / f;
      int cx = int(std::floor(c.x())), cy = int(std::floor(c.y()));
      if (cx >= 0 && cy >= 0 && cx < m.cols && cy < m.rows) seeds.at<unsigned char>(cy, cx) = 255;
    }
    cv::Mat disc = cv::Mat::zeros(2 * r + 1, 2 * r + 1, CV_8UC1);
    cv::circle(disc, cv::Point(r, r), r, 1, cv::FILLED);
    cv::dilate(seeds, m, disc);
    // The bones too (the points lie near the joints only).
    for (int k = 0; k < skel.boneCount(); ++k) {
      Vec2 a = applySim(S, pos[skel.bones(k, 0)]) / f, c = applySim(S, pos[skel.bones(k, 1)]) / f;
      if (!a.allFinite() || !c.allFinite()) continue;
      cv::line(m, cv::Point(int(std::floor(a.x())), int(std::floor(a.y()))),
               cv::Point(int(std::floor(c.x())), int(std::floor(c.y()))), 255, 2 * r + 1);
    }
    return m;
  }

  /// The camera for this frame (work grey as it came): updates cam and
  /// returns the frame in frame 0's camera (the frame itself when still),
  /// with its LK pyramid in curPyr.
  cv::Mat compensate(const cv::Mat& raw) {
    curPyr.clear();
    if (!cameraOn) return raw;
    Similarity2 pred = composeSim(composeSim(cam, invertSim(camPrev)), cam);  // constant velocity
    const cv::Mat near = characterMask(cam);  // the character in the previous frame's image
    // The residual to the prediction is kept however small (a still
    // residual left out accumulates through the prediction); stillness is
    // decided on the camera itself below.
    CameraMotionOptions co = opt.camera;
    co.minMotion = 0;
    // The tracker's pyramids serve the estimate when its LK fits in them.
    const bool shared = co.lkWindow <= kLkWindow && co.lkLevels <= kLkLevels;
    auto warp = [&](const Similarity2& S) {
      if (isIdentitySim(S)) return raw;
      cv::Mat out;
      cv::warpAffine(raw, out, similarityToCv(S), workSize, cv::INTER_CUBIC | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
      return out;
    };
    // Frame 0's corners in view (by the prediction P) and away from the
    // character, tracked into the frame warped back by P.
    auto anchored = [&](const Similarity2& P, cv::Mat& warped, std::vector<cv::Mat>& pyr) {
      std::vector<cv::Point2f> use;
      const float edge = 4.f;
      for (const auto& p : bgCorners0) {
        Vec2 q = applySim(P, Vec2(p.x, p.y));
        if (q.x() < edge || q.y() < edge || q.x() > workSize.width - edge || q.y() > workSize.height - edge) continue;
        int cx = std::clamp(int(q.x()) / kMaskCell, 0, near.cols - 1), cy = std::clamp(int(q.y()) / kMaskCell, 0, near.rows - 1);
        if (near.at<unsigned char>(cy, cx)) continue;
        use.push_back(p);
      }
      warped = warp(P);
      pyr.clear();
      if (!spread(use)) return CameraMotionResult{};
      if (!shared) return estimateCameraMotion(gray0, use, warped, co);
      // Derivatives only when the frame may be the one tracked (a still
      // camera: the frame itself).
      buildPyramid(warped, pyr, isIdentitySim(P));
      return estimateCameraMotion(pyr0, use, pyr, co);
    };
    cv::Mat predicted;
    std::vector<cv::Mat> predictedPyr;
    CameraMotionResult r = anchored(pred, predicted, predictedPyr);
    if (r.status == CameraMotionStatus::Unreliable && !(pred == cam)) {
      // A jerk: the previous frame's camera instead of the extrapolation.
      cv::Mat w2;
      std::vector<cv::Mat> p2;
      CameraMotionResult r2 = anchored(cam, w2, p2);
      if (r2.status != CameraMotionStatus::Unreliable) pred = cam, predicted = w2, predictedPyr.swap(p2), r = r2;
    }
    Similarity2 next = cam;
    bool found = r.status != CameraMotionStatus::Unreliable;
    if (r.status == CameraMotionStatus::Moved) {
      next = composeSim(pred, r.similarity);
    } else if (r.status == CameraMotionStatus::Still) {
      next = pred;
    } else {
      // Frame 0's background out of view (or hidden): the previous frame's
      // corners, chained.
      cv::Mat away = near == 0, allowed;
      cv::resize(away, allowed, workSize, 0, 0, cv::INTER_NEAREST);
      std::vector<cv::Point2f> corners = backgroundCorners(prevRaw, allowed, opt.camera);
      CameraMotionOptions cf = co;
      cf.lkWindow = std::max(co.lkWindow, 21);
      cf.lkLevels = std::max(co.lkLevels, 4);
      CameraMotionResult r2 = spread(corners) ? estimateCameraMotion(prevRaw, corners, raw, cf) : CameraMotionResult{};
      found = r2.status != CameraMotionStatus::Unreliable;
      if (r2.status == CameraMotionStatus::Moved) next = composeSim(r2.similarity, cam);
    }
    if (cornerMotion(next, workSize) < opt.camera.minMotion) next = identitySimilarity();
    camStatus = isIdentitySim(next) ? CameraMotionStatus::Still
                                    : (found ? CameraMotionStatus::Moved : CameraMotionStatus::Unreliable);
    camPrev = cam;
    cam = next;
    prevRaw = raw;
    if (isIdentitySim(cam)) {
      if (isIdentitySim(pred)) curPyr.swap(predictedPyr);  // raw's
      return raw;
    }
    if (cam == pred) {
      curPyr.swap(predictedPyr);
      return predicted;
    }
    return warp(cam);
  }

  /// Which part each point shows, for visibility: frame 0 (work size,
  /// inside the mask) is cut into regions at colour edges (Canny, closed by
  /// a 3x3 dilation); each region's main bone is the bone with the most
  /// length inside it. A point whose nearest bone has much less length
  /// inside its region than the main bone (a short bone, or the end of a
  /// parent bone, under a limb drawn over its parent: withers -> near
  /// shoulder under the near leg) shows the main bone's part, unless the
  /// main bone is an ancestor or a sibling of its bone (the torso's region
  /// keeps the short bones hanging off it: the torso owns the shoulders).
  /// Points on an edge take the nearest region within 3 px. Regions no bone
  /// crosses (texture) and regions where another long bone competes (edges
  /// too weak, parts merged) leave the nearest bone.
  void ownerByRegion(const cv::Mat& frame0, const cv::Mat& mask) {
    visBone = bone;
    cv::Mat col;
    if (scale != 1.0) cv::resize(frame0, col, workSize, 0, 0, cv::INTER_AREA);
    else col = frame0;
    cv::Mat edges, flat;
    cv::Canny(col, edges, opt.regionEdge * 0.5, opt.regionEdge, 3, true);
    cv::dilate(edges, edges, cv::Mat());
    cv::bitwise_not(edges, flat);
    if (!mask.empty()) {
      cv::Mat m = mask;
      if (scale != 1.0) cv::resize(mask, m, workSize, 0, 0, cv::INTER_NEAREST);
      flat &= m > 127;
    }
    cv::Mat labels;
    int n = cv::connectedComponents(flat, labels, 4, CV_32S);
    if (n <= 1) return;
    const int B = skel.boneCount();
    // Length (work pixels) of each bone inside each region, sampled every half pixel.
    std::vector<std::vector<std::pair<int, double>>> inside(B);  // (label, length), sparse
    auto insideLen = [&](int k, int l) {
      for (auto& [ll, len] : inside[k])
        if (ll == l) return len;
      return 0.0;
    };
    for (int k = 0; k < B; ++k) {
      Vec2 a = j0[skel.bones(k, 0)], c = j0[skel.bones(k, 1)];
      double L = (c - a).norm();
      int steps = std::max(1, int(std::ceil(2 * L)));
      for (int s = 0; s <= steps; ++s) {
        Vec2 q = a + (c - a) * (double(s) / steps);
        int x = int(std::floor(q.x())), y = int(std::floor(q.y()));
        if (x < 0 || y < 0 || x >= workSize.width || y >= workSize.height) continue;
        int l = labels.at<int>(y, x);
        if (l <= 0) continue;
        double w = L / (steps + 1);
        bool found = false;
        for (auto& [ll, len] : inside[k])
          if (ll == l) len += w, found = true;
        if (!found) inside[k].emplace_back(l, w);
      }
    }
    std::vector<int> mainBone(n, -1);
    std::vector<double> mainLen(n, 0.0), secondLen(n, 0.0);
    for (int k = 0; k < B; ++k)
      for (auto& [l, len] : inside[k]) {
        if (len > mainLen[l]) secondLen[l] = mainLen[l], mainLen[l] = len, mainBone[l] = k;
        else secondLen[l] = std::max(secondLen[l], len);
      }
    // Bone m is an ancestor of bone k (on the path from k to the root).
    auto childOf = [&](int k) {
      int a = skel.bones(k, 0), c = skel.bones(k, 1);
      return tree.parent[c] == a ? c : a;
    };
    auto ancestor = [&](int m, int k) {
      int cm = childOf(m);
      for (int j = tree.parent[childOf(k)]; j >= 0; j = tree.parent[j])
        if (j == cm) return true;
      return false;
    };
    // Per joint, its longest child bone: of the bones hanging off one joint
    // the longest is the body (the torso), which owns the short ones (the
    // shoulders); a shorter sibling (a neck drawn over the shoulders) does not.
    std::vector<int> longestChild(J, -1);
    std::vector<double> longestLen(J, -1.0);
    for (int k = 0; k < B; ++k) {
      int p = tree.parent[childOf(k)];
      double L = (j0[skel.bones(k, 0)] - j0[skel.bones(k, 1)]).norm();
      if (p >= 0 && L > longestLen[p]) longestLen[p] = L, longestChild[p] = k;
    }
    Vec2 lo = j0[0], hi = j0[0];
    for (int j = 1; j < J; ++j) lo = lo.cwiseMin(j0[j]), hi = hi.cwiseMax(j0[j]);
    const double skelDiag = (hi - lo).norm();
    const int er = 3;  // an edge point takes the nearest region within er pixels
    for (size_t i = 0; i < p0.size(); ++i) {
      int x = std::min(workSize.width - 1, int(p0[i].x)), y = std::min(workSize.height - 1, int(p0[i].y));
      int l = labels.at<int>(y, x);
      if (l <= 0) {
        int bestD = 1 << 30;
        for (int yy = std::max(0, y - er); yy <= std::min(workSize.height - 1, y + er); ++yy)
          for (int xx = std::max(0, x - er); xx <= std::min(workSize.width - 1, x + er); ++xx) {
            int ll = labels.at<int>(yy, xx), d = (xx - x) * (xx - x) + (yy - y) * (yy - y);
            if (ll > 0 && d < bestD) bestD = d, l = ll;
          }
      }
      if (l <= 0 || mainBone[l] < 0 || mainBone[l] == bone[i]) continue;
      // A parent part's region keeps the short bones hanging off it (they
      // are the parent's: the torso owns the shoulders): no transfer to an
      // ancestor or a sibling (same parent joint) of the point's bone.
      const int pm = tree.parent[childOf(mainBone[l])];
      const bool sibling = pm == tree.parent[childOf(bone[i])];
      if (ancestor(mainBone[l], bone[i]) || (sibling && (!opt.regionSiblingLongestOnly || longestChild[pm] == mainBone[l])))
        continue;
      if (secondLen[l] > opt.regionShortRatio * mainLen[l]) continue;  // competing bones: no clear part
      // A bone of its own size that lies mostly inside the region is part
      // of it (weak edges merged parts: a painted head and body), not a
      // short bone under a limb.
      const double ownLen = (j0[skel.bones(bone[i], 0)] - j0[skel.bones(bone[i], 1)]).norm();
      if (opt.regionWholeBoneRatio > 0 && ownLen >= opt.regionWholeBoneRatio * mainLen[l] && insideLen(bone[i], l) >= 0.5 * ownLen) continue;
      // A part is no thicker than regionMaxReach x the character's size: a
      // point farther from the main bone is in a region that merged parts.
      double tm = 0;
      const double dm = segmentDistance(Vec2(p0[i].x, p0[i].y), j0[skel.bones(mainBone[l], 0)],
                                        j0[skel.bones(mainBone[l], 1)], &tm);
      if (opt.regionMaxReach > 0 && dm > opt.regionMaxReach * skelDiag) continue;
      if (insideLen(bone[i], l) < opt.regionShortRatio * mainLen[l]) visBone[i] = mainBone[l];
    }
  }

  void samplePoints(const cv::Mat& mask0) {
    const int B = skel.boneCount();
    std::vector<double> boneLen(B);
    for (int k = 0; k < B; ++k) boneLen[k] = (j0[skel.bones(k, 0)] - j0[skel.bones(k, 1)]).norm();
    std::vector<double> sorted = boneLen;
    std::sort(sorted.begin(), sorted.end());
    double medianLen = sorted[sorted.size() / 2];
    double diag = std::hypot(workSize.width, workSize.height);

    // Neighbourhood radius per joint.
    auto adj = adjacency(skel);
    std::vector<double> radius(J);
    for (int j = 0; j < J; ++j) {
      if (opt.neighbourhoodRadius > 0) {
        radius[j] = opt.neighbourhoodRadius * scale;
        continue;
      }
      double shortest = 1e300;
      for (auto [nb, bi] : adj[j]) shortest = std::min(shortest, boneLen[bi]);
      radius[j] = std::clamp(0.45 * shortest, 6.0 * std::min(1.0, scale * 2), std::max(6.0, 0.05 * diag));
    }
    double band = opt.bandRadius > 0 ? opt.bandRadius * scale : std::max(4.0, 0.3 * medianLen);
    jointRadius = radius;
    sampleRadius = radius;

    cv::Mat mask;
    if (!mask0.empty()) {
      if (scale != 1.0) cv::resize(mask0, mask, workSize, 0, 0, cv::INTER_NEAREST);
      else mask = mask0;
    }

    // Candidate pixels: inside the mask (or the band), assigned to the nearest
    // bone, within the radius of one of that bone's joints.
    struct Cand {
      float x, y;
      int bone;
      float t;
    };
    std::vector<Cand> cands;
    for (int y = 0; y < workSize.height; ++y) {
      for (int x = 0; x < workSize.width; ++x) {
        Vec2 p(x + 0.5, y + 0.5);
        if (!mask.empty() && mask.at<unsigned char>(y, x) <= 127) continue;
        int bestBone = -1;
        double bestD = 1e300, bestT = 0;
        for (int k = 0; k < B; ++k) {
          double t;
          double d = segmentDistance(p, j0[skel.bones(k, 0)], j0[skel.bones(k, 1)], &t);
          if (d < bestD) bestD = d, bestBone = k, bestT = t;
        }
        if (mask.empty() && bestD > band) continue;
        int a = skel.bones(bestBone, 0), c = skel.bones(bestBone, 1);
        if ((p - j0[a]).norm() > radius[a] && (p - j0[c]).norm() > radius[c]) continue;
        cands.push_back({float(p.x()), float(p.y()), bestBone, float(bestT)});
      }
    }
    // Subsample on a regular grid to about maxPoints.
    double spacing = std::max(1.0, std::sqrt(double(cands.size()) / std::max(1, maxPoints)));
    pointSpacing = spacing;
    cv::Mat eig;
    cv::cornerMinEigenVal(gray0, eig, 5, 3);
    for (const Cand& c : cands) {
      int gx = int(std::floor((c.x - 0.5) / spacing)), gy = int(std::floor((c.y - 0.5) / spacing));
      float cx = float((gx + 0.5) * spacing), cy = float((gy + 0.5) * spacing);
      if (std::abs(c.x - 0.5f - cx) > 0.5f || std::abs(c.y - 0.5f - cy) > 0.5f) continue;
      p0.emplace_back(c.x, c.y);
      bone.push_back(c.bone);
      boneT.push_back(c.t);
    }
    // Texture weight from the minimum eigenvalue of the structure tensor.
    std::vector<float> e(p0.size());
    for (size_t i = 0; i < p0.size(); ++i)
      e[i] = eig.at<float>(std::min(workSize.height - 1, int(p0[i].y)), std::min(workSize.width - 1, int(p0[i].x)));
    std::vector<float> es = e;
    float ref = 1e-6f;
    if (!es.empty()) {
      std::nth_element(es.begin(), es.begin() + es.size() * 8 / 10, es.end());
      ref = std::max(ref, es[es.size() * 8 / 10]);
    }
    texture.resize(p0.size());
    for (size_t i = 0; i < p0.size(); ++i) texture[i] = 0.25f + 0.75f * std::min(1.f, e[i] / ref);

    // Neighbourhoods: points of incident bones within the radius; at least
    // the nearest kMin such points.
    const size_t kMin = 10;
    nbr.assign(J, {});
    homeJoint.assign(p0.size(), -1);
    std::vector<double> homeD(p0.size(), 1e300);
    for (int j = 0; j < J; ++j) {
      std::vector<std::pair<double, int>> byDist;
      for (size_t i = 0; i < p0.size(); ++i) {
        int k = bone[i];
        if (skel.bones(k, 0) != j && skel.bones(k, 1) != j) continue;
        byDist.emplace_back((Vec2(p0[i].x, p0[i].y) - j0[j]).norm(), int(i));
      }
      std::sort(byDist.begin(), byDist.end());
      double sigma = 0.6 * radius[j];
      for (size_t r = 0; r < byDist.size(); ++r) {
        auto [d, i] = byDist[r];
        if (d > radius[j] && r >= kMin) break;
        double w = std::exp(-d * d / (2 * sigma * sigma)) * texture[i];
        nbr[j].idx.push_back(i);
        nbr[j].w.push_back(w);
        nbr[j].total += w;
        if (d < homeD[i]) homeD[i] = d, homeJoint[i] = j;
      }
    }
    cur = p0;
    alive.assign(p0.size(), 1);
    quality.assign(p0.size(), 1.f);
    ref0.resize(p0.size());
    for (size_t i = 0; i < p0.size(); ++i) ref0[i] = sampleGray(gray0, p0[i].x, p0[i].y);
  }

  /// Points whose grey value here agrees with frame 0's (within 20): the
  /// live points at their positions (live = true), or all points at their
  /// positions predicted from the pose (how well the pose explains the frame).
  int agreeingPoints(const cv::Mat& gray, bool live) const {
    int n = 0;
    for (size_t i = 0; i < cur.size(); ++i) {
      if (live && !alive[i]) continue;
      Vec2 q = live ? Vec2(cur[i].x, cur[i].y) : predict(int(i));
      if (q.allFinite() && std::abs(sampleGray(gray, q.x(), q.y()) - ref0[i]) < 20.f) ++n;
    }
    return n;
  }

  /// Whole-skeleton re-detection when tracking is lost: the frame-0
  /// character (its sampled points' region, masked) is matched against the
  /// whole frame at a coarse scale over a range of rotations; the best
  /// placement warps frame 0 for an LK re-match of every point. Adopted
  /// (points and joints reset to the placement) when it brings back clearly
  /// more points agreeing with frame 0 than the tracked state has.
  bool redetect(const cv::Mat& gray, int agreeingNow) {
    if (p0.size() < 20) return false;
    float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
    for (const auto& p : p0) x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
    const double side = std::max(x1 - x0, y1 - y0);
    if (side < 8) return false;
    const double f = std::max(1.0, side / 40.0);
    const Vec2 c0(0.5 * (x0 + x1), 0.5 * (y0 + y1));
    // Square template canvas (coarse pixels) holding the character at any rotation.
    const double half = 0.5 * std::hypot(x1 - x0, y1 - y0) + 2 * pointSpacing;
    const int ts = std::max(8, int(std::ceil(2 * half / f)));
    cv::Mat search;
    cv::resize(gray, search, cv::Size(std::max(1, int(std::lround(workSize.width / f))),
                                      std::max(1, int(std::lround(workSize.height / f)))), 0, 0, cv::INTER_AREA);
    if (search.cols <= ts || search.rows <= ts) return false;
    cv::Mat sf;
    search.convertTo(sf, CV_32F);
    double bestCost = 1e300, bestAng = 0;
    cv::Point2d bestC;
    const double stepDeg = opt.redetectStep > 0 ? opt.redetectStep : (opt.mode == TrackerMode::Fast ? 15.0 : 7.5);
    const double range = opt.redetectRange * M_PI / 180, stepA = stepDeg * M_PI / 180;
    for (double ang = -range; ang <= range + 1e-9; ang += stepA) {
      // coarse template: q = R (p - c0) / f + (ts/2, ts/2)
      double cs = std::cos(ang) / f, sn = std::sin(ang) / f;
      cv::Mat aff = (cv::Mat_<double>(2, 3) << cs, -sn, 0.5 * ts - (cs * c0.x() - sn * c0.y()), sn, cs,
                     0.5 * ts - (sn * c0.x() + cs * c0.y()));
      cv::Mat tmpl, tf;
      cv::warpAffine(gray0, tmpl, aff, cv::Size(ts, ts), cv::INTER_AREA, cv::BORDER_CONSTANT);
      tmpl.convertTo(tf, CV_32F);
      cv::Mat mask(ts, ts, CV_8UC1, cv::Scalar(0));
      int rad = std::max(1, int(std::lround(0.75 * pointSpacing / f)));
      for (const auto& p : p0) {
        double qx = cs * (p.x - c0.x()) - sn * (p.y - c0.y()) + 0.5 * ts, qy = sn * (p.x - c0.x()) + cs * (p.y - c0.y()) + 0.5 * ts;
        cv::circle(mask, cv::Point(int(qx), int(qy)), rad, 255, cv::FILLED);
      }
      double area = cv::countNonZero(mask);
      if (area < 8) continue;
      cv::Mat res;
      cv::matchTemplate(sf, tf, res, cv::TM_SQDIFF, mask);
      double mn;
      cv::Point loc;
      cv::minMaxLoc(res, &mn, nullptr, &loc, nullptr);
      double cost = mn / area;
      if (cost < bestCost) bestCost = cost, bestAng = ang, bestC = cv::Point2d((loc.x + 0.5 * ts) * f, (loc.y + 0.5 * ts) * f);
    }
    if (!(bestCost < 1e300)) return false;
    Mat2 R;
    R << std::cos(bestAng), -std::sin(bestAng), std::sin(bestAng), std::cos(bestAng);
    Vec2 t = Vec2(bestC.x, bestC.y) - R * c0;  // q = R p + t
    // LK re-match of every point from frame 0 warped by the placement.
    cv::Mat aff = (cv::Mat_<double>(2, 3) << R(0, 0), R(0, 1), t.x(), R(1, 0), R(1, 1), t.y());
    cv::Mat warped;
    cv::warpAffine(gray0, warped, aff, workSize, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    std::vector<cv::Point2f> from(p0.size()), to, back;
    for (size_t i = 0; i < p0.size(); ++i) {
      Vec2 q = R * Vec2(p0[i].x, p0[i].y) + t;
      from[i] = cv::Point2f(float(q.x()), float(q.y()));
    }
    to = from;
    std::vector<unsigned char> st1, st2;
    std::vector<float> e1, e2;
    cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
    cv::calcOpticalFlowPyrLK(warped, gray, from, to, st1, e1, cv::Size(15, 15), 2, crit, cv::OPTFLOW_USE_INITIAL_FLOW);
    back = from;
    cv::calcOpticalFlowPyrLK(gray, warped, to, back, st2, e2, cv::Size(15, 15), 2, crit, cv::OPTFLOW_USE_INITIAL_FLOW);
    std::vector<unsigned char> ok(p0.size(), 0);
    int n = 0;
    const float lim = float(2 * f + 4);
    for (size_t i = 0; i < p0.size(); ++i) {
      if (!st1[i] || !st2[i]) continue;
      float fb = std::hypot(back[i].x - from[i].x, back[i].y - from[i].y);
      float moved = std::hypot(to[i].x - from[i].x, to[i].y - from[i].y);
      if (fb > opt.fbThreshold || moved > lim || e1[i] > 14.f) continue;
      if (to[i].x < 0 || to[i].y < 0 || to[i].x >= workSize.width || to[i].y >= workSize.height) continue;
      if (std::abs(sampleGray(gray, to[i].x, to[i].y) - ref0[i]) >= 20.f) continue;
      ok[i] = 1;
      ++n;
    }
    if (n < opt.redetectGain * agreeingNow || n < 0.2 * double(p0.size())) return false;
    for (size_t i = 0; i < p0.size(); ++i) {
      alive[i] = ok[i];
      cur[i] = ok[i] ? to[i] : from[i];
      quality[i] = 0.5f;
    }
    for (int j = 0; j < J; ++j) {
      pos[j] = R * j0[j] + t;
      A[j] = R;
      b[j] = pos[j];
    }
    prevPos = pos;
    lastShift = Vec2::Zero();
    ++redetections;
    return true;
  }

  /// Prediction of point i from its bone's joint transforms (blend along the bone).
  Vec2 predict(int i) const {
    int a = skel.bones(bone[i], 0), c = skel.bones(bone[i], 1);
    Vec2 p(p0[i].x, p0[i].y);
    Vec2 qa = A[a] * (p - j0[a]) + b[a];
    Vec2 qc = A[c] * (p - j0[c]) + b[c];
    double t = boneT[i];
    return (1 - t) * qa + t * qc;
  }

  cv::Rect workRoi() const {
    float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
    for (size_t i = 0; i < cur.size(); ++i) {
      if (!alive[i]) continue;
      x0 = std::min(x0, cur[i].x), y0 = std::min(y0, cur[i].y);
      x1 = std::max(x1, cur[i].x), y1 = std::max(y1, cur[i].y);
    }
    for (int j = 0; j < J; ++j) {
      x0 = std::min(x0, float(pos[j].x())), y0 = std::min(y0, float(pos[j].y()));
      x1 = std::max(x1, float(pos[j].x())), y1 = std::max(y1, float(pos[j].y()));
    }
    float m = std::max(32.f, 0.25f * std::max(x1 - x0, y1 - y0));
    int ix0 = std::max(0, int(x0 - m)), iy0 = std::max(0, int(y0 - m));
    int ix1 = std::min(workSize.width, int(x1 + m) + 1), iy1 = std::min(workSize.height, int(y1 + m) + 1);
    if (ix1 - ix0 < 32 || iy1 - iy0 < 32) return cv::Rect(0, 0, workSize.width, workSize.height);
    return cv::Rect(ix0, iy0, ix1 - ix0, iy1 - iy0);
  }

  /// Translation of the whole character from the previous frame to this one
  /// (work pixels), by masked template matching at a coarse scale around the
  /// previous shift; catches motions too fast for the flow.
  Vec2 coarseShift(const cv::Mat& gray, const std::vector<int>& ids) {
    float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
    for (int i : ids) {
      x0 = std::min(x0, cur[i].x), y0 = std::min(y0, cur[i].y);
      x1 = std::max(x1, cur[i].x), y1 = std::max(y1, cur[i].y);
    }
    if (ids.size() < 20 || x1 - x0 < 8 || y1 - y0 < 8) return Vec2::Zero();
    const double side = std::max(x1 - x0, y1 - y0);
    const double f = std::max(1.0, side / 40.0);  // coarse pixel size
    const int pad = 2;
    cv::Rect tr(int(std::floor(x0)) - pad, int(std::floor(y0)) - pad, int(std::ceil(x1 - x0)) + 2 * pad + 1,
                int(std::ceil(y1 - y0)) + 2 * pad + 1);
    tr &= cv::Rect(0, 0, workSize.width, workSize.height);
    if (tr.width < 8 || tr.height < 8) return Vec2::Zero();
    Vec2 c0 = lastShift;
    const int range = int(std::ceil(0.45 * side));  // search +- range around the previous shift
    cv::Size ts(std::max(4, int(std::lround(tr.width / f))), std::max(4, int(std::lround(tr.height / f))));
    cv::Mat tmpl;
    cv::resize(prevGray(tr), tmpl, ts, 0, 0, cv::INTER_AREA);
    cv::Mat mask(ts, CV_8UC1, cv::Scalar(0));
    int rad = std::max(1, int(std::lround(1.5 * pointSpacing / f)));
    for (int i : ids)
      cv::circle(mask, cv::Point(int((cur[i].x - tr.x) / f), int((cur[i].y - tr.y) / f)), rad, 255, cv::FILLED);
    cv::Rect sr(tr.x + int(std::lround(c0.x())) - range, tr.y + int(std::lround(c0.y())) - range, tr.width + 2 * range,
                tr.height + 2 * range);
    cv::Mat search;
    cv::Size ss(int(std::lround(sr.width / f)), int(std::lround(sr.height / f)));
    if (ss.width <= ts.width || ss.height <= ts.height) return Vec2::Zero();
    cv::Mat big;
    cv::getRectSubPix(gray, sr.size(), cv::Point2f(sr.x + 0.5f * (sr.width - 1), sr.y + 0.5f * (sr.height - 1)), big);
    cv::resize(big, search, ss, 0, 0, cv::INTER_AREA);
    cv::Mat tf, sf, res;
    tmpl.convertTo(tf, CV_32F);
    search.convertTo(sf, CV_32F);
    cv::matchTemplate(sf, tf, res, cv::TM_SQDIFF, mask);
    double mn;
    cv::Point loc;
    cv::minMaxLoc(res, &mn, nullptr, &loc, nullptr);
    // Sub-pixel refinement (parabola) of the minimum.
    auto sub = [&](float l, float m, float r) {
      float den = l - 2 * m + r;
      return den > 1e-6f ? std::clamp(0.5f * (l - r) / den, -0.5f, 0.5f) : 0.f;
    };
    double dx = loc.x, dy = loc.y;
    if (loc.x > 0 && loc.x < res.cols - 1)
      dx += sub(res.at<float>(loc.y, loc.x - 1), res.at<float>(loc.y, loc.x), res.at<float>(loc.y, loc.x + 1));
    if (loc.y > 0 && loc.y < res.rows - 1)
      dy += sub(res.at<float>(loc.y - 1, loc.x), res.at<float>(loc.y, loc.x), res.at<float>(loc.y + 1, loc.x));
    // Template origin in the search image corresponds to shift = dx*f' - range.
    double fx = double(sr.width) / ss.width, fy = double(sr.height) / ss.height;
    Vec2 d(dx * fx - range + c0.x(), dy * fy - range + c0.y());
    if (!d.allFinite()) return Vec2::Zero();
    lastShift = d;
    return d;
  }

  void propagate(const cv::Mat& gray) {
    const float fbThr = float(opt.fbThreshold);
    std::vector<int> ids;
    for (size_t i = 0; i < cur.size(); ++i)
      if (alive[i]) ids.push_back(int(i));
    if (ids.empty()) return;
    // Fast: pyramidal LK forward and backward on the live points. Best: DIS
    // only (measured: taking LK's candidate where it has the lower
    // forward-backward error gains 0.01 <delta>avg on synthetic cases but
    // drags points along the edge of an occluder sliding over them).
    std::vector<cv::Point2f> from, to, back;
    const bool useLk = opt.mode == TrackerMode::Fast;
    for (int i : ids) from.push_back(cur[i]);
    std::vector<unsigned char> st1, st2;
    std::vector<float> e1, e2;
    cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
    // Coarse whole-character shift first (fast motion: jumps, hops).
    cv::Point2f shift(0.f, 0.f);
    if (opt.coarseShift && opt.mode == TrackerMode::Best) {
      Vec2 d = coarseShift(gray, ids);
      // Small shifts are left to the flow (the coarse estimate is noisier).
      if (d.norm() >= opt.coarseShiftMin * scale)
        shift = cv::Point2f(float(std::round(d.x())), float(std::round(d.y())));
    }
    to = from;
    for (auto& z : to) z += shift;
    if (useLk) {
      // prevPyr, curPyr: the pyramids of prevGray and gray.
      cv::calcOpticalFlowPyrLK(prevPyr, curPyr, from, to, st1, e1, cv::Size(15, 15), 3, crit,
                               cv::OPTFLOW_USE_INITIAL_FLOW);
      back = from;
      cv::calcOpticalFlowPyrLK(curPyr, prevPyr, to, back, st2, e2, cv::Size(15, 15), 3, crit,
                               cv::OPTFLOW_USE_INITIAL_FLOW);
    }
    std::vector<float> lkErr(ids.size(), 1e30f);
    for (size_t k = 0; useLk && k < ids.size(); ++k) {
      bool inside = to[k].x >= 0 && to[k].y >= 0 && to[k].x < workSize.width && to[k].y < workSize.height;
      if (st1[k] && st2[k] && inside) lkErr[k] = std::hypot(back[k].x - from[k].x, back[k].y - from[k].y);
    }
    if (opt.mode == TrackerMode::Best) {
      // DIS dense flow, forward and backward, on the region of the character,
      // the current frame taken shifted by sh (the coarse shift).
      cv::Rect roi = workRoi();
      cv::Mat a = prevGray(roi).clone();
      const float ox = float(roi.x), oy = float(roi.y);
      auto dense = [&](cv::Point2f sh, std::vector<cv::Point2f>& dst, std::vector<float>& err) {
        cv::Mat c, fwd, bwd;
        cv::getRectSubPix(gray, roi.size(),
                          cv::Point2f(roi.x + sh.x + 0.5f * (roi.width - 1), roi.y + sh.y + 0.5f * (roi.height - 1)), c);
        dis->calc(a, c, fwd);
        dis->calc(c, a, bwd);
        int n = 0;  // points passing the check whose grey value is kept (within 8 levels)
        for (size_t k = 0; k < ids.size(); ++k) {
          int i = ids[k];
          float x = cur[i].x - ox, y = cur[i].y - oy;
          cv::Vec2f f = sampleFlow(fwd, x, y);
          float qx = x + f[0], qy = y + f[1];
          cv::Vec2f g = sampleFlow(bwd, qx, qy);
          float e = std::hypot(qx + g[0] - x, qy + g[1] - y);
          bool inside = qx >= 0 && qy >= 0 && qx < roi.width && qy < roi.height;
          if (inside && e < err[k]) {
            err[k] = e;
            dst[k] = cv::Point2f(qx + ox, qy + oy) + sh;
          }
          if (inside && e <= fbThr &&
              std::abs(sampleGray(gray, dst[k].x, dst[k].y) - sampleGray(prevGray, cur[i].x, cur[i].y)) < 8.f)
            ++n;
        }
        return n;
      };
      std::vector<float> err1 = lkErr;
      int n1 = dense(shift, to, err1);
      if (opt.coarseShiftVerify && (shift.x != 0.f || shift.y != 0.f)) {
        // The shift is kept unless the flow without it explains clearly more
        // points, and most of them (flat colours: the coarse match ties
        // anywhere, and a shift picked by the noise lost every point; a
        // character that left the region, e.g. a teleport, is explained by
        // neither, the shift is kept and the loss goes to re-detection).
        std::vector<cv::Point2f> to0 = from;
        std::vector<float> err0 = lkErr;
        int n0 = dense(cv::Point2f(0.f, 0.f), to0, err0);
        if (n1 < opt.coarseShiftVerifyRatio * n0 && n0 >= 0.5 * double(ids.size())) {
          to.swap(to0);
          err1.swap(err0);
          lastShift = Vec2::Zero();
        }
      }
      lkErr.swap(err1);
    }
    for (size_t k = 0; k < ids.size(); ++k) {
      int i = ids[k];
      float err = lkErr[k];
      if (!(err <= fbThr)) {
        alive[i] = 0;
        continue;
      }
      cur[i] = to[k];
      quality[i] = 1.f / (1.f + (err / (0.5f * fbThr)) * (err / (0.5f * fbThr)));
    }
  }

  /// Cauchy-IRLS affine fit of joint j's live points; returns the live weight fraction.
  double fitJoint(int j) {
    const Nbr& n = nbr[j];
    std::vector<int> ids;
    std::vector<double> w0;
    double liveW = 0;
    for (size_t k = 0; k < n.idx.size(); ++k) {
      int i = n.idx[k];
      if (!alive[i]) continue;
      ids.push_back(i);
      w0.push_back(n.w[k] * quality[i]);
      liveW += n.w[k];
    }
    double frac = n.total > 0 ? liveW / n.total : 0.0;
    if (ids.size() < 3) return 0.0;
    const double c = 1.0;  // Cauchy scale, work pixels
    Mat2 Ak = A[j];
    Vec2 bk = b[j];
    // Initial translation: weighted median-free mean displacement under the previous A.
    {
      Vec2 s = Vec2::Zero();
      double sw = 0;
      for (size_t k = 0; k < ids.size(); ++k) {
        Vec2 d = Vec2(p0[ids[k]].x, p0[ids[k]].y) - j0[j];
        s += w0[k] * (Vec2(cur[ids[k]].x, cur[ids[k]].y) - Ak * d);
        sw += w0[k];
      }
      bk = s / sw;
    }
    std::vector<double> r(ids.size());
    for (int it = 0; it < 6; ++it) {
      Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
      Eigen::Matrix<double, 3, 2> R = Eigen::Matrix<double, 3, 2>::Zero();
      double sd2 = 0, sw = 0;
      for (size_t k = 0; k < ids.size(); ++k) {
        int i = ids[k];
        Vec2 d = Vec2(p0[i].x, p0[i].y) - j0[j];
        Vec2 q(cur[i].x, cur[i].y);
        double res = (Ak * d + bk - q).norm();
        r[k] = res;
        double w = w0[k] * (it == 0 ? 1.0 : 1.0 / (1.0 + (res / c) * (res / c)));
        Eigen::Vector3d h(d.x(), d.y(), 1.0);
        M += w * h * h.transpose();
        R += w * h * q.transpose();
        sd2 += w * d.squaredNorm();
        sw += w;
      }
      if (sw <= 0) break;
      double lambda = 0.05 * sd2 + 1e-6;
      M(0, 0) += lambda;
      M(1, 1) += lambda;
      R.row(0) += lambda * A[j].col(0).transpose();
      R.row(1) += lambda * A[j].col(1).transpose();
      Eigen::Matrix<double, 3, 2> X = M.ldlt().solve(R);
      // q = A d + b with A = X.topRows(2)^T, b = X.row(2)^T.
      Ak = X.topRows(2).transpose();
      bk = X.row(2).transpose();
    }
    // Guard against degenerate fits.
    double det = Ak.determinant();
    if (!std::isfinite(det) || det < 0.2 || det > 5.0 || !bk.allFinite()) {
      Ak = A[j];
    }
    A[j] = Ak;
    b[j] = bk;
    // Drop points moving with something else (only in the fit of their home joint).
    for (size_t k = 0; k < ids.size(); ++k) {
      int i = ids[k];
      if (homeJoint[i] != j) continue;
      Vec2 d = Vec2(p0[i].x, p0[i].y) - j0[j];
      double res = (Ak * d + bk - Vec2(cur[i].x, cur[i].y)).norm();
      if (res > opt.outlierResidual + 0.1 * d.norm()) {
        alive[i] = 0;
        dropped.push_back(i);
      }
    }
    return frac;
  }

  void placeJoints(const std::vector<double>& frac, const std::vector<Mat2>& prevA) {
    // A joint is placed by its own fit while a few of its points live
    // (minFitFraction); it is reported visible above minVisibleFraction.
    std::vector<bool> fitted(J);
    for (int j = 0; j < J; ++j) fitted[j] = frac[j] >= std::min(opt.minFitFraction, opt.minVisibleFraction);
    for (int j : tree.order) {
      int p = tree.parent[j];
      Vec2 q;
      if (fitted[j]) {
        q = b[j];
      } else if (p < 0) {
        // Hidden root: move with the visible children's mean displacement.
        Vec2 s = Vec2::Zero();
        int n = 0;
        for (int k = 0; k < J; ++k)
          if (tree.parent[k] == j && fitted[k]) s += b[k] - prevPos[k], ++n;
        q = prevPos[j] + (n > 0 ? Vec2(s / n) : Vec2::Zero());
      } else {
        Mat2 rot = rotationPart(A[p] * prevA[p].inverse());
        q = pos[p] + rot * (prevPos[j] - prevPos[p]);
      }
      if (p >= 0) {
        // Bone length: slow change, bounded relative to frame 0.
        Vec2 v = q - pos[p];
        double L = v.norm();
        double Lprev = (prevPos[j] - prevPos[p]).norm();
        double lo = std::max(Lprev * (1 - opt.maxBoneStretchPerFrame), len0[j] / opt.maxBoneScale);
        double hi = std::min(Lprev * (1 + opt.maxBoneStretchPerFrame), len0[j] * opt.maxBoneScale);
        if (lo > hi) lo = hi = std::clamp(Lprev, len0[j] / opt.maxBoneScale, len0[j] * opt.maxBoneScale);
        double Lc = std::clamp(L, lo, hi);
        if (L > 1e-9) q = pos[p] + v * (Lc / L);
        else q = pos[p] + (prevPos[j] - prevPos[p]);
      }
      pos[j] = q;
      if (!fitted[j]) {
        // Keep the hidden joint's transform consistent with where it is carried.
        if (p >= 0) A[j] = rotationPart(A[p] * prevA[p].inverse()) * A[j];
      }
      b[j] = q;
      vis[j] = frac[j] >= opt.minVisibleFraction;
    }
  }

  /// Points dropped by their joints' fits (moving with something else) that
  /// move like another bone near them in frame 0 are given to that bone (a
  /// frame-0 overlap, e.g. crossed legs, put them on the wrong one) and kept.
  void reassignDropped() {
    const int B = skel.boneCount();
    for (int i : dropped) {
      if (alive[i]) continue;
      Vec2 p(p0[i].x, p0[i].y), q(cur[i].x, cur[i].y);
      int old = bone[i];
      double oldRes = (predict(i) - q).norm();
      int bestK = -1;
      double bestRes = 1e300, bestT = 0;
      for (int k = 0; k < B; ++k) {
        if (k == old) continue;
        int a = skel.bones(k, 0), c = skel.bones(k, 1);
        double t;
        double d = segmentDistance(p, j0[a], j0[c], &t);
        if (d > opt.reassignDistance * std::max(sampleRadius[a], sampleRadius[c])) continue;
        Vec2 qa = A[a] * (p - j0[a]) + b[a], qc = A[c] * (p - j0[c]) + b[c];
        double res = ((1 - t) * qa + t * qc - q).norm();
        if (res < bestRes) bestRes = res, bestK = k, bestT = t;
      }
      if (bestK < 0 || bestRes > opt.outlierResidual || bestRes > 0.5 * oldRes) continue;
      // Move the point's neighbourhood membership from the old bone's joints to the new one's.
      for (int j : {int(skel.bones(old, 0)), int(skel.bones(old, 1))}) {
        Nbr& n = nbr[j];
        for (size_t k = 0; k < n.idx.size(); ++k)
          if (n.idx[k] == i) {
            n.total -= n.w[k];
            n.idx.erase(n.idx.begin() + k);
            n.w.erase(n.w.begin() + k);
            break;
          }
      }
      bone[i] = bestK;
      visBone[i] = bestK;
      boneT[i] = float(bestT);
      homeJoint[i] = -1;
      double homeD = 1e300;
      for (int j : {int(skel.bones(bestK, 0)), int(skel.bones(bestK, 1))}) {
        double d = (p - j0[j]).norm();
        if (d > sampleRadius[j]) continue;
        double sigma = 0.6 * sampleRadius[j];
        double w = std::exp(-d * d / (2 * sigma * sigma)) * texture[i];
        nbr[j].idx.push_back(i);
        nbr[j].w.push_back(w);
        nbr[j].total += w;
        if (d < homeD) homeD = d, homeJoint[i] = j;
      }
      alive[i] = 1;
      quality[i] = 0.5f;
    }
    dropped.clear();
  }

  /// Visibility from what is on top at each joint's position now: the live
  /// points (points that pass the flow checks are seen, the ones under an
  /// occluder are lost) within a small radius of the joint, split into the
  /// joint's own (points of bones incident to it) and foreign ones. A joint
  /// is hidden when foreign points cover it and few own points are left, or
  /// when no point is left around it and its neighbourhood is lost.
  void decideVisibility(const std::vector<double>& frac, const cv::Mat& gray) {
    std::vector<double> own(J, 0.0), foreign(J, 0.0);
    for (int j = 0; j < J; ++j) {
      const double r = std::max(2.5 * pointSpacing, opt.visibilityRadius * jointRadius[j]);
      const double r2 = r * r, s2 = 2 * (0.6 * r) * (0.6 * r);
      for (size_t i = 0; i < cur.size(); ++i) {
        if (!alive[i]) continue;
        double dx = cur[i].x - pos[j].x(), dy = cur[i].y - pos[j].y();
        double d2 = dx * dx + dy * dy;
        if (d2 > r2) continue;
        double w = std::exp(-d2 / s2) * quality[i];
        int k = visBone[i];
        if (skel.bones(k, 0) == j || skel.bones(k, 1) == j) own[j] += w;
        else foreign[j] += w;
      }
    }
    for (int j = 0; j < J; ++j) {
      bool covered = foreign[j] > 0 && own[j] < opt.visibleOwnRatio * foreign[j];
      bool lost = frac[j] < opt.minVisibleFraction && own[j] + foreign[j] <= 0;
      if (lost && opt.lostAppearanceCheck) lost = !looksAsOnFrameZero(j, gray);
      vis[j] = !covered && !lost;
    }
  }

  /// Whether joint j, whose neighbourhood points all died (flat colours
  /// and blur fail the flow's checks), still shows its frame-0 look: of the
  /// frame-0 points within its visibility radius, placed where the bones
  /// put them now, at least lostAgreeFraction have their frame-0 grey value
  /// within lostAgreeGrey levels.
  bool looksAsOnFrameZero(int j, const cv::Mat& gray) const {
    const double r = std::max(2.5 * pointSpacing, opt.visibilityRadius * jointRadius[j]);
    int n = 0, agree = 0;
    for (size_t i = 0; i < p0.size(); ++i) {
      double dx = p0[i].x - j0[j].x(), dy = p0[i].y - j0[j].y();
      if (dx * dx + dy * dy > r * r) continue;
      Vec2 q = predict(int(i));
      if (!q.allFinite()) continue;
      ++n;
      if (std::abs(sampleGray(gray, q.x(), q.y()) - ref0[i]) < opt.lostAgreeGrey) ++agree;
    }
    return n > 0 && agree >= opt.lostAgreeFraction * n;
  }

  /// Re-matching against frame 0 warped per bone by the bone's current
  /// similarity (from its two joints), so that rotated limbs still match.
  void rematchWarped(const cv::Mat& gray) {
    const int B = skel.boneCount();
    std::vector<std::vector<int>> byBone(B);
    for (size_t i = 0; i < cur.size(); ++i) byBone[bone[i]].push_back(int(i));
    const float fbThr = float(opt.fbThreshold);
    cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
    const cv::Size win(15, 15);
    for (int k = 0; k < B; ++k) {
      if (byBone[k].empty()) continue;
      int a = skel.bones(k, 0), c = skel.bones(k, 1);
      Vec2 v0 = j0[c] - j0[a], v = pos[c] - pos[a];
      double n0 = v0.norm(), n = v.norm();
      if (n0 < 1e-9 || n < 1e-9) continue;
      double s = std::clamp(n / n0, 0.5, 2.0);
      double ang = std::atan2(v.y(), v.x()) - std::atan2(v0.y(), v0.x());
      Mat2 R;
      R << std::cos(ang), -std::sin(ang), std::sin(ang), std::cos(ang);
      Mat2 M = s * R;
      Vec2 mid0 = 0.5 * (j0[a] + j0[c]), mid = 0.5 * (pos[a] + pos[c]);
      Vec2 t = mid - M * mid0;  // q = M p + t
      // Region of the bone's points in the current frame.
      std::vector<int> ids;
      std::vector<cv::Point2f> from, to;
      std::vector<float> limit;
      float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
      for (int i : byBone[k]) {
        Vec2 w = M * Vec2(p0[i].x, p0[i].y) + t;
        Vec2 q = alive[i] ? Vec2(cur[i].x, cur[i].y) : predict(i);
        if (!q.allFinite() || !w.allFinite()) continue;
        ids.push_back(i);
        from.emplace_back(float(w.x()), float(w.y()));
        to.emplace_back(float(q.x()), float(q.y()));
        limit.push_back(float(alive[i] ? opt.rematchRadius : 2 * opt.rematchRadius));
        for (const cv::Point2f& z : {from.back(), to.back()}) {
          x0 = std::min(x0, z.x), y0 = std::min(y0, z.y);
          x1 = std::max(x1, z.x), y1 = std::max(y1, z.y);
        }
      }
      if (ids.empty()) continue;
      const float m = 24.f;
      int ix0 = std::max(0, int(std::floor(x0 - m))), iy0 = std::max(0, int(std::floor(y0 - m)));
      int ix1 = std::min(workSize.width, int(std::ceil(x1 + m))), iy1 = std::min(workSize.height, int(std::ceil(y1 + m)));
      if (ix1 - ix0 < 16 || iy1 - iy0 < 16) continue;
      cv::Rect roi(ix0, iy0, ix1 - ix0, iy1 - iy0);
      cv::Mat aff = (cv::Mat_<double>(2, 3) << M(0, 0), M(0, 1), t.x() - ix0, M(1, 0), M(1, 1), t.y() - iy0);
      cv::Mat tmpl;
      cv::warpAffine(gray0, tmpl, aff, roi.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      cv::Mat img = gray(roi);
      for (auto& z : from) z -= cv::Point2f(float(ix0), float(iy0));
      for (auto& z : to) z -= cv::Point2f(float(ix0), float(iy0));
      std::vector<cv::Point2f> pred = to, back = from;
      std::vector<unsigned char> st1, st2;
      std::vector<float> e1, e2;
      cv::calcOpticalFlowPyrLK(tmpl, img, from, to, st1, e1, win, 1, crit, cv::OPTFLOW_USE_INITIAL_FLOW);
      cv::calcOpticalFlowPyrLK(img, tmpl, to, back, st2, e2, win, 1, crit, cv::OPTFLOW_USE_INITIAL_FLOW);
      for (size_t q = 0; q < ids.size(); ++q) {
        int i = ids[q];
        if (!st1[q] || !st2[q]) continue;
        float fb = std::hypot(back[q].x - from[q].x, back[q].y - from[q].y);
        float moved = std::hypot(to[q].x - pred[q].x, to[q].y - pred[q].y);
        if (fb > fbThr || moved > limit[q] || e1[q] > 14.f) continue;
        if (to[q].x < 0 || to[q].y < 0 || to[q].x >= roi.width || to[q].y >= roi.height) continue;
        cur[i] = to[q] + cv::Point2f(float(ix0), float(iy0));
        if (!alive[i]) quality[i] = 0.5f;
        alive[i] = 1;
      }
    }
  }

  static float sampleGray(const cv::Mat& g, double x, double y) {
    x = std::clamp(x, 0.0, double(g.cols - 1));
    y = std::clamp(y, 0.0, double(g.rows - 1));
    int x0 = int(x), y0 = int(y);
    int x1 = std::min(x0 + 1, g.cols - 1), y1 = std::min(y0 + 1, g.rows - 1);
    float fx = float(x - x0), fy = float(y - y0);
    const float a = g.at<unsigned char>(y0, x0), b = g.at<unsigned char>(y0, x1);
    const float c = g.at<unsigned char>(y1, x0), d = g.at<unsigned char>(y1, x1);
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
  }

  /// Articulated search: each bone (root outwards) turned about its parent
  /// joint over a range of angles, scored by the appearance of its frame-0
  /// points against this frame; adopted (with the subtree) when clearly
  /// better than the flow's pose. Catches limbs turning too fast for the flow.
  void boneSearch(const cv::Mat& gray, const std::vector<double>& frac) {
    const int B = skel.boneCount();
    std::vector<std::vector<int>> byBone(B);
    for (size_t i = 0; i < p0.size(); ++i) byBone[bone[i]].push_back(int(i));
    std::vector<float> ref(p0.size());
    for (size_t i = 0; i < p0.size(); ++i) ref[i] = sampleGray(gray0, p0[i].x, p0[i].y);
    // bone index per child joint
    std::vector<int> boneOf(J, -1);
    for (int k = 0; k < B; ++k) {
      int a = skel.bones(k, 0), c = skel.bones(k, 1);
      if (tree.parent[c] == a) boneOf[c] = k;
      else if (tree.parent[a] == c) boneOf[a] = k;
    }
    const double step = opt.boneSearchStep * M_PI / 180, range = opt.boneSearchRange * M_PI / 180;
    for (int c : tree.order) {
      int a = tree.parent[c];
      if (a < 0 || boneOf[c] < 0) continue;
      const std::vector<int>& pts = byBone[boneOf[c]];
      if (pts.size() < 8) continue;
      Vec2 v0 = j0[c] - j0[a], v = pos[c] - pos[a];
      double n0 = v0.norm(), n = v.norm();
      if (n0 < 1e-9 || n < 1e-9) continue;
      double s = n / n0;
      double base = std::atan2(v.y(), v.x()) - std::atan2(v0.y(), v0.x());
      auto cost = [&](double ang) {
        double cs = std::cos(ang) * s, sn = std::sin(ang) * s;
        double sum = 0;
        for (int i : pts) {
          double dx = p0[i].x - j0[a].x(), dy = p0[i].y - j0[a].y();
          double qx = pos[a].x() + cs * dx - sn * dy, qy = pos[a].y() + sn * dx + cs * dy;
          double e = std::abs(sampleGray(gray, qx, qy) - ref[i]);
          if (qx < 0 || qy < 0 || qx > workSize.width - 1 || qy > workSize.height - 1) e = 40;
          sum += std::min(e, 40.0);
        }
        return sum / pts.size();
      };
      double c0 = cost(base), bestC = c0, bestA = base;
      if (subtreeSize[c] > opt.boneSearchMaxSubtree * J) continue;
      if (frac[c] >= opt.boneSearchMaxFrac && c0 < opt.boneSearchMinCost) continue;
      for (double d = -range; d <= range + 1e-9; d += step) {
        double cc = cost(base + d);
        if (cc < bestC) bestC = cc, bestA = base + d;
      }
      for (double d = -step; d <= step + 1e-9; d += step / 4) {
        double cc = cost(bestA + d);
        if (cc < bestC) bestC = cc, bestA = bestA + d;
      }
      if (!(bestC < opt.boneSearchGain * c0) || c0 - bestC < opt.boneSearchMinGain || std::abs(bestA - base) < 0.5 * step)
        continue;
      // Adopt: turn the subtree of c about a by (bestA - base).
      double dA = bestA - base;
      Mat2 R;
      R << std::cos(dA), -std::sin(dA), std::sin(dA), std::cos(dA);
      std::vector<bool> inSub(J, false);
      inSub[c] = true;
      for (int j : tree.order)
        if (tree.parent[j] >= 0 && inSub[tree.parent[j]]) inSub[j] = true;
      for (int j = 0; j < J; ++j) {
        if (!inSub[j]) continue;
        pos[j] = pos[a] + R * (pos[j] - pos[a]);
        A[j] = R * A[j];
        b[j] = pos[j];
      }
      // Points of the turned bones that disagree with the new pose are lost
      // (the re-matching looks for them around the new prediction).
      for (size_t i = 0; i < p0.size(); ++i) {
        int k = bone[i];
        if (!inSub[skel.bones(k, 0)] && !inSub[skel.bones(k, 1)]) continue;
        if (!alive[i]) continue;
        Vec2 q = predict(int(i));
        if ((q - Vec2(cur[i].x, cur[i].y)).norm() > 2 * opt.rematchRadius) alive[i] = 0;
      }
    }
  }

  void rematch(const cv::Mat& gray) {
    if (opt.warpedRematch) return rematchWarped(gray);
    std::vector<int> ids;
    std::vector<cv::Point2f> from, to, back;
    std::vector<float> limit;
    for (size_t i = 0; i < cur.size(); ++i) {
      Vec2 q = alive[i] ? Vec2(cur[i].x, cur[i].y) : predict(int(i));
      if (!q.allFinite() || q.x() < 0 || q.y() < 0 || q.x() >= workSize.width || q.y() >= workSize.height) continue;
      ids.push_back(int(i));
      from.push_back(p0[i]);
      to.emplace_back(float(q.x()), float(q.y()));
      limit.push_back(float(alive[i] ? opt.rematchRadius : 2 * opt.rematchRadius));
    }
    if (ids.empty()) return;
    std::vector<cv::Point2f> pred = to;
    std::vector<unsigned char> st1, st2;
    std::vector<float> e1, e2;
    cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
    // curPyr: gray's pyramid (levels 0 and 1 used).
    cv::calcOpticalFlowPyrLK(pyr0, curPyr, from, to, st1, e1, cv::Size(15, 15), 1, crit,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    back = from;
    cv::calcOpticalFlowPyrLK(curPyr, pyr0, to, back, st2, e2, cv::Size(15, 15), 1, crit,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    const float fbThr = float(opt.fbThreshold);
    for (size_t k = 0; k < ids.size(); ++k) {
      int i = ids[k];
      if (!st1[k] || !st2[k]) continue;
      float fb = std::hypot(back[k].x - from[k].x, back[k].y - from[k].y);
      float moved = std::hypot(to[k].x - pred[k].x, to[k].y - pred[k].y);
      // e1: mean absolute intensity difference of the matched 15x15 windows.
      if (fb > fbThr || moved > limit[k] || e1[k] > 14.f) continue;
      cur[i] = to[k];
      if (!alive[i]) quality[i] = 0.5f;
      alive[i] = 1;
    }
  }

  TrackStep result() const {
    TrackStep st;
    st.positions.resize(J, 2);
    st.visible = vis;
    for (int j = 0; j < J; ++j) {
      // Tracks stay inside the frame; a joint pushed out of it is hidden.
      Vec2 q = applySim(cam, pos[j]) / scale;
      Vec2 c(std::clamp(q.x(), 0.0, double(frameSize.width)), std::clamp(q.y(), 0.0, double(frameSize.height)));
      if (c != q) st.visible[j] = false;
      st.positions.row(j) = c.transpose();
    }
    st.livePoints = int(std::count(alive.begin(), alive.end(), 1));
    st.agreeingPoints = lastAgree;
    st.redetected = lastRedetected;
    st.camera = cam;
    st.camera.col(2) /= scale;
    st.cameraStatus = camStatus;
    return st;
  }

  TrackStep step(const cv::Mat& bgr) {
    cv::Mat gray = toWorkGray(bgr);
    if (gray.size() != workSize) throw std::invalid_argument("SkeletonTracker: frame size changed");
    gray = compensate(gray);
    if (curPyr.empty()) buildPyramid(gray, curPyr);
    ++frame;
    lastAgree = 0;
    lastRedetected = false;
    propagate(gray);
    std::vector<Mat2> prevA = A;
    std::vector<double> frac(J, 0.0);
    prevPos = pos;
    dropped.clear();
    for (int j = 0; j < J; ++j) frac[j] = fitJoint(j);
    placeJoints(frac, prevA);
    if (opt.reassign) reassignDropped();
    dropped.clear();
    if (opt.boneSearch) boneSearch(gray, frac);
    if (rematchInterval > 0 && frame % rematchInterval == 0) {
      rematch(gray);
      // Refit with the re-matched points (visibility may come back).
      std::vector<Mat2> prevA2 = prevA;
      for (int j = 0; j < J; ++j) {
        A[j] = prevA[j];
        b[j] = prevPos[j];
      }
      for (int j = 0; j < J; ++j) frac[j] = fitJoint(j);
      placeJoints(frac, prevA2);
    }
    if (opt.redetect && (opt.mode == TrackerMode::Best || opt.redetectInFast) && p0.size() > 0) {
      // Lost: few live points agree with frame 0. (Measured and dropped: also
      // requiring the points placed by the pose to agree less than 0.8 x as
      // often as on frame 1: flat colours agree anywhere, lamp seed 5 / plant
      // seed 9 fell from 0.42 / 0.72 to 0.14 / 0.46 <delta>avg.)
      int agree = agreeingPoints(gray, true);
      lastAgree = agree;
      bool lost = agree < opt.redetectBelow * double(p0.size());
      bool adopted = false;
      if (lost && frame >= redetectNext) {
        adopted = redetect(gray, agree);
        lastRedetected = adopted;
        // Failed attempts back off (1, 2, 4 .. redetectMaxWait frames): a
        // clip where the points are merely sparse (Fast's LK) does not pay
        // for a search every frame.
        const int maxWait = opt.redetectMaxWait > 0 ? opt.redetectMaxWait : (opt.mode == TrackerMode::Fast ? 16 : 1);
        redetectWait = adopted ? 1 : std::min(maxWait, 2 * redetectWait);
        redetectNext = frame + (adopted ? 1 : redetectWait);
      } else if (!lost) {
        redetectWait = 1;
      }
      if (adopted) {
        std::vector<Mat2> prevA3 = A;
        for (int j = 0; j < J; ++j) frac[j] = fitJoint(j);
        placeJoints(frac, prevA3);
        if (opt.boneSearch) boneSearch(gray, frac);
        rematch(gray);
        for (int j = 0; j < J; ++j) {
          A[j] = prevA3[j];
          b[j] = prevPos[j];
        }
        for (int j = 0; j < J; ++j) frac[j] = fitJoint(j);
        placeJoints(frac, prevA3);
      }
    }
    if (opt.visibilityByCover) decideVisibility(frac, gray);
    prevGray = gray;
    prevPyr.swap(curPyr);
    return result();
  }
};

SkeletonTracker::SkeletonTracker(const Skeleton& s, const cv::Mat& frame0Bgr, const cv::Mat& mask0,
                                 const TrackOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->opt = options;
  impl_->init(s, frame0Bgr, mask0);
  impl_->frameSize = frame0Bgr.size();
}

SkeletonTracker::~SkeletonTracker() = default;

TrackStep SkeletonTracker::first() const {
  TrackStep st;
  st.positions = impl_->skel.joints;
  st.visible.assign(impl_->J, true);
  st.livePoints = int(impl_->p0.size());
  return st;
}

TrackStep SkeletonTracker::step(const cv::Mat& frameBgr) {
  if (frameBgr.size() != impl_->frameSize)
    throw std::invalid_argument("SkeletonTracker: frame size differs from frame 0");
  return impl_->step(frameBgr);
}

int SkeletonTracker::frameIndex() const { return impl_->frame; }

Eigen::MatrixX2d SkeletonTracker::samplePoints() const {
  Eigen::MatrixX2d P(impl_->p0.size(), 2);
  for (size_t i = 0; i < impl_->p0.size(); ++i)
    P.row(i) << impl_->p0[i].x / impl_->scale, impl_->p0[i].y / impl_->scale;
  return P;
}

void smoothTracks(Tracks& t, double sigmaFrames) {
  const int F = t.frameCount(), J = t.jointCount();
  if (!(sigmaFrames > 0) || F < 3) return;
  const int R = int(std::ceil(2.5 * sigmaFrames));
  std::vector<double> g(R + 1);
  for (int d = 0; d <= R; ++d) g[d] = std::exp(-0.5 * d * d / (sigmaFrames * sigmaFrames));
  std::vector<Eigen::MatrixX2d> out = t.positions;
  for (int f = 1; f < F; ++f) {
    for (int j = 0; j < J; ++j) {
      // Centred window (no lag), truncated at the clip's ends symmetrically so
      // that a constant velocity is reproduced exactly.
      int r = std::min({R, f, F - 1 - f});
      Eigen::RowVector2d sum = Eigen::RowVector2d::Zero();
      double sw = 0;
      for (int d = -r; d <= r; ++d) {
        double w = g[std::abs(d)] * (t.visible[f + d][j] == t.visible[f][j] ? 1.0 : 0.25);
        sum += w * t.positions[f + d].row(j);
        sw += w;
      }
      out[f].row(j) = sum / sw;
    }
  }
  t.positions.swap(out);
}

Tracks trackFrames(const Skeleton& s, const std::vector<cv::Mat>& framesBgr, const cv::Mat& mask0, double fps,
                   const TrackOptions& options) {
  if (framesBgr.empty()) throw std::invalid_argument("trackFrames: no frames");
  Tracks t;
  t.width = framesBgr[0].cols;
  t.height = framesBgr[0].rows;
  t.fps = fps;
  t.joints = s.names;
  SkeletonTracker tracker(s, framesBgr[0], mask0, options);
  TrackStep st = tracker.first();
  t.positions.push_back(st.positions);
  t.visible.push_back(st.visible);
  for (size_t f = 1; f < framesBgr.size(); ++f) {
    st = tracker.step(framesBgr[f]);
    t.positions.push_back(st.positions);
    t.visible.push_back(st.visible);
  }
  smoothTracks(t, options.smoothSigma);
  return t;
}

}  // namespace sketchanim
