// Skeleton mapping video -> sketch. See mapping.h.
#include "sketchanim/mapping.h"

#include <cmath>
#include <cstdio>

#include "sketchanim/motion.h"

namespace sketchanim {

namespace {

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

}  // namespace

MappingResult mapSkeletonToSketch(const Skeleton& video, const Eigen::MatrixX2d& bv, const Eigen::MatrixX2d& bs,
                                  const MappingOptions& o) {
  MappingResult res;
  auto fail = [&](const std::string& msg) {
    res.status = MappingStatus::Failed;
    res.message = msg;
    return res;
  };
  if (const std::string p = skeletonProblem(video); !p.empty()) return fail("video skeleton: " + p);

  res.match = matchShapes(bv, bs, o.match);
  if (res.match.status != ShapeMatchStatus::Ok) return fail("shape matching: " + res.match.message);

  const int J = video.jointCount();
  const auto name = [&](int j) {
    return j < static_cast<int>(video.names.size()) ? video.names[j] : "j" + std::to_string(j);
  };
  // Eq. 1 with the joints moved inside B_v first.
  res.videoJoints = video.joints;
  MoveInsideOptions vin;
  vin.depth = o.videoInsideDepth;
  for (int j = 0; j < J; ++j) {
    const MovedPoint mp = moveInside(bv, video.joints.row(j).transpose(), vin);
    if (mp.moved) {
      res.warnings.push_back("video joint " + std::to_string(j) + " (" + name(j) + ") lies outside the video boundary; moved " +
                             fmt(mp.distance) + " px inside");
      res.videoJoints.row(j) = mp.point.transpose();
    }
  }
  res.weights = meanValueWeights(bv, res.videoJoints);
  Eigen::MatrixX2d joints = res.weights * res.match.matched;

  // Keep the mapped joints inside the sketch silhouette.
  const double diag = (bs.colwise().maxCoeff() - bs.colwise().minCoeff()).norm();
  MoveInsideOptions sin;
  sin.depth = o.sketchInsideDepth;
  sin.toRidge = o.sketchToRidge;
  sin.maxDepth = o.sketchRidgeMaxFraction * diag;
  for (int j = 0; j < J; ++j) {
    const MovedPoint mp = moveInside(bs, joints.row(j).transpose(), sin);
    if (mp.moved) {
      res.warnings.push_back("mapped joint " + std::to_string(j) + " (" + name(j) + ") fell outside the sketch boundary; moved " +
                             fmt(mp.distance) + " px inside");
      joints.row(j) = mp.point.transpose();
    }
  }
  res.mapped.names = video.names;
  res.mapped.joints = joints;
  res.mapped.bones = video.bones;
  res.mapped.depth = video.depth;

  res.root = chooseRoot(video);
  res.poseMatched = res.mapped;
  if (o.poseMatch) {
    const TreeOrder order = bfsOrder(video, res.root);
    res.poseMatched.joints = matchPose(res.mapped.joints, video.joints, video, order);
  }
  res.status = res.warnings.empty() ? MappingStatus::Ok : MappingStatus::Warnings;
  res.message = res.warnings.empty() ? "ok" : std::to_string(res.warnings.size()) + " warning(s)";
  return res;
}

}  // namespace sketchanim
