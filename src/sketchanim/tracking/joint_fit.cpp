#include "sketchanim/tracking/joint_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace sketchanim::tracking {

namespace {

constexpr double kCauchyScale = 1.0;  // work pixels
constexpr int kIrlsIterations = 6;
constexpr double kAffinePull = 0.05;
constexpr double kMinDeterminant = 0.2, kMaxDeterminant = 5.0;
/// A point farther than this from its home joint's fit (work pixels, plus
/// kOutlierSlope x its distance to the joint) moves with something else (an
/// occluder, another part) and is lost.
constexpr double kOutlierResidual = 3.0, kOutlierSlope = 0.1;
/// A bone's length changes by at most this fraction per frame ...
constexpr double kMaxBoneStretchPerFrame = 0.12;
/// ... and stays within [1 / kMaxBoneScale, kMaxBoneScale] x its frame-0 length.
constexpr double kMaxBoneScale = 1.6;

/// Joint j's fit to its live neighbourhood points (joints.A[j] the start);
/// returns the live fraction of its weight (0 with fewer than 3 live points,
/// the joint then left as it was).
double fitJoint(int j, const TrackSkeleton& sk, TrackPoints& pts, JointState& joints) {
  const Neighbourhood& n = pts.nbr[j];
  std::vector<int> ids;
  std::vector<double> w0;
  double liveW = 0;
  for (std::size_t k = 0; k < n.idx.size(); ++k) {
    const int i = n.idx[k];
    if (!pts.alive[i]) continue;
    ids.push_back(i);
    w0.push_back(n.w[k] * pts.quality[i]);
    liveW += n.w[k];
  }
  const double frac = n.total > 0 ? liveW / n.total : 0.0;
  if (ids.size() < 3) return 0.0;
  std::vector<Vec2> d(ids.size()), q(ids.size());
  for (std::size_t k = 0; k < ids.size(); ++k) {
    d[k] = Vec2(pts.p0[ids[k]].x, pts.p0[ids[k]].y) - sk.j0[j];
    q[k] = Vec2(pts.cur[ids[k]].x, pts.cur[ids[k]].y);
  }
  const AffineFit fit = fitAffineCauchy(d, q, w0, joints.A[j]);
  joints.A[j] = fit.A;
  joints.b[j] = fit.b;
  // Points moving with something else are lost (only in the fit of their home joint).
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const int i = ids[k];
    if (pts.homeJoint[i] != j) continue;
    const double res = (fit.A * d[k] + fit.b - q[k]).norm();
    if (res > kOutlierResidual + kOutlierSlope * d[k].norm()) pts.alive[i] = 0;
  }
  return frac;
}

/// The joints placed in tree order: a joint with a live fraction of at least
/// kMinLiveFraction at its fit, a hidden root with its placed children's mean
/// displacement, any other hidden joint carried with its parent (the parent
/// fit's rotation since `start`, the bone kept); then every bone's length
/// limited (kMaxBoneStretchPerFrame, kMaxBoneScale).
void placeJoints(const TrackSkeleton& sk, const std::vector<double>& frac, const JointState& start, JointState& js) {
  const int J = sk.J;
  const std::vector<int>& parent = sk.tree.parent;
  std::vector<bool> fitted(J);
  for (int j = 0; j < J; ++j) fitted[j] = frac[j] >= kMinLiveFraction;
  for (int j : sk.tree.order) {
    const int p = parent[j];
    Vec2 q;
    if (fitted[j]) {
      q = js.b[j];
    } else if (p < 0) {
      Vec2 s = Vec2::Zero();
      int n = 0;
      for (int k = 0; k < J; ++k)
        if (parent[k] == j && fitted[k]) s += js.b[k] - start.pos[k], ++n;
      q = start.pos[j] + (n > 0 ? Vec2(s / n) : Vec2::Zero());
    } else {
      const Mat2 rot = rotationPart(js.A[p] * start.A[p].inverse());
      q = js.pos[p] + rot * (start.pos[j] - start.pos[p]);
    }
    if (p >= 0) {
      const Vec2 v = q - js.pos[p];
      const double L = v.norm();
      const double Lprev = (start.pos[j] - start.pos[p]).norm();
      double lo = std::max(Lprev * (1 - kMaxBoneStretchPerFrame), sk.len0[j] / kMaxBoneScale);
      double hi = std::min(Lprev * (1 + kMaxBoneStretchPerFrame), sk.len0[j] * kMaxBoneScale);
      if (lo > hi) lo = hi = std::clamp(Lprev, sk.len0[j] / kMaxBoneScale, sk.len0[j] * kMaxBoneScale);
      const double Lc = std::clamp(L, lo, hi);
      if (L > 1e-9) q = js.pos[p] + v * (Lc / L);
      else q = js.pos[p] + (start.pos[j] - start.pos[p]);
    }
    js.pos[j] = q;
    // A carried joint's transform follows where it is carried.
    if (!fitted[j] && p >= 0) js.A[j] = rotationPart(js.A[p] * start.A[p].inverse()) * js.A[j];
    js.b[j] = q;
    js.vis[j] = frac[j] >= kMinLiveFraction;
  }
}

}  // namespace

AffineFit fitAffineCauchy(const std::vector<Vec2>& d, const std::vector<Vec2>& q, const std::vector<double>& w0,
                          const Mat2& A0) {
  Mat2 Ak = A0;
  Vec2 bk;
  // The start: the weighted mean displacement under A0.
  {
    Vec2 s = Vec2::Zero();
    double sw = 0;
    for (std::size_t k = 0; k < d.size(); ++k) {
      s += w0[k] * (q[k] - Ak * d[k]);
      sw += w0[k];
    }
    bk = s / sw;
  }
  for (int it = 0; it < kIrlsIterations; ++it) {
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
    Eigen::Matrix<double, 3, 2> R = Eigen::Matrix<double, 3, 2>::Zero();
    double sd2 = 0, sw = 0;
    for (std::size_t k = 0; k < d.size(); ++k) {
      const double res = (Ak * d[k] + bk - q[k]).norm();
      const double w = w0[k] * (it == 0 ? 1.0 : 1.0 / (1.0 + (res / kCauchyScale) * (res / kCauchyScale)));
      const Eigen::Vector3d h(d[k].x(), d[k].y(), 1.0);
      M += w * h * h.transpose();
      R += w * h * q[k].transpose();
      sd2 += w * d[k].squaredNorm();
      sw += w;
    }
    if (sw <= 0) break;
    const double lambda = kAffinePull * sd2 + 1e-6;
    M(0, 0) += lambda;
    M(1, 1) += lambda;
    R.row(0) += lambda * A0.col(0).transpose();
    R.row(1) += lambda * A0.col(1).transpose();
    const Eigen::Matrix<double, 3, 2> X = M.ldlt().solve(R);
    // q = A d + b with A = X.topRows(2)^T, b = X.row(2)^T.
    Ak = X.topRows(2).transpose();
    bk = X.row(2).transpose();
  }
  const double det = Ak.determinant();
  if (!std::isfinite(det) || det < kMinDeterminant || det > kMaxDeterminant || !bk.allFinite()) Ak = A0;
  return {Ak, bk};
}

std::vector<double> fitAndPlaceJoints(const TrackSkeleton& sk, TrackPoints& pts, const JointState& start,
                                      JointState& joints) {
  joints = start;
  std::vector<double> frac(sk.J, 0.0);
  for (int j = 0; j < sk.J; ++j) frac[j] = fitJoint(j, sk, pts, joints);
  placeJoints(sk, frac, start, joints);
  return frac;
}

}  // namespace sketchanim::tracking
