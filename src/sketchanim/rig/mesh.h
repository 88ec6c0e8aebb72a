// Stage 11: the sketch mesh. A constrained Delaunay triangulation (CGAL's
// Constrained_Delaunay_triangulation_2) of the sketch boundary polygon plus
// deterministic Poisson-disk interior samples (Bridson 2007, "Fast Poisson
// disk sampling in arbitrary dimensions"), with every skeleton joint and
// samples along every bone inserted as vertices (so that the bone handles of
// the weights, stage 12, are mesh vertices), the bones between them inserted
// as constrained edges (clipped where a bone leaves the shape; a bone
// crossing another bone is left unconstrained there), and an optional
// Delaunay refinement for triangle quality (Ruppert 1995, "A Delaunay
// refinement algorithm for quality 2-dimensional mesh generation"; Shewchuk
// 2002, "Delaunay refinement algorithms for triangular mesh generation";
// CGAL's Delaunay_mesher_2). The refinement may split the bone edges; the
// new vertices lie on the bone.
//
// Coordinates are pixels of the sketch image: origin at the top-left pixel
// corner, x to the right, y down; points are (x, y). Polygons and triangles are
// oriented so that the shoelace signed area computed on the (x, y) numbers is
// positive.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "sketchanim/core/skeleton.h"

namespace sketchanim {

struct MeshOptions {
  /// Minimum distance between interior Poisson-disk samples in pixels, for a
  /// caller that wants a given density; <= 0: spacingFactor decides.
  double spacing = 0.0;
  /// spacing = spacingFactor * the mean boundary edge length when spacing <=
  /// 0, so the density follows the boundary's sampling (with its default
  /// 250 points, 0.7 gives about 1,000-3,000 vertices at any resolution).
  double spacingFactor = 0.7;
  /// Seed of the sampler (std::mt19937): the same input and seed give the
  /// same mesh, another seed another sampling.
  unsigned seed = 1;
  /// Delaunay refinement (CGAL's Delaunay_mesher_2, Ruppert / Shewchuk) for
  /// triangle quality: Steiner points until every triangle's smallest angle
  /// is about 20.7 degrees or more and its longest edge at most twice the
  /// spacing; false keeps the inserted vertices only.
  bool refine = true;

  /// Throws std::invalid_argument naming the first field out of range.
  void check() const;
};

/// A triangle mesh of the sketch's interior.
struct Mesh {
  Eigen::MatrixX2d V;               ///< #V by 2 vertex positions (x, y), pixels
  Eigen::MatrixX3i F;               ///< #F by 3 triangles, positive signed area
  std::vector<int> jointVertex;     ///< #J: the vertex exactly at each joint (at the joint it was
                                    ///< merged with, for MeshResult::mergedJoints)
  Eigen::VectorXi boundaryLoop;     ///< #L vertices of the outer boundary in polygon order
                                    ///< (positive orientation)
};

struct MeshResult {
  enum class Status { Ok, Warning, Error };
  Status status = Status::Ok;
  std::string message;  ///< why, when status is not Ok
  Mesh mesh;
  // Quality figures.
  double spacing = 0.0;      ///< interior spacing used (pixels)
  double minAngleDeg = 0.0;  ///< smallest triangle angle
  double meanMinAngleDeg = 0.0;  ///< mean over triangles of the smallest angle
  double area = 0.0;         ///< total triangle area (pixels^2)
  int interiorSamples = 0;   ///< Poisson samples inserted
  int boneSamples = 0;       ///< samples on bones inserted (joints excluded)
  int steinerPoints = 0;     ///< vertices added by the refinement
  int snappedJoints = 0;     ///< joints spliced into the boundary
  int boneConstraints = 0;   ///< bone segments inserted as constrained edges
  int mergedJoints = 0;      ///< joints meshed at a nearer-than-rounding earlier joint's vertex
  int looseLinks = 0;        ///< bone segments left unconstrained for passing too near other mesh points
};

/// Triangulates the inside of `boundary` (#P by 2, simple, positive shoelace
/// area, closed implicitly) with `skeleton`'s joints (#J) and bones as
/// vertices. A joint on the boundary or outside it (up to twice the spacing)
/// is spliced into the nearest boundary edge, so that it is still a mesh
/// vertex. Inputs finer than the mesh can hold are repaired: a joint closer
/// than 1e-5 spacings to an earlier joint is meshed at that joint's vertex,
/// and a bone segment passing closer than 0.05 spacings to another mesh point
/// (or, at an end, to the boundary) is left unconstrained, each with a
/// warning. The refinement is bounded (20,000 steps plus 4 per spacing^2 of
/// area and per inserted point). Throws nothing for bad geometry: returns status Error with
/// a message (fewer than 3 points, non-finite values, zero area, a joint
/// farther outside, a spacing below 1/6000 of the extent, the refinement
/// bound reached). Status Warning when some
/// bone samples were clipped or an input was repaired.
/// Throws std::invalid_argument when options.check() does.
MeshResult buildMesh(const Eigen::MatrixX2d& boundary, const Skeleton& skeleton,
                     const MeshOptions& options = {});


/// Smallest interior angle (degrees) of each triangle, #F entries.
Eigen::VectorXd triangleMinAngles(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F);

}  // namespace sketchanim
