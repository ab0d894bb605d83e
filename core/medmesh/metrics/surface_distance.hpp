#pragma once
// Surface distance between two meshes (docs/algorithms.md, "Metrics"; the paper's Fig. 10): one-sided and
// symmetric mean/RMS/p95/Hausdorff over vertices plus 100k area-uniform samples, and Sun 2007's E_v.
#include <cstdint>
#include <span>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/metrics/triangle_index.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::metrics {

struct SurfaceDistanceParams {
  std::size_t samples = 100'000;  // area-uniform samples per mesh, on top of its vertices
  std::uint64_t seed = 1;         // sampling seed (deterministic results)
  int histogram_bins = 10;        // vertex-distance histogram of the paper's Fig. 10
  double histogram_max_mm = 0.0;  // upper edge of the last bin; 0: the largest vertex distance
};

struct DistanceStats {
  std::size_t count = 0;
  double mean = 0, rms = 0, p95 = 0, max = 0;  // mm; max is the (one-sided) Hausdorff distance
};

struct DistanceHistogram {
  std::vector<double> edges;    // bins + 1 edges, mm; the last bin also holds larger distances
  std::vector<double> percent;  // share of result vertices per bin, sums to 100
};

struct SurfaceDistanceReport {
  DistanceStats result_to_reference;  // points of the result, distances to the reference surface
  DistanceStats reference_to_result;
  DistanceStats symmetric;             // over the union of both point sets; max = Hausdorff H
  double e_v = 0;                      // Sun 2007 vertex error, exact point-to-triangle distances
  DistanceHistogram vertex_histogram;  // result vertices to the reference
};

// Distance from every point (row) to the indexed surface, in parallel.
std::vector<double> distances_to(const Positions& points, const TriangleIndex& surface);

// Mean, RMS, 95th percentile (nearest rank) and maximum; zeros for an empty span.
DistanceStats summarize_distances(std::span<const double> distances);

// E_v = sqrt( Σ_v (Σ_{f∋v} A_f) d_v² / (3 Σ_f A_f) ), d_v the distance of vertex v of `mesh`.
double vertex_error(const Mesh& mesh, std::span<const double> vertex_distances);

DistanceHistogram distance_histogram(std::span<const double> distances, int bins, double max_mm);

// Builds both indexes itself; the overload taking indexes lets a caller reuse them.
SurfaceDistanceReport surface_distance(const Mesh& result, const Mesh& reference,
                                       const SurfaceDistanceParams& params = {}, const Progress& progress = {});
SurfaceDistanceReport surface_distance(const Mesh& result, const TriangleIndex& result_index, const Mesh& reference,
                                       const TriangleIndex& reference_index, const SurfaceDistanceParams& params = {},
                                       const Progress& progress = {});

}  // namespace medmesh::metrics
