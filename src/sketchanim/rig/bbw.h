// Stage 12: Bounded Biharmonic Weights (Jacobson, Baran, Popovic, Sorkine 2011)
// for a 2D triangle mesh and a skeleton whose bones are the handles.
//
// Setup (the same as libigl's igl::bbw as used in ../shared/data/bbw/README.md):
// the handle vertices of a bone are the mesh vertices on its segment
// (projection parameter in [0,1], squared distance <= handleDistance2); a vertex
// on k bones gets 1/k for each of them and 0 for the other bones; each bone's
// weight minimises 0.5 w'Qw with the discrete biharmonic Q = L M^-1 L (L the
// cotangent Laplacian, M the mixed Voronoi mass matrix) subject to the handle
// values and 0 <= w <= 1; there is no partition-of-unity constraint in the
// solve; rows are normalised to sum to 1 afterwards.
//
// The QP is solved with a primal-dual active-set method on the bound
// constraints (as igl::active_set): each iteration fixes the active vertices
// at their bound, solves the reduced system with a sparse LDLT
// (Eigen::SimplicialLDLT) in the fill-reducing (AMD) order computed once in
// precompute(), then adds every free vertex outside [0,1] to the active set
// and releases every active vertex whose multiplier has the wrong sign; it
// stops when the active set no longer changes (an exact KKT point up to
// `tolerance`). After 60 iterations only the worst multiplier is released per
// iteration (guards against cycling). Every bone starts from the unconstrained
// solution, which one shared factorisation gives for all bones at once, so
// the first (largest) reduced system is never factorised per bone. Bones are
// independent and are solved on `threads` threads; the result is bitwise the
// same for any thread count.
//
// Coordinates are pixels (x right, y down) or any consistent 2D units; the
// weights do not depend on scale. Triangles must have positive signed area.
#pragma once
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <string>
#include <vector>

namespace sketchanim {

struct BbwOptions {
  /// Active-set iterations per bone before giving up (status MaxIterations;
  /// the last iterate is still returned, clamped to [0,1]).
  int maxIterations = 100;
  /// Bound violations below this are ignored (absolute, weights are in
  /// [0,1]); multipliers are compared with tolerance times the largest
  /// diagonal entry of Q.
  double tolerance = 1e-10;
  /// Threads for the per-bone solves (>= 1). The result is the same for any value.
  int threads = 2;
  /// A vertex is a handle of a bone when its squared distance to the bone's
  /// segment is at most this (in squared coordinate units) and its projection
  /// parameter is in [0,1].
  double handleDistance2 = 1e-7;
};

enum class BbwStatus { Converged, MaxIterations, Error };

/// Handle vertices and their values, shared by all bones.
struct BbwHandles {
  Eigen::VectorXi vertices;  ///< #H handle vertex indices (increasing)
  Eigen::MatrixXd values;    ///< #H by #B fixed weights (1/k on k bones, else 0)
};

struct BbwResult {
  BbwStatus status = BbwStatus::Error;  ///< worst over bones
  std::string message;                  ///< why, when not Converged
  Eigen::MatrixXd W;                    ///< #V by #B weights, rows sum to 1, in [0,1]
  std::vector<int> iterations;          ///< #B active-set iterations per bone
  std::vector<BbwStatus> boneStatus;    ///< #B status per bone
  int zeroRows = 0;  ///< vertices whose weights were all 0 before normalising
                     ///< (given wholly to the nearest handle's bone instead)
};

/// The bone handles: vertices of V (#V by 2) lying on the segments of the
/// bones BE (#B by 2 indices into the joints C, #J by 2). Status Error in
/// `problem` when a bone has no vertex on it.
BbwHandles boneHandles(const Eigen::MatrixX2d& V, const Eigen::MatrixX2d& C,
                       const Eigen::MatrixX2i& BE, double handleDistance2, std::string* problem);

/// Cotangent Laplacian (#V by #V, symmetric, negative semi-definite:
/// L_ij = (cot a_ij + cot b_ij)/2, L_ii = -sum_j L_ij).
Eigen::SparseMatrix<double> cotangentLaplacian(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F);
/// Mixed Voronoi lumped mass (#V diagonal entries), as libigl's
/// MASSMATRIX_TYPE_VORONOI: circumcentric areas, obtuse triangles split 1/2,1/4,1/4.
Eigen::VectorXd voronoiMass(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F);

/// Precompute once per mesh and handle set, then solve for any handle values.
class BbwSolver {
 public:
  BbwSolver();
  ~BbwSolver();
  BbwSolver(BbwSolver&&) noexcept;
  BbwSolver& operator=(BbwSolver&&) noexcept;

  /// Builds Q, splits it into handle and free parts, orders and factorises
  /// the free part. Returns Error (with message()) for a mesh that cannot be
  /// solved: bad indices, non-finite or degenerate triangles, vertices in no
  /// triangle, a part of the mesh without handles (singular system).
  BbwStatus precompute(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                       const Eigen::VectorXi& handleVertices);
  const std::string& message() const;

  /// Weights for handle values `values` (#H by #B, the rows in the order of
  /// handleVertices). Thread-safe (const).
  BbwResult solve(const Eigen::MatrixXd& values, const BbwOptions& options = {}) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One-off: handles from the bones, precompute and solve.
/// V #V by 2, F #F by 3, C #J by 2 joints, BE #B by 2 bones (joint indices).
BbwResult boundedBiharmonicWeights(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F,
                                   const Eigen::MatrixX2d& C, const Eigen::MatrixX2i& BE,
                                   const BbwOptions& options = {});

}  // namespace sketchanim
