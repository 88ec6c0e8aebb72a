// Placing the joints from their points ("track together"): each joint's
// live neighbourhood points give it a local affine motion, fitted robustly
// (Cauchy-weighted iteratively reweighted least squares: Holland & Welsch
// 1977, "Robust regression using iteratively reweighted least-squares");
// points the fit cannot explain move with something else and are lost. A
// joint with too few live points is carried with its parent by the skeleton;
// bone lengths change only slowly.
//
// Coordinates: work pixels, x right, y down.
#pragma once
#include <vector>

#include "sketchanim/tracking/point_set.h"
#include "sketchanim/tracking/track_state.h"

namespace sketchanim::tracking {

/// q = A d + b.
struct AffineFit {
  Mat2 A = Mat2::Identity();
  Vec2 b = Vec2::Zero();
};

/// The affine q_k ~ A d_k + b of the pairs (d_k, q_k) with prior weights
/// w_k > 0 (#d == #q == #w >= 1), by Cauchy-weighted IRLS (scale 1 px, 6
/// iterations; the first unweighted), its linear part pulled towards A0 by
/// 0.05 x the weighted spread of d (a few points do not shear a joint). A
/// degenerate linear part (determinant outside [0.2, 5], or not finite)
/// gives A0 with the fitted translation.
AffineFit fitAffineCauchy(const std::vector<Vec2>& d, const std::vector<Vec2>& q, const std::vector<double>& w,
                          const Mat2& A0);

/// Below this fraction of its frame-0 weight alive, a joint's own points no
/// longer place it and it is hidden (unless the visibility says otherwise).
inline constexpr double kMinLiveFraction = 0.15;

/// Every joint fitted to its live points and placed, starting from `start`
/// (the pose the fits are pulled towards and hidden joints are carried
/// from; start.b == start.pos). Points their home joint's fit cannot
/// explain are lost. Returns per joint the live fraction of its
/// neighbourhood's weight.
std::vector<double> fitAndPlaceJoints(const TrackSkeleton& sk, TrackPoints& pts, const JointState& start,
                                      JointState& joints);

}  // namespace sketchanim::tracking
