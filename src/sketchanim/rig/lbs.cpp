#include "sketchanim/rig/lbs.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace sketchanim {

LbsDeformer::LbsDeformer(const Eigen::MatrixX2d& restV, const Eigen::MatrixXd& W, const LbsOptions& options)
    : rest_(restV), boneCount_(static_cast<int>(W.cols())) {
  if (W.rows() != restV.rows())
    throw std::invalid_argument("LbsDeformer: weights have " + std::to_string(W.rows()) + " rows, expected #V = " +
                                std::to_string(restV.rows()));
  if (!W.allFinite()) throw std::invalid_argument("LbsDeformer: weights are not all finite");
  const Eigen::Index nv = W.rows(), nb = W.cols();
  start_.reserve(static_cast<size_t>(nv) + 1);
  start_.push_back(0);
  for (Eigen::Index v = 0; v < nv; ++v) {
    const size_t first = bone_.size();
    double sum = 0;
    for (Eigen::Index b = 0; b < nb; ++b) {
      const double w = W(v, b);
      if (w > options.weightEpsilon && w > 0) {
        bone_.push_back(static_cast<int>(b));
        weight_.push_back(w);
        sum += w;
      }
    }
    if (bone_.size() == first && nb > 0) {
      Eigen::Index best;
      W.row(v).maxCoeff(&best);
      bone_.push_back(static_cast<int>(best));
      weight_.push_back(1.0);
      sum = 1.0;
    }
    for (size_t k = first; k < bone_.size(); ++k) weight_[k] /= sum;
    start_.push_back(static_cast<int>(bone_.size()));
  }
}

void LbsDeformer::deform(const std::vector<Eigen::Matrix<double, 2, 3>>& T, Eigen::MatrixX2d& outV) const {
  if (static_cast<int>(T.size()) != boneCount_)
    throw std::invalid_argument("LbsDeformer::deform: " + std::to_string(T.size()) + " transforms, expected #B = " +
                                std::to_string(boneCount_));
  const Eigen::Index nv = rest_.rows();
  outV.resize(nv, 2);
  const Eigen::Matrix<double, 2, 3>* t = T.data();
  for (Eigen::Index v = 0; v < nv; ++v) {
    // Blend the 2x3 matrices, then apply once: 6 multiply-adds per weight.
    double m00 = 0, m01 = 0, m02 = 0, m10 = 0, m11 = 0, m12 = 0;
    for (int k = start_[v]; k < start_[v + 1]; ++k) {
      const Eigen::Matrix<double, 2, 3>& M = t[bone_[k]];
      const double w = weight_[k];
      m00 += w * M(0, 0);
      m01 += w * M(0, 1);
      m02 += w * M(0, 2);
      m10 += w * M(1, 0);
      m11 += w * M(1, 1);
      m12 += w * M(1, 2);
    }
    const double x = rest_(v, 0), y = rest_(v, 1);
    outV(v, 0) = m00 * x + m01 * y + m02;
    outV(v, 1) = m10 * x + m11 * y + m12;
  }
}

Eigen::VectorXd LbsDeformer::blend(const Eigen::VectorXd& perBone) const {
  if (perBone.size() != boneCount_)
    throw std::invalid_argument("LbsDeformer::blend: " + std::to_string(perBone.size()) + " values, expected #B = " +
                                std::to_string(boneCount_));
  const Eigen::Index nv = rest_.rows();
  Eigen::VectorXd out(nv);
  for (Eigen::Index v = 0; v < nv; ++v) {
    double s = 0;
    for (int k = start_[v]; k < start_[v + 1]; ++k) s += weight_[k] * perBone(bone_[k]);
    out(v) = s;
  }
  return out;
}

}  // namespace sketchanim
