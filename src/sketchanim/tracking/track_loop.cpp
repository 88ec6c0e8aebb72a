#include "sketchanim/tracking/track_loop.h"

#include <stdexcept>

namespace sketchanim {

Tracks trackVideo(const Skeleton& s, const cv::Mat& frame0Bgr, const cv::Mat& mask0, double fps,
                  const NextFrame& nextFrame, const TrackOptions& options, const OnTrackStep& onStep) {
  SkeletonTracker tracker(s, frame0Bgr, mask0, options);
  Tracks t;
  t.width = frame0Bgr.cols;
  t.height = frame0Bgr.rows;
  t.fps = fps;
  t.joints = s.names;
  const TrackStep first = tracker.first();
  t.positions.push_back(first.positions);
  t.visible.push_back(first.visible);
  cv::Mat frame;
  while (nextFrame(frame)) {
    const TrackStep st = tracker.step(frame);
    t.positions.push_back(st.positions);
    t.visible.push_back(st.visible);
    if (onStep) onStep(tracker.frameIndex(), st);
  }
  return t;
}

Tracks trackFrames(const Skeleton& s, const std::vector<cv::Mat>& framesBgr, const cv::Mat& mask0, double fps,
                   const TrackOptions& options, const OnTrackStep& onStep) {
  if (framesBgr.empty()) throw std::invalid_argument("trackFrames: no frames");
  std::size_t next = 1;
  auto nextFrame = [&](cv::Mat& frame) {
    if (next >= framesBgr.size()) return false;
    frame = framesBgr[next++];
    return true;
  };
  return trackVideo(s, framesBgr[0], mask0, fps, nextFrame, options, onStep);
}

}  // namespace sketchanim
