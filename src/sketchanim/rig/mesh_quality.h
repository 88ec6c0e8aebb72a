// How well a deformation keeps the drawing's mesh: flipped triangles, area
// distortion, bone-angle agreement and temporal jitter. Pure functions, used
// by the pipeline's report and by the quality benchmark alike.
// Coordinates are pixels, origin at the top-left corner, x right, y down.
#pragma once
#include <Eigen/Core>
#include <vector>

namespace sketchanim {

/// Mean absolute difference, in degrees, of the signed bone angles of two
/// joint sequences over the same bones (#B by 2 index pairs, direction from
/// column 0 to column 1), over every frame both have and every bone: the
/// angle difference wrapped to [-180, 180]. Bones of b (the reference)
/// shorter than 1e-6 px are skipped; none left gives 0. The report's
/// "mean_bone_angle_error_deg" (sketch motion against the tracked video).
double boneAngleErrorDegrees(const std::vector<Eigen::MatrixX2d>& a, const std::vector<Eigen::MatrixX2d>& b,
                             const Eigen::MatrixX2i& bones);
/// The same for one pair of joint sets (#J by 2 each).
double boneAngleErrorDegrees(const Eigen::MatrixX2d& a, const Eigen::MatrixX2d& b, const Eigen::MatrixX2i& bones);

/// Signed areas (shoelace, positive for our orientation) of triangles F (#F by 3) on V (#V by 2).
Eigen::VectorXd triangleSignedAreas(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F);

/// Triangles whose signed area changed sign (or became exactly zero) from
/// rest to deformed. Triangles degenerate at rest are skipped.
int flippedTriangles(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& deformed, const Eigen::MatrixX3i& F);
/// The same from the triangles' signed areas at rest and deformed (#F each).
int flippedTriangles(const Eigen::VectorXd& restArea, const Eigen::VectorXd& area);

/// Largest |A_deformed / A_rest| over the triangles not degenerate at rest (0 when none).
double maxAreaRatio(const Eigen::VectorXd& restArea, const Eigen::VectorXd& area);

/// Percentile p (0..1, linear interpolation between order statistics) of the
/// per-triangle area distortion max(r, 1/r) with r = |A_deformed| / |A_rest|
/// (1 = area kept; 2 = doubled or halved). Flipped triangles count by their
/// absolute area. Triangles degenerate at rest are skipped; none left gives 1.
/// The benchmark reports p = 0.95.
double areaDistortionPercentile(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& deformed,
                                const Eigen::MatrixX3i& F, double p = 0.95);

/// Percentile p of the raw area ratio A_deformed / A_rest (signed).
double areaRatioPercentile(const Eigen::MatrixX2d& rest, const Eigen::MatrixX2d& deformed, const Eigen::MatrixX3i& F,
                           double p = 0.95);

/// Temporal jitter: mean over frames t = 1..T-2 and vertices of
/// |x(t+1) - 2 x(t) + x(t-1)| (pixels per frame^2). frames: T entries, each
/// #V by 2 (same #V). Fewer than 3 frames give 0.
double temporalJitter(const std::vector<Eigen::MatrixX2d>& frames);

/// Percentile helper (linear interpolation; empty gives 0).
double percentile(std::vector<double> values, double p);

}  // namespace sketchanim
