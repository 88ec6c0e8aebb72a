// Stage 11: the sketch mesh. A constrained Delaunay triangulation (CGAL) of the
// sketch boundary polygon plus deterministic Poisson-disk interior samples, with
// every skeleton joint and samples along every bone inserted as vertices (so
// that the bone handles of the weights, stage 12, are mesh vertices), the
// bones between them inserted as constrained edges (clipped where a bone
// leaves the shape; a bone crossing another bone is left unconstrained there),
// and an optional Delaunay refinement for triangle quality (it may split the
// bone edges; the new vertices lie on the bone).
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
  /// Minimum distance between interior Poisson-disk samples in pixels;
  /// <= 0 means "the mean boundary edge length times spacingFactor".
  double spacing = 0.0;
  /// Used when spacing <= 0: spacing = spacingFactor * mean boundary edge length.
  /// With the default 250-point boundary, 0.7 gives about 1,000-3,000
  /// vertices for a character whatever the sketch's resolution.
  double spacingFactor = 0.7;
  /// Distance between samples placed along each bone (pixels); <= 0 means
  /// the interior spacing times 0.5 (bones carry denser samples, so the
  /// weights' handles are well resolved).
  double boneSpacing = 0.0;
  /// Interior samples keep at least boundaryClearance * spacing from the
  /// boundary (avoids slivers along it). Bone samples closer than this to the
  /// boundary are dropped (bones that cross the boundary are clipped).
  double boundaryClearance = 0.5;
  /// Candidates per active sample in Bridson's algorithm.
  int poissonAttempts = 30;
  /// Seed of the sampler (std::mt19937); same input and seed, same mesh.
  unsigned seed = 1;
  /// Run CGAL's Delaunay refinement (Delaunay_mesher_2) after inserting the
  /// samples. It adds Steiner points (also on the boundary) until every
  /// triangle's smallest angle is at least ~20.7 degrees or its longest edge is
  /// below refineMinEdge * spacing (CGAL's termination guarantee).
  bool refine = true;
  /// Shape bound of the refinement, CGAL's B = 1/(4 sin^2(min angle)) style
  /// bound: 0.125 is a 20.7 degree minimum angle (the largest with a guarantee).
  double refineShapeBound = 0.125;
  /// Upper bound on the longest triangle edge after refinement, in units of
  /// spacing (0 = no size bound; only the angle criterion).
  double refineMaxEdge = 2.0;
  /// A joint outside the boundary, or inside but closer than
  /// snapDistance * spacing to it, is spliced into the nearest boundary edge
  /// (the boundary moves through the joint) so it is still a mesh vertex.
  double snapDistance = 1e-3;
  /// A joint farther than maxOutside * spacing outside the boundary is an error.
  double maxOutside = 2.0;
};

/// A triangle mesh of the sketch's interior.
struct Mesh {
  Eigen::MatrixX2d V;               ///< #V by 2 vertex positions (x, y), pixels
  Eigen::MatrixX3i F;               ///< #F by 3 triangles, positive signed area
  std::vector<int> jointVertex;     ///< #J: the vertex exactly at each joint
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
};

/// Triangulates the inside of `boundary` (#P by 2, simple, positive shoelace
/// area, closed implicitly) with `skeleton`'s joints (#J) and bones as
/// vertices. Throws nothing for bad geometry: returns status Error with a
/// message (fewer than 3 points, non-finite values, zero area, a joint far
/// outside). Status Warning when some bone samples were clipped.
MeshResult buildMesh(const Eigen::MatrixX2d& boundary, const Skeleton& skeleton,
                     const MeshOptions& options = {});


/// Smallest interior angle (degrees) of each triangle, #F entries.
Eigen::VectorXd triangleMinAngles(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F);

}  // namespace sketchanim
