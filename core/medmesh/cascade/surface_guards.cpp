#include "medmesh/cascade/surface_guards.hpp"

#include <algorithm>

namespace medmesh::cascade {

std::size_t revert_flipped_faces(Mesh& mesh, const Positions& previous, const Positions& input_normals) {
  std::vector<std::uint8_t> restored(mesh.num_vertices(), 0);
  std::size_t total = 0;
  for (;;) {
    const Positions normals = face_normals(mesh);
    std::vector<std::int32_t> flipped;
    for (Eigen::Index f = 0; f < normals.rows(); ++f)
      if (normals.row(f).dot(input_normals.row(f)) < 0.0) flipped.push_back(static_cast<std::int32_t>(f));
    std::size_t moved = 0;
    for (const auto f : flipped)
      for (int c = 0; c < 3; ++c) {
        const auto v = mesh.faces(f, c);
        if (restored[static_cast<std::size_t>(v)]) continue;
        restored[static_cast<std::size_t>(v)] = 1;
        mesh.vertices.row(v) = previous.row(v);
        ++moved;
      }
    total += moved;
    if (moved == 0) return total;  // none flipped, or all corners of the flipped ones already restored
  }
}

double restore_volume(Mesh& mesh, const MeshTopology& topo, double target_volume) {
  if (std::any_of(topo.boundary_vertex.begin(), topo.boundary_vertex.end(), [](std::uint8_t b) { return b != 0; }))
    return 0.0;
  const Positions start = mesh.vertices;
  const Positions normals = vertex_normals(mesh);
  double delta = 0.0;
  for (int it = 0; it < 4; ++it) {
    const double volume = signed_volume(mesh), area = surface_area(mesh);
    if (area <= 0.0) break;
    delta += (target_volume - volume) / area;
    mesh.vertices = start + delta * normals;
  }
  return delta;
}

}  // namespace medmesh::cascade
