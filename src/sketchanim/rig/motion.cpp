#include "sketchanim/rig/motion.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace sketchanim {

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

void checkTree(const Skeleton& topology, const TreeOrder& order, Eigen::Index nj, const char* who) {
  const auto n = static_cast<size_t>(nj);
  if (topology.bones.rows() != nj - 1 || order.order.size() != n || order.parent.size() != n ||
      order.parentBone.size() != n || order.root < 0 || order.root >= nj)
    throw std::invalid_argument(std::string(who) + ": skeleton topology, BFS order and joints disagree in size");
}

/// The bone's (parent end, child end) joint indices under the BFS order.
std::pair<int, int> boneEnds(const Eigen::MatrixX2i& bones, int b, const TreeOrder* order) {
  const int a = bones(b, 0), c = bones(b, 1);
  if (order && order->parent[a] == c) return {c, a};
  return {a, c};
}

}  // namespace

Eigen::MatrixX2d matchPose(const Eigen::MatrixX2d& sketchJoints, const Eigen::MatrixX2d& videoJoints,
                           const Skeleton& topology, const TreeOrder& order) {
  const Eigen::Index nj = sketchJoints.rows();
  if (videoJoints.rows() != nj) throw std::invalid_argument("matchPose: sketch and video joint counts differ");
  checkTree(topology, order, nj, "matchPose");
  Eigen::MatrixX2d out = sketchJoints;
  for (int j : order.order) {
    const int p = order.parent[j];
    if (p < 0) continue;  // the root stays
    const Eigen::Vector2d es = (sketchJoints.row(j) - sketchJoints.row(p)).transpose();
    const Eigen::Vector2d ev = (videoJoints.row(j) - videoJoints.row(p)).transpose();
    const double lv = ev.norm();
    const Eigen::Vector2d dir = lv > 1e-9 ? Eigen::Vector2d(ev / lv) : es;  // degenerate: sketch direction
    const double scale = lv > 1e-9 ? es.norm() : 1.0;
    out.row(j) = out.row(p) + scale * dir.transpose();
  }
  return out;
}

MotionResult transferMotion(const Eigen::MatrixX2d& sketchRest, const std::vector<Eigen::MatrixX2d>& videoFrames,
                            const Skeleton& topology, const TreeOrder& order, const MotionOptions& options) {
  const Eigen::Index nj = sketchRest.rows();
  checkTree(topology, order, nj, "transferMotion");
  for (size_t t = 0; t < videoFrames.size(); ++t)
    if (videoFrames[t].rows() != nj)
      throw std::invalid_argument("transferMotion: video frame " + std::to_string(t) + " has " +
                                  std::to_string(videoFrames[t].rows()) + " joints, expected " + std::to_string(nj));
  MotionResult result;
  if (videoFrames.empty()) return result;

  if (options.rootScale) {
    result.rootScale = *options.rootScale;
  } else {
    double sketchSize = 0, videoSize = 0;
    for (int j = 0; j < nj; ++j) {
      const int p = order.parent[j];
      if (p < 0) continue;
      sketchSize += (sketchRest.row(j) - sketchRest.row(p)).norm();
      videoSize += (videoFrames[0].row(j) - videoFrames[0].row(p)).norm();
    }
    result.rootScale = videoSize > 1e-9 ? sketchSize / videoSize : 1.0;
  }

  // Per non-root joint j: the state of the bone from its parent to j.
  struct BoneState {
    Eigen::Vector2d dir{1, 0};   // current sketch direction (unit)
    double len = 0;              // current sketch length
    double restLen = 0;          // sketch rest length
    bool haveRef = false;        // a valid video frame has been seen
    double offCos = 1, offSin = 0;  // rotation from the reference video direction to the sketch direction
    double refVideoLen = 1, refSketchLen = 0;
  };
  std::vector<BoneState> state(static_cast<size_t>(nj));
  for (int j = 0; j < nj; ++j) {
    const int p = order.parent[j];
    if (p < 0) continue;
    const Eigen::Vector2d e = (sketchRest.row(j) - sketchRest.row(p)).transpose();
    BoneState& s = state[j];
    s.restLen = s.len = e.norm();
    if (s.len > 0) s.dir = e / s.len;
  }

  const int root = order.root;
  const Eigen::RowVector2d rootRest = sketchRest.row(root);
  const Eigen::RowVector2d videoRoot0 = videoFrames[0].row(root);
  result.frames.reserve(videoFrames.size());
  for (const Eigen::MatrixX2d& video : videoFrames) {
    Eigen::MatrixX2d pose(nj, 2);
    pose.row(root) = rootRest + result.rootScale * (video.row(root) - videoRoot0);
    for (int j : order.order) {
      const int p = order.parent[j];
      if (p < 0) continue;
      BoneState& s = state[j];
      const Eigen::Vector2d ev = (video.row(j) - video.row(p)).transpose();
      const double lv = ev.norm();
      if (!(lv >= options.degenerateLength)) {
        ++result.degenerateEdges;  // hold direction and length
      } else {
        const Eigen::Vector2d uv = ev / lv;
        if (!s.haveRef) {
          // First valid frame: the offset from the video direction to the
          // sketch direction (zero after pose matching) is kept from now on;
          // this is the sum of all later signed per-step angles in closed form.
          s.haveRef = true;
          s.offCos = uv.dot(s.dir);
          s.offSin = cross2(uv, s.dir);
          const double n = std::hypot(s.offCos, s.offSin);
          s.offCos /= n;
          s.offSin /= n;
          s.refVideoLen = lv;
          s.refSketchLen = s.len;
        }
        s.dir = Eigen::Vector2d(s.offCos * uv.x() - s.offSin * uv.y(), s.offSin * uv.x() + s.offCos * uv.y());
        if (options.scaleBones) {
          double len = s.refSketchLen * lv / s.refVideoLen;
          const double lo = options.minBoneScale * s.restLen, hi = options.maxBoneScale * s.restLen;
          if (len < lo || len > hi) {
            ++result.clampedEdges;
            len = std::clamp(len, lo, hi);
          }
          s.len = len;
        }
      }
      pose.row(j) = pose.row(p) + s.len * s.dir.transpose();
    }
    result.frames.push_back(std::move(pose));
  }
  return result;
}

