#include "medmesh/filters/unilateral_normal_filter.hpp"

#include "medmesh/filters/filter_progress.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::filters {

Positions unilateral_normal_filter(const Positions& normals, const MeshTopology& topo,
                                   const UnilateralNormalParams& params, const Progress& progress,
                                   std::string_view stage) {
  const double T = params.threshold;
  const auto weight = [T](double cosine) { return cosine > T ? (cosine - T) * (cosine - T) : 0.0; };
  Positions current = normals, next(normals.rows(), 3);
  for (int it = 0; it < params.iterations; ++it) {
    parallel_for(static_cast<std::size_t>(current.rows()), [&](std::size_t i) {
      const Vec3 ni = current.row(i);
      Vec3 sum = weight(ni.dot(ni)) * ni;  // the centre face: (1 − T)² for a unit normal
      for (const auto j : topo.face_faces.row(i)) {
        const Vec3 nj = current.row(j);
        sum += weight(ni.dot(nj)) * nj;
      }
      const double len = sum.norm();
      next.row(i) = len > 0.0 ? Vec3(sum / len) : ni;
    });
    current.swap(next);
    progress.report(stage, static_cast<double>(it + 1) / params.iterations);
  }
  return current;
}

VertexUpdateReport unilateral_denoising(Mesh& mesh, const MeshTopology& topo, const UnilateralDenoisingParams& params,
                                        const Progress& progress, std::string_view stage) {
  const double total = params.normal.iterations + params.vertex.iterations;
  const double split = total > 0 ? params.normal.iterations / total : 0.0;
  const Positions filtered =
      unilateral_normal_filter(face_normals(mesh), topo, params.normal, sub_progress(progress, 0.0, split), stage);
  return vertex_update(mesh, topo, filtered, params.vertex, sub_progress(progress, split, 1.0), stage);
}

}  // namespace medmesh::filters
