#pragma once
// The loop the face-normal denoisers share (Sun 2007 unilateral, Zheng 2011 bilateral; the paper's
// eq. 9–10 family): Jacobi iterations n_i ← normalize(Σ_j w_ij n_j), then the vertex update.
#include <string_view>
#include <utility>

#include "medmesh/filters/filter_progress.hpp"
#include "medmesh/filters/vertex_update.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::filters {

// `iterations` Jacobi sweeps: weighted_sum(i, current) gives face i's unnormalised sum from the
// previous sweep's normals; a face whose sum vanishes keeps its row. Reports once per sweep.
// `scratch` holds the sweeps' second array and keeps it for the caller's next call: a filter bank
// then allocates it once, not once per filter (fresh pages cost more than a sweep here).
template <class WeightedSum>
Positions iterate_face_normals(Positions normals, int iterations, const Progress& progress, std::string_view stage,
                               const WeightedSum& weighted_sum, Positions& scratch) {
  Positions current = std::move(normals);
  if (iterations > 0) scratch.resize(current.rows(), 3);
  for (int it = 0; it < iterations; ++it) {
    parallel_for(static_cast<std::size_t>(current.rows()), [&](std::size_t i) {
      const Vec3 sum = weighted_sum(i, current);
      const double len = sum.norm();
      scratch.row(i) = len > 0.0 ? Vec3(sum / len) : Vec3(current.row(i));
    });
    current.swap(scratch);
    progress.report(stage, static_cast<double>(it + 1) / iterations);
  }
  return current;
}

template <class WeightedSum>
Positions iterate_face_normals(Positions normals, int iterations, const Progress& progress, std::string_view stage,
                               const WeightedSum& weighted_sum) {
  Positions scratch;
  return iterate_face_normals(std::move(normals), iterations, progress, stage, weighted_sum, scratch);
}

// The two-stage denoiser: filter_normals(progress) gives the filtered face normals, then the vertices
// are fitted to them; progress is split in proportion to the two stages' iteration counts.
template <class FilterNormals>
VertexUpdateReport denoise_in_two_stages(Mesh& mesh, const MeshTopology& topo, int normal_iterations,
                                         const VertexUpdateParams& vertex, const Progress& progress,
                                         std::string_view stage, const FilterNormals& filter_normals) {
  const double total = normal_iterations + vertex.iterations;
  const double split = total > 0 ? normal_iterations / total : 0.0;
  const Positions filtered = filter_normals(sub_progress(progress, 0.0, split));
  return vertex_update(mesh, topo, filtered, vertex, sub_progress(progress, split, 1.0), stage);
}

}  // namespace medmesh::filters
