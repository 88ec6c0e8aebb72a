// Stage 6: skeleton tracking (see track.h for the method in brief). One
// frame, in order (each part in its own file):
//  1. the frame in frame 0's camera (camera_compensation.h);
//  2. the live points moved by the flow (point_flow.h: Lucas-Kanade or DIS,
//     forward-backward checked);
//  3. the joints fitted to their points and placed (joint_fit.h);
//  4. limbs turning faster than the flow searched for (bone_search.h);
//  5. every rematchInterval frames, all points re-matched against frame 0
//     (rematch.h) and the joints placed again;
//  6. when few live points agree with frame 0, the whole character searched
//     for over the frame (redetect.h) and, if found, placed there;
//  7. each joint's visibility from what covers it (visibility.h).
#include "sketchanim/tracking/track.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <stdexcept>

#include "sketchanim/tracking/bone_search.h"
#include "sketchanim/tracking/camera_compensation.h"
#include "sketchanim/tracking/forward_backward_lk.h"
#include "sketchanim/tracking/joint_fit.h"
#include "sketchanim/tracking/point_flow.h"
#include "sketchanim/tracking/point_set.h"
#include "sketchanim/tracking/redetect.h"
#include "sketchanim/tracking/rematch.h"
#include "sketchanim/tracking/track_state.h"
#include "sketchanim/tracking/visibility.h"

namespace sketchanim {

using namespace tracking;

namespace {

/// Tracking is lost when fewer than this fraction of the points are live and
/// agree with frame 0's grey values.
constexpr double kLostBelow = 0.35;
/// A re-detection is adopted when it brings back at least this many times as
/// many agreeing points as the tracked state has, and this fraction of all.
constexpr double kRedetectGain = 1.5, kRedetectMinFraction = 0.2;
/// Quality of a point placed anew (re-detection), in (0, 1].
constexpr float kPlacedQuality = 0.5f;

}  // namespace

struct SkeletonTracker::Impl {
  TrackOptions opt;
  double scale = 1;  // work = input * scale
  cv::Size workSize, frameSize;
  int frame = 0;
  cv::Mat gray0;
  std::vector<cv::Mat> pyr0;  // frame 0's LK pyramid
  TrackSkeleton sk;
  TrackPoints pts;
  JointState joints;
  CameraCompensation camera;
  std::optional<PointFlow> flow;
  RedetectBackoff backoff;
  int lastAgree = 0;            // agreeing live points at the last step (diagnostic)
  bool lastRedetected = false;  // re-detection adopted at the last step (diagnostic)

