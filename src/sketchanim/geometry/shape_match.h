// Shape matching (stage 4): deform the video boundary B_v onto the sketch
// boundary B_s so that every point of B_v gets a corresponding point on B_s,
// giving the matched sketch boundary B~_s (|B~_s| = |B_v|) of the paper's
// section 3.1. The paper used Neural Deformation Pyramid; here two classical
// matchers that need no trained weights:
//  - Dp  (default): cyclic order-preserving contour matching by dynamic
//    programming (as in Sebastian, Klein, Kimia 2003, "On aligning curves")
//    over a shape descriptor (multi-scale turning angle, log-polar shape
//    context relative to the tangent: Belongie, Malik, Puzicha 2002, "Shape
//    matching and object recognition using shape contexts"; normalised
//    position), every cyclic start offset tried.
//  - Cpd: non-rigid Coherent Point Drift (Myronenko & Song 2010, Gaussian RBF
//    kernel) on the normalised boundary points from several rotated starts,
//    then an order-preserving snap of the deformed B_v points onto B_s.
// Both return a monotone cyclic map that keeps the boundary order and its
// orientation (unless Options::allowMirror picks a mirrored match).
//
// Coordinates: pixels, origin at the top-left pixel corner, x right, y down,
// points (x, y). Polygons are #P by 2, closed implicitly (last != first), with
// a positive shoelace area on the (x, y) numbers.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

namespace sketchanim {

enum class ShapeMatchMethod { Dp, Cpd };

/// "dp" / "cpd".
std::string toString(ShapeMatchMethod m);

struct CpdOptions {
  /// Each boundary is subsampled to at most this many points for the EM (its
  /// cost grows with the square), the smooth deformation field then applied
  /// to every B_v point.
  int maxPoints = 100;
  /// Rotations of B_v (degrees, about its centroid) tried as starts, since
  /// CPD finds a local optimum: the start with the lowest score wins (mean
  /// order-preserving snap distance + 0.5 * mean non-rigid displacement, in
  /// normalised units: a good fit that needed little bending).
  std::vector<double> startRotationsDeg = {0.0, 90.0, 180.0, 270.0};
};

struct ShapeMatchOptions {
  /// The matcher: Dp (default) or Cpd, for a shape Dp gets wrong.
  ShapeMatchMethod method = ShapeMatchMethod::Dp;
  /// Also try B_v mirrored left-right (a character facing the other way);
  /// the correspondence then runs against B_s's orientation. Off by default:
  /// nearly symmetric characters (a frontal biped, a tree) often score a
  /// little better mirrored, which swaps left and right limbs.
  bool allowMirror = false;
  CpdOptions cpd;

  /// Throws std::invalid_argument naming the first field out of range.
  void check() const;
};

enum class ShapeMatchStatus { Ok, DegenerateInput };

struct ShapeMatchResult {
  ShapeMatchStatus status = ShapeMatchStatus::Ok;
  std::string message;
  /// #Pv by 2: B~_s. Row i is the point of B_s matched to video point i.
  Eigen::MatrixX2d matched;
  /// #Pv: where matched(i) lies on B_s as a fractional vertex index in
  /// [0, #Ps): point = lerp(B_s[floor t], B_s[floor t + 1 mod #Ps], frac t).
  /// Walking i = 0..#Pv-1 the parameter moves forward (cyclically, at most one
  /// turn in total); backwards when mirrored.
  Eigen::VectorXd sketchParam;
  /// #Pv by 2: the deformed B_v before snapping (Cpd; sketch pixels). For Dp, == matched.
  Eigen::MatrixX2d deformed;
  bool mirrored = false;
  double score = 0;       ///< the winning start's score (lower is better; method-specific)
  std::string startUsed;  ///< which start won, e.g. "rot 0" / "offset 17" / "mirrored ..."
};

/// Matches B_v (video boundary, #Pv by 2, >= 8 points) to B_s (sketch
/// boundary, #Ps by 2, >= 8 points). Degenerate input (too few points, zero
/// area) gives status DegenerateInput with a message, not an exception;
/// options that fail check() throw std::invalid_argument.
ShapeMatchResult matchShapes(const Eigen::MatrixX2d& videoBoundary,
                             const Eigen::MatrixX2d& sketchBoundary,
                             const ShapeMatchOptions& options = {});

// ---- building blocks, exposed for tests and tools ----

/// Point of a closed polygon at a fractional vertex index t (taken mod #P).
Eigen::Vector2d pointAtParam(const Eigen::MatrixX2d& polygon, double t);

/// Extra turns of a closed parameter sequence (values in [0, n), closing step
/// from the last back to the first included) beyond one: 0 for a monotone
/// cyclic map (forward steps only, at most one turn in total); each step
/// backwards adds one. Steps backwards smaller than tolerance are ignored.
int cyclicOrderViolations(const Eigen::VectorXd& param, double n, double tolerance = 1e-9);

/// Order-preserving cyclic alignment of sequence A (#A) onto sequence B (#B)
/// given cost(a, b) (#A by #B). Finds the monotone staircase path (steps
/// (1,0), (0,1), (1,1)) from (0, k) to (#A-1, k+#B-1) over B doubled, for
/// each start k in starts (all k when empty), minimising the sum of visited
/// costs + skipPenalty per non-diagonal step. Returns, for each a, the
/// unwrapped (non-decreasing, in [k, k+#B)) mean B index of its path cells;
/// totalCost gets the path cost divided by the path length.
std::vector<double> alignCyclic(const Eigen::MatrixXd& cost, double skipPenalty,
                                const std::vector<int>& starts, double* totalCost = nullptr);

}  // namespace sketchanim
