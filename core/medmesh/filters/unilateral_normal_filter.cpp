#include "medmesh/filters/unilateral_normal_filter.hpp"

#include "medmesh/filters/face_normal_iteration.hpp"

namespace medmesh::filters {

Positions unilateral_normal_filter(const Positions& normals, const MeshTopology& topo,
                                   const UnilateralNormalParams& params, const Progress& progress,
                                   std::string_view stage) {
  const double T = params.threshold;
  const auto weight = [T](double cosine) { return cosine > T ? (cosine - T) * (cosine - T) : 0.0; };
  return iterate_face_normals(normals, params.iterations, progress, stage, [&](std::size_t i, const Positions& n) {
    const Vec3 ni = n.row(i);
    Vec3 sum = weight(ni.dot(ni)) * ni;  // the centre face: (1 − T)² for a unit normal
    for (const auto j : topo.face_faces.row(i)) {
      const Vec3 nj = n.row(j);
      sum += weight(ni.dot(nj)) * nj;
    }
    return sum;
  });
}

VertexUpdateReport unilateral_denoising(Mesh& mesh, const MeshTopology& topo, const UnilateralDenoisingParams& params,
                                        const Progress& progress, std::string_view stage) {
  return denoise_in_two_stages(
      mesh, topo, params.normal.iterations, params.vertex, progress, stage, [&](const Progress& normal_progress) {
        return unilateral_normal_filter(face_normals(mesh), topo, params.normal, normal_progress, stage);
      });
}

}  // namespace medmesh::filters