namespace {

std::vector<Eigen::Matrix<double, 2, 3>> boneTransformsImpl(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& posed,
                                                            const Eigen::MatrixX2i& bones, const TreeOrder* order,
                                                            BoneScaleMode mode) {
  if (rest.rows() != posed.rows()) throw std::invalid_argument("boneTransforms: rest and posed joint counts differ");
  if (bones.size() > 0 && (bones.minCoeff() < 0 || bones.maxCoeff() >= rest.rows()))
    throw std::invalid_argument("boneTransforms: bone index out of range");
  if (order && order->parent.size() != static_cast<size_t>(rest.rows()))
    throw std::invalid_argument("boneTransforms: BFS order and joints disagree in size");
  std::vector<Eigen::Matrix<double, 2, 3>> out(static_cast<size_t>(bones.rows()));
  for (int b = 0; b < bones.rows(); ++b) {
    const auto [a, c] = boneEnds(bones, b, order);
    const Eigen::Vector2d ar = rest.row(a).transpose(), ap = posed.row(a).transpose();
    const Eigen::Vector2d dr = rest.row(c).transpose() - ar, dp = posed.row(c).transpose() - ap;
    const double lr = dr.norm(), lp = dp.norm();
    Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
    if (lr > 1e-12) {
      const Eigen::Vector2d ur = dr / lr;
      Eigen::Matrix2d R = Eigen::Matrix2d::Identity();
      if (lp > 1e-12) {
        const Eigen::Vector2d up = dp / lp;
        const double co = ur.dot(up), si = cross2(ur, up);
        R << co, -si, si, co;
      }
      const double s = lp / lr;
      switch (mode) {
        case BoneScaleMode::Uniform: A = s * R; break;
        case BoneScaleMode::AlongBone:
          A = R * (Eigen::Matrix2d::Identity() + (s - 1.0) * ur * ur.transpose());
          break;
        case BoneScaleMode::None: A = R; break;
      }
    }
    out[b].leftCols<2>() = A;
    out[b].col(2) = ap - A * ar;
  }
  return out;
}

}  // namespace

std::vector<Eigen::Matrix<double, 2, 3>> boneTransforms(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& posed,
                                                        const Eigen::MatrixX2i& bones, const TreeOrder& order,
                                                        BoneScaleMode mode) {
  return boneTransformsImpl(rest, posed, bones, &order, mode);
}

std::vector<Eigen::Matrix<double, 2, 3>> boneTransforms(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& posed,
                                                        const Eigen::MatrixX2i& bones, BoneScaleMode mode) {
  return boneTransformsImpl(rest, posed, bones, nullptr, mode);
}

}  // namespace sketchanim