  Impl(const Skeleton& s, const cv::Mat& frame0, const cv::Mat& mask0, const TrackOptions& options);
  cv::Mat toWorkGray(const cv::Mat& bgr) const;
  cv::Mat toWork(const cv::Mat& image, int interpolation) const;
  TrackStep step(const cv::Mat& bgr);
  bool redetectIfLost(const cv::Mat& gray);
  bool adoptRedetection(const cv::Mat& gray, int agreeingNow);
  TrackStep result() const;
};

SkeletonTracker::Impl::Impl(const Skeleton& s, const cv::Mat& frame0, const cv::Mat& mask0, const TrackOptions& options)
    : opt(options), frameSize(frame0.size()), backoff(options.redetect.maxWait) {
  opt.check();
  if (std::string problem = skeletonProblem(s); !problem.empty()) throw std::invalid_argument("SkeletonTracker: " + problem);
  if (frame0.empty()) throw std::invalid_argument("SkeletonTracker: empty frame 0");
  if (!mask0.empty() && (mask0.size() != frame0.size() || mask0.type() != CV_8UC1))
    throw std::invalid_argument("SkeletonTracker: mask must be CV_8UC1 of the frame's size");
  const int side = std::max(frame0.cols, frame0.rows);
  scale = (opt.workMaxSide > 0 && side > opt.workMaxSide) ? double(opt.workMaxSide) / side : 1.0;
  workSize = scale == 1.0 ? frame0.size()
                          : cv::Size(std::max(8, int(std::lround(frame0.cols * scale))),
                                     std::max(8, int(std::lround(frame0.rows * scale))));
  gray0 = toWorkGray(frame0);
  buildLkPyramid(gray0, pyr0);
  const cv::Mat mask = mask0.empty() ? cv::Mat() : toWork(mask0, cv::INTER_NEAREST);
  sk = makeTrackSkeleton(s, scale);
  joints = jointsAtFrameZero(sk);
  pts = tracking::samplePoints(sk, gray0, mask, opt.points, scale);
  if (opt.visibility.byRegion) assignPointsToRegions(toWork(frame0, cv::INTER_AREA), mask, sk, opt.visibility, pts);
  if (opt.camera.enabled && pts.size() > 0)
    camera = CameraCompensation(gray0, pyr0, mask, CharacterPose{sk, pts, joints}, opt.camera.estimate);
  flow.emplace(opt, scale, WorkFrame{gray0, pyr0});
}

cv::Mat SkeletonTracker::Impl::toWork(const cv::Mat& image, int interpolation) const {
  if (scale == 1.0) return image;
  cv::Mat out;
  cv::resize(image, out, workSize, 0, 0, interpolation);
  return out;
}

cv::Mat SkeletonTracker::Impl::toWorkGray(const cv::Mat& bgr) const {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("SkeletonTracker: frame must be a non-empty CV_8UC3 image");
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  return toWork(g, cv::INTER_AREA);
}

TrackStep SkeletonTracker::Impl::step(const cv::Mat& bgr) {
  const cv::Mat raw = toWorkGray(bgr);
  if (raw.size() != workSize) throw std::invalid_argument("SkeletonTracker: frame size changed");
  WorkFrame f = camera.compensate(raw, CharacterPose{sk, pts, joints});
  if (opt.mode == TrackerMode::Fast && f.pyramid.empty()) buildLkPyramid(f.gray, f.pyramid);
  ++frame;
  const float fbThreshold = float(opt.flow.fbThreshold);
  flow->move(f, pts, joints);
  const JointState start = joints;
  std::vector<double> frac = fitAndPlaceJoints(sk, pts, start, joints);
  if (opt.search.boneSearch) searchBones(f.gray, sk, frac, pts, joints);
  if (frame % opt.flow.rematchInterval == 0) {
    rematchPoints(gray0, f.gray, sk, joints, fbThreshold, pts);
    frac = fitAndPlaceJoints(sk, pts, start, joints);  // re-matched points may bring joints back
  }
  if (redetectIfLost(f.gray)) {
    const JointState placed = joints;
    frac = fitAndPlaceJoints(sk, pts, placed, joints);
    if (opt.search.boneSearch) searchBones(f.gray, sk, frac, pts, joints);
    rematchPoints(gray0, f.gray, sk, joints, fbThreshold, pts);
    frac = fitAndPlaceJoints(sk, pts, placed, joints);
  }
  if (opt.visibility.byCover) decideVisibility(f.gray, sk, pts, frac, opt.visibility, joints);
  flow->setPrevious(std::move(f));
  return result();
}

/// Re-detection when tracking is lost (few live points agree with frame 0),
/// backing off after failed searches; true when one was adopted.
bool SkeletonTracker::Impl::redetectIfLost(const cv::Mat& gray) {
  lastAgree = 0;
  lastRedetected = false;
  if (!opt.redetect.enabled || pts.size() == 0) return false;
  // (Measured and dropped: also requiring the points placed by the pose to
  // agree less often than on frame 1: flat colours agree anywhere.)
  const int agree = agreeingPoints(pts, gray);
  lastAgree = agree;
  const bool lost = agree < kLostBelow * double(pts.size());
  if (!lost) {
    backoff.found();
    return false;
  }
  if (!backoff.due(frame)) return false;
  lastRedetected = adoptRedetection(gray, agree);
  backoff.searched(frame, lastRedetected);
  return lastRedetected;
}

/// The character searched for over the frame; adopted (points and joints
/// placed there) when it brings back clearly more agreeing points.
bool SkeletonTracker::Impl::adoptRedetection(const cv::Mat& gray, int agreeingNow) {
  const std::optional<Redetection> r = findCharacter(gray0, gray, pts, opt.redetect.stepDegrees, float(opt.flow.fbThreshold));
  if (!r || r->matches < kRedetectGain * agreeingNow || r->matches < kRedetectMinFraction * double(pts.size()))
    return false;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pts.alive[i] = r->matched[i];
    pts.cur[i] = r->at[i];
    pts.quality[i] = kPlacedQuality;
  }
  for (int j = 0; j < sk.J; ++j) {
    joints.pos[j] = r->R * sk.j0[j] + r->t;
    joints.A[j] = r->R;
    joints.b[j] = joints.pos[j];
  }
  flow->forgetShift();
  return true;
}

TrackStep SkeletonTracker::Impl::result() const {
  TrackStep st;
  st.positions.resize(sk.J, 2);
  st.visible = joints.vis;
  for (int j = 0; j < sk.J; ++j) {
    // Tracks stay inside the frame; a joint pushed out of it is hidden.
    const Vec2 q = applySimilarity(camera.camera(), joints.pos[j]) / scale;
    const Vec2 c(std::clamp(q.x(), 0.0, double(frameSize.width)), std::clamp(q.y(), 0.0, double(frameSize.height)));
    if (c != q) st.visible[j] = false;
    st.positions.row(j) = c.transpose();
  }
  st.livePoints = int(std::count(pts.alive.begin(), pts.alive.end(), 1));
  st.agreeingPoints = lastAgree;
  st.redetected = lastRedetected;
  st.camera = camera.camera();
  st.camera.col(2) /= scale;
  st.cameraStatus = camera.status();
  return st;
}

SkeletonTracker::SkeletonTracker(const Skeleton& s, const cv::Mat& frame0Bgr, const cv::Mat& mask0,
                                 const TrackOptions& options)
    : impl_(std::make_unique<Impl>(s, frame0Bgr, mask0, options)) {}

SkeletonTracker::~SkeletonTracker() = default;

TrackStep SkeletonTracker::first() const {
  TrackStep st;
  st.positions = impl_->sk.skel.joints;
  st.visible.assign(impl_->sk.J, true);
  st.livePoints = int(impl_->pts.size());
  return st;
}

TrackStep SkeletonTracker::step(const cv::Mat& frameBgr) {
  if (frameBgr.size() != impl_->frameSize)
    throw std::invalid_argument("SkeletonTracker: frame size differs from frame 0");
  return impl_->step(frameBgr);
}

int SkeletonTracker::frameIndex() const { return impl_->frame; }

Eigen::MatrixX2d SkeletonTracker::samplePoints() const {
  Eigen::MatrixX2d P(impl_->pts.size(), 2);
  for (std::size_t i = 0; i < impl_->pts.size(); ++i)
    P.row(i) << impl_->pts.p0[i].x / impl_->scale, impl_->pts.p0[i].y / impl_->scale;
  return P;
}

}  // namespace sketchanim
