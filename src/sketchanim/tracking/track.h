// Stage 6: tracking the video skeleton through the video, with per-joint
// visibility. Classical and CPU-only: many points on the character around each
// bone are tracked with optical flow (forward-backward checked), re-matched
// against frame 0 (warped by each bone's rotation) to stop drift, and each
// joint is placed by a robust (Cauchy IRLS) local affine fit of the points
// around it ("track together"). Limbs that turn faster than the flow follows
// are found by an articulated search (each bone turned about its parent
// joint, scored by frame-0 appearance); fast whole-body motion by a coarse
// template match before the flow (Best).
// A joint whose neighbourhood points are lost (occluded) is carried with its
// parent by the skeleton until its points are re-acquired; a joint is hidden
// when the points seen at its position belong to other parts (or none are
// left). When tracking is lost (Best), the whole frame-0 character is
// searched for over the frame (with rotation) and tracking resumes there.
//
// A moving camera (pan, zoom, roll) is compensated: the tracker works in frame
// 0's camera, each frame warped back by the camera's similarity estimated
// from the background (see TrackOptions::cameraMotion).
//
// Coordinates are pixels of the video frame: origin at the top-left pixel
// corner, x to the right, y down; points are (x, y).
//
// Memory is flat in the number of frames: the tracker keeps frame 0 and the
// previous frame only. Deterministic: same frames, same options, same output.
#pragma once
#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sketchanim/vision/camera_motion.h"
#include "sketchanim/core/skeleton.h"
#include "sketchanim/core/tracks.h"

