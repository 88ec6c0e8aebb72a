#include "sketchanim/tracking/forward_backward_lk.h"

#include <cmath>
#include <limits>
#include <opencv2/video/tracking.hpp>

namespace sketchanim::tracking {

void buildLkPyramid(const cv::Mat& gray, std::vector<cv::Mat>& pyramid, bool derivatives) {
  cv::buildOpticalFlowPyramid(gray, pyramid, cv::Size(kLkWindow, kLkWindow), kLkLevels, derivatives);
}

bool FbLkMatch::accepted(std::size_t i, float fbThreshold, float maxMove) const {
  const float moved = std::hypot(to[i].x - guess[i].x, to[i].y - guess[i].y);
  return !(fbError[i] > fbThreshold || moved > maxMove || lkError[i] > kMaxLkError);
}

FbLkMatch forwardBackwardLk(cv::InputArray prev, cv::InputArray next, const std::vector<cv::Point2f>& from,
                            std::vector<cv::Point2f> guess, int maxLevel) {
  FbLkMatch m;
  m.to = guess;
  m.guess = std::move(guess);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);
  const cv::Size win(kLkWindow, kLkWindow);
  std::vector<unsigned char> forward, backward;
  std::vector<float> backError;
  std::vector<cv::Point2f> back = from;
  cv::calcOpticalFlowPyrLK(prev, next, from, m.to, forward, m.lkError, win, maxLevel, crit,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  cv::calcOpticalFlowPyrLK(next, prev, m.to, back, backward, backError, win, maxLevel, crit,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  const cv::Size bounds = next.isMatVector() ? next.getMat(0).size() : next.size();
  m.fbError.assign(from.size(), std::numeric_limits<float>::infinity());
  for (std::size_t i = 0; i < from.size(); ++i) {
    const cv::Point2f& q = m.to[i];
    const bool inside = q.x >= 0 && q.y >= 0 && q.x < bounds.width && q.y < bounds.height;
    if (forward[i] && backward[i] && inside) m.fbError[i] = std::hypot(back[i].x - from[i].x, back[i].y - from[i].y);
  }
  return m;
}

}  // namespace sketchanim::tracking
