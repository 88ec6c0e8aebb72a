// Linear blend skinning (stage 13): deformed vertex = sum over bones of
// w_vb * T_b * [v; 1], with per-bone 2x3 affine transforms T_b
// (boneTransforms in motion.h). Pixels, (x, y), y down.
// Precompute once per mesh (LbsDeformer), deform every frame.
#pragma once
#include <Eigen/Core>
#include <vector>

namespace sketchanim {

struct LbsOptions {
  /// Weights at or below this are dropped and each vertex's remaining weights
  /// are renormalised to sum to 1. BBW weights are dense but tiny far from
  /// their bone. A vertex moves by at most (sum of its dropped weights) x
  /// (largest distance between its positions under two bone transforms), so
  /// 1e-4 with 15 bones and 300 px of spread is under 0.5 px at worst and
  /// usually far less. 0 keeps every nonzero weight.
  double weightEpsilon = 1e-4;
};

class LbsDeformer {
 public:
  /// restV #V by 2 rest positions; W #V by #B weights (rows sum to 1, one
  /// column per bone in skeleton bone order). A vertex whose weights are all
  /// <= weightEpsilon keeps its largest weight alone. Throws
  /// std::invalid_argument when the row counts differ or a weight is not finite.
  LbsDeformer(const Eigen::MatrixX2d& restV, const Eigen::MatrixXd& W, const LbsOptions& options = {});

  /// T: #B transforms (x_posed = T_b * [x_rest; 1]); outV is resized to
  /// #V by 2. Throws std::invalid_argument when T.size() != #B.
  void deform(const std::vector<Eigen::Matrix<double, 2, 3>>& T, Eigen::MatrixX2d& outV) const;

  /// Blends one value per bone with the kept (renormalised) weights, #V values
  /// (e.g. vertex depth from bone depth).
  Eigen::VectorXd blend(const Eigen::VectorXd& perBone) const;

  int vertexCount() const { return static_cast<int>(rest_.rows()); }
  int boneCount() const { return boneCount_; }
  /// Kept (vertex, bone) weights in total; on average nonZeros()/#V per vertex.
  int nonZeros() const { return static_cast<int>(bone_.size()); }

 private:
  Eigen::MatrixX2d rest_;
  int boneCount_ = 0;
  std::vector<int> start_;      // #V+1 offsets into bone_/weight_
  std::vector<int> bone_;       // kept bone indices
  std::vector<double> weight_;  // kept, renormalised weights
};

}  // namespace sketchanim