namespace sketchanim {

enum class TrackerMode {
  Fast,  ///< pyramidal Lucas-Kanade on the points; faster than real time
  Best,  ///< DIS dense flow + LK re-matching against frame 0 every frame; most accurate
};

/// "fast" / "best" (the CLI's --tracker). Throws InputError for anything else.
TrackerMode trackerModeFromString(const std::string& name);
const char* trackerModeName(TrackerMode mode);

struct TrackOptions {
  TrackerMode mode = TrackerMode::Best;
  /// Frames are processed at most this large (longest side, pixels); larger
  /// videos are downscaled for flow and the results scaled back. 0 = never.
  int workMaxSide = 640;
  /// Points sampled on the character in frame 0 (grid inside the mask, or
  /// inside a band around the bones when there is no mask). 0 = mode default
  /// (Best 2000, Fast 800).
  int maxPoints = 0;
  /// Half-width of the band around the bones used when no mask is given,
  /// pixels of the input frame; 0 = auto (0.3 x median bone length, >= 4 px).
  double bandRadius = 0;
  /// Radius of each joint's neighbourhood (points used to place it), pixels of
  /// the input frame; 0 = auto (0.45 x shortest incident bone, clamped to
  /// [6, 0.05 x frame diagonal]).
  double neighbourhoodRadius = 0;
  /// Points whose forward-backward flow error exceeds this (work pixels) are lost.
  double fbThreshold = 1.5;
  /// Re-match lost and live points against frame 0 every N frames (LK from
  /// frame 0, see warpedRematch, starting at the current estimate); 0 = mode
  /// default (Best 1, Fast 4).
  int rematchInterval = 0;
  /// A re-matched point is accepted when it lands within this many work pixels
  /// of its prediction and passes the forward-backward check back to frame 0.
  double rematchRadius = 3.0;
  /// Re-match against frame 0 warped per bone by the bone's current rotation
  /// and scale (so turned limbs still match); false: plain frame 0.
  bool warpedRematch = true;
  /// Best only (measured worse with Fast's LK): before the flow, find the
  /// whole character's shift from the previous frame by coarse masked
  /// template matching (motions too fast for the flow).
  bool coarseShift = true;
  /// ... used only when at least this long (input pixels); smaller motions
  /// are left to the flow.
  double coarseShiftMin = 12;
  /// ... and (coarseShiftVerify) dropped when the flow without it explains
  /// more than 1/coarseShiftVerifyRatio x as many points (forward-backward
  /// consistent, grey value within 8 levels of the previous frame's) and at
  /// least half the live points; DIS runs twice on those frames only. Flat
  /// colours make the coarse match tie anywhere: without this check a shift
  /// picked by the noise lost the whole character (biped seed 3: every point
  /// lost, compounding through the velocity prior).
  bool coarseShiftVerify = true;
  double coarseShiftVerifyRatio = 0.9;
  /// Articulated search (both modes): turn each limb bone about its parent
  /// joint over +-boneSearchRange degrees (steps of boneSearchStep), scored by
  /// the frame-0 grey values of its points (mean absolute difference,
  /// truncated at 40); adopt (with the subtree) when the cost falls below
  /// boneSearchGain x the flow pose's cost.
  bool boneSearch = true;
  double boneSearchRange = 45;
  double boneSearchStep = 3;
  double boneSearchGain = 0.8;
  /// ... and by at least this many grey levels (mean per point).
  double boneSearchMinGain = 3;
  /// Only bones whose child's subtree holds at most this fraction of the joints (limbs).
  double boneSearchMaxSubtree = 0.34;
  /// Only bones whose child joint lost points (live fraction below this) or
  /// whose flow pose looks wrong (mean grey difference above boneSearchMinCost).
  double boneSearchMaxFrac = 0.6;
  double boneSearchMinCost = 10;
  /// A joint is hidden when the weight of its live neighbourhood points falls
  /// below this fraction of its frame-0 weight.
  double minVisibleFraction = 0.15;
  /// A joint whose neighbourhood points all died stays visible when its
  /// frame-0 points, placed by the bones' current motion, keep their grey
  /// values: at least lostAgreeFraction of them within lostAgreeGrey levels
  /// (flat colours and motion blur kill points on a part still in view).
  bool lostAppearanceCheck = true;
  double lostAgreeGrey = 12;
  double lostAgreeFraction = 0.6;
  /// Visibility from what covers the joint now (see decideVisibility in
  /// track.cpp): the live points within visibilityRadius x the joint's
  /// neighbourhood radius of its position; hidden when the joint's own
  /// points weigh less than visibleOwnRatio x the others'. false: hidden
  /// only by minVisibleFraction.
  bool visibilityByCover = true;
  double visibilityRadius = 0.5;
  double visibleOwnRatio = 0.5;
  /// Which part a point shows, for visibility (see ownerByRegion in
  /// track.cpp): frame 0 is cut into regions at colour edges (Canny, high
  /// threshold regionEdge); a point in a region whose main bone (the bone
  /// with the most length inside it) is another, with more than
  /// 1/regionShortRatio x its own bone's length inside, and no second bone
  /// above regionShortRatio x, belongs to that main bone, unless the main
  /// bone is an ancestor or a sibling of its own (a torso keeps the short
  /// bones hanging off it): a limb drawn over its parent owns its pixels,
  /// not the short bone it overlaps. false: a point belongs to its nearest
  /// bone. Measured: seeds 1-10 OA 0.843 -> 0.848, 11-20 0.833 -> 0.836.
  bool visibilityByRegion = true;
  double regionEdge = 60;
  double regionShortRatio = 0.5;
  /// The sibling exemption above holds only for the longest bone hanging off
  /// the shared joint (the torso keeps the shoulders; a neck drawn over them
  /// does not). false: every sibling keeps them.
  bool regionSiblingLongestOnly = true;
  /// A point's bone at least regionWholeBoneRatio x the main bone's length
  /// inside the region, with half its own length or more inside, keeps the
  /// point: edges too weak to separate parts (a painted head and body in one
  /// region) do not hand a whole bone's points to the region's main bone.
  /// 0 turns it off.
  double regionWholeBoneRatio = 0.35;
  /// A point farther than regionMaxReach x the frame-0 skeleton's box
  /// diagonal from its region's main bone keeps its own bone (no part is
  /// that thick: the region merged several). 0 turns it off.
  double regionMaxReach = 0.2;
  /// Whole-skeleton re-detection (Best; Fast only with redetectInFast) when tracking is lost (fewer
  /// than redetectBelow x the sampled points live and agree with frame 0's
  /// grey values; failed attempts back off, 1, 2, 4 .. redetectMaxWait
  /// frames): frame 0's character matched over the whole frame at a
  /// coarse scale, turned over +-redetectRange degrees (steps of
  /// redetectStep), then every point re-matched by LK; adopted when it
  /// brings back at least redetectGain x as many agreeing points.
  bool redetect = true;
  /// Measured: Fast's sparse LK points look lost on ordinary clips (live
  /// agreeing fraction 0.1-0.4 between its re-matches), so the search runs
  /// often: 512x512 walk 21 ms/frame CPU instead of 11 even with the back-off.
  bool redetectInFast = false;
  double redetectBelow = 0.35;
  double redetectRange = 60;
  double redetectStep = 0;  ///< 0 = mode default (Best 7.5, Fast 15)
  double redetectGain = 1.5;
  /// 0 = mode default: Best 1 (tries every lost frame; measured: a back-off
  /// to 16 took lamp seed 5 / plant seed 9 from 0.42 / 0.72 to 0.08 / 0.46
  /// <delta>avg), Fast 16 (see redetectInFast; without the back-off 25 fps
  /// instead of 65 at 512x512).
  int redetectMaxWait = 0;
  /// A joint is placed by its own points' fit while their live weight is at
  /// least this fraction of its frame-0 weight; below, it is carried with its
  /// parent by the skeleton.
  double minFitFraction = 0.35;
  /// Points whose residual to their joint's robust fit exceeds this (work
  /// pixels, plus 10% of their distance to the joint) are dropped as moving
  /// with something else (an occluder, another part).
  double outlierResidual = 3.0;
  /// Points dropped by a fit are given to another bone within
  /// reassignDistance x its joints' neighbourhood radius in frame 0 when they
  /// move like it (residual within outlierResidual, and at most half the
  /// residual to their own bone): parts overlapping in frame 0. Off:
  /// measured neutral (synthetic seeds 1-10: 0.836/0.825/0.725 ->
  /// 0.835/0.825/0.723 <delta>avg/OA/AJ; crossed-leg biped 5 +0.07, biped 2
  /// and quadruped 6 -0.03).
  bool reassign = false;
  double reassignDistance = 1.0;
  /// A bone's length may change by at most this fraction per frame.
  double maxBoneStretchPerFrame = 0.12;
  /// A bone's length stays within [1/maxBoneScale, maxBoneScale] x its frame-0 length.
  double maxBoneScale = 1.6;
  /// Camera compensation (hand-held footage: pan, zoom, roll). The tracker
  /// works in frame 0's camera: every frame, the camera's similarity C_f
  /// (frame 0 -> frame f) is estimated from the background
  /// (camera_motion.h): frame 0's corners away from the character (farther
  /// than cameraMargin x the character's size from its points, now and in
  /// frame 0), tracked by LK from frame 0 into the frame warped back by the
  /// prediction from the last two frames (so frame 0 re-anchors the chain
  /// while enough of its background is in view: no drift); when too few of
  /// them are in view or agree, corners of the previous frame tracked into
  /// this one, chained. The frame is warped by C_f^-1, tracked as for a still
  /// camera, and the joints are mapped back by C_f. A still estimate (no
  /// image corner moved by camera.minMotion px) is the identity and costs no
  /// warp; a flat background (fewer than camera.minCorners corners in frame
  /// 0) turns it off, and so do corners spanning less than cameraSpread of
  /// the image's width or height (a textured object moving over a flat
  /// background is not a camera). false: the frames as they are.
  bool cameraMotion = true;
  double cameraMargin = 0.08;
  double cameraSpread = 0.3;
  /// The estimate's options (camera_motion.h), here 150 corners and LK
  /// 15 x 15 on 3 levels: the prediction leaves a residual of a few pixels
  /// (the previous frame's corners, tracked without a prediction, use at
  /// least 21 x 21 on 4 levels).
  CameraMotionOptions camera = [] {
    CameraMotionOptions o;
    o.maxCorners = 150;
    o.lkWindow = 15;
    o.lkLevels = 3;
    return o;
  }();
  /// Offline smoothing (frames, Gaussian sigma) applied by trackFrames; the
  /// streaming SkeletonTracker does not smooth (call smoothTracks after).
  double smoothSigma = 0;
};

/// One frame's result.
struct TrackStep {
  Eigen::MatrixX2d positions;  ///< #J by 2 joint positions (x, y), input-frame pixels
  std::vector<bool> visible;   ///< #J flags
  int livePoints = 0;          ///< tracked points currently alive (diagnostic)
  int agreeingPoints = 0;      ///< live points agreeing with frame 0's grey values (diagnostic; Best)
  bool redetected = false;     ///< the whole-skeleton re-detection was adopted this frame (diagnostic)
  /// The camera's similarity from frame 0 to this frame (input-frame pixels;
  /// the identity with TrackOptions::cameraMotion off or a still camera).
  Similarity2 camera = identitySimilarity();
  /// How this frame's camera was found: Still (identity or unchanged), Moved,
  /// Unreliable (kept from the previous frame). Diagnostic.
  CameraMotionStatus cameraStatus = CameraMotionStatus::Still;
};

/// Stateful tracker, fed frame by frame. Frame 0 is given to the constructor
/// and its result is the skeleton's joints exactly, all visible.
class SkeletonTracker {
 public:
  /// s: the video skeleton on frame 0 (valid: skeletonProblem(s) empty).
  /// frame0Bgr: CV_8UC3 BGR frame 0. mask0: optional CV_8UC1 (>127 inside),
  /// same size as the frame, may be empty. Throws std::invalid_argument for an
  /// empty frame, a mask of another size, or an invalid skeleton.
  SkeletonTracker(const Skeleton& s, const cv::Mat& frame0Bgr, const cv::Mat& mask0,
                  const TrackOptions& options = {});
  ~SkeletonTracker();
  SkeletonTracker(const SkeletonTracker&) = delete;
  SkeletonTracker& operator=(const SkeletonTracker&) = delete;

  /// The result for frame 0 (the skeleton's joints, all visible).
  TrackStep first() const;
  /// Tracks the next frame (CV_8UC3 BGR, the size of frame 0).
  TrackStep step(const cv::Mat& frameBgr);
  /// Index of the frame the last step() returned (0 before any step).
  int frameIndex() const;
  /// Frame-0 positions of the sampled points, #P by 2 (diagnostic).
  Eigen::MatrixX2d samplePoints() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Offline temporal smoother over finished tracks (no lag: a centred
/// Gaussian of sigmaFrames frames; frame 0 is kept exactly; neighbours whose
/// visibility differs weigh less). sigmaFrames <= 0 does nothing.
void smoothTracks(Tracks& tracks, double sigmaFrames);

/// Convenience: tracks a whole clip held in memory (frames[0] is frame 0),
/// then applies smoothTracks(options.smoothSigma).
/// Returns Tracks with width/height from the frames, the given fps and the
/// skeleton's joint names.
Tracks trackFrames(const Skeleton& s, const std::vector<cv::Mat>& framesBgr, const cv::Mat& mask0,
                   double fps, const TrackOptions& options = {});

}  // namespace sketchanim
