#pragma once
// Training correspondences (the paper's §4.2.2; docs/algorithms.md, "Training pairs"): each coarse facet ↔
// the reference normal at the exact closest point of its centroid, area-averaged within ē_coarse; pairs
// beyond 3 ē rejected.
#include <cstdint>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/metrics/triangle_index.hpp"

namespace medmesh::training {

struct PairParams {
  double average_radius_edges = 1.0;  // anti-aliasing radius, in coarse mean edge lengths [proposal]
  double max_distance_edges = 3.0;    // reject farther pairs (≈ 2–3 voxels) [proposal]
  int max_average_faces = 64;         // bound on the reference faces averaged per pair
};

// The reference surface, indexed once and reused by every stage.
struct ReferenceSurface {
  explicit ReferenceSurface(Mesh mesh);
  Mesh mesh;
  MeshTopology topo;
  Positions normals;
  Positions centroids;
  Eigen::VectorXd areas;
  metrics::TriangleIndex index;
};

struct FacetPairs {
  std::vector<std::int32_t> faces;  // coarse faces kept, ascending
  Positions normals;                // their reference normals (unit, world)
  std::vector<double> distances;    // centroid → reference, mm
  std::size_t rejected = 0;
};

FacetPairs match_reference_normals(const Mesh& coarse, const ReferenceSurface& reference,
                                   const PairParams& params = {});

// Mean distance of the mesh's vertices to the reference surface, mm (the cascade's validation score).
double mean_vertex_distance(const Mesh& mesh, const ReferenceSurface& reference);

}  // namespace medmesh::training
