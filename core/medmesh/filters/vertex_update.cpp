#include "medmesh/filters/vertex_update.hpp"

#include <algorithm>
#include <atomic>
#include <string>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::filters {

namespace {

// Sign-carrying (b − a) × (c − a) · t: only the orientation against the target matters.
double oriented_dot(const Positions& x, const Triangles& faces, std::size_t f, const Vec3& t) {
  const Vec3 a = x.row(faces(f, 0));
  const Vec3 e1 = Vec3(x.row(faces(f, 1))) - a, e2 = Vec3(x.row(faces(f, 2))) - a;
  return e1.cross(e2).dot(t);
}

}  // namespace

VertexUpdateReport vertex_update(Mesh& mesh, const MeshTopology& topo, const Positions& target_normals,
                                 const VertexUpdateParams& params, const Progress& progress, std::string_view stage,
                                 const Positions* orientation_guard) {
  const std::size_t nv = mesh.num_vertices(), nf = mesh.num_faces();
  if (static_cast<std::size_t>(target_normals.rows()) != nf)
    throw Error(ErrorKind::InvalidArgument, "vertex update: " + std::to_string(target_normals.rows()) +
                                                " target normals for " + std::to_string(nf) + " faces");
  if (orientation_guard && static_cast<std::size_t>(orientation_guard->rows()) != nf)
    throw Error(ErrorKind::InvalidArgument, "vertex update: one guard normal per face is needed");
  const Triangles& faces = mesh.faces;
  Positions& x = mesh.vertices;
  Positions step(nv, 3), trial(nv, 3);
  std::vector<double> scale(nv);
  std::vector<std::uint8_t> was_oriented(nf), was_guarded(nf, 0), flagged(nf);
  VertexUpdateReport report;
  for (int it = 0; it < params.iterations; ++it) {
    const Positions centroids = face_centroids(mesh);
    parallel_for(nf, [&](std::size_t f) {
      was_oriented[f] = oriented_dot(x, faces, f, target_normals.row(f)) >= 0.0;
      if (orientation_guard) was_guarded[f] = oriented_dot(x, faces, f, orientation_guard->row(f)) >= 0.0;
    });
    parallel_for(nv, [&](std::size_t v) {
      const auto ring = topo.vertex_faces.row(v);
      Vec3 d = Vec3::Zero();
      if (!ring.empty() && !(params.fix_boundary && topo.boundary_vertex[v])) {
        const Vec3 xv = x.row(v);
        for (const auto f : ring) {
          const Vec3 n = target_normals.row(f);
          d += n * n.dot(Vec3(centroids.row(f)) - xv);
        }
        d /= static_cast<double>(ring.size());
      }
      step.row(v) = d;
      scale[v] = 1.0;
    });
    // Shrink the steps around faces the update would turn over until none does; the loop ends
    // because a face whose vertices all keep their position keeps its (non-flipped) orientation.
    for (int round = 0;; ++round) {
      parallel_for(nv, [&](std::size_t v) { trial.row(v) = x.row(v) + scale[v] * step.row(v); });
      std::atomic<std::size_t> flips{0};
      parallel_for(nf, [&](std::size_t f) {
        flagged[f] = (was_oriented[f] && oriented_dot(trial, faces, f, target_normals.row(f)) < 0.0) ||
                     (was_guarded[f] && oriented_dot(trial, faces, f, orientation_guard->row(f)) < 0.0);
        if (flagged[f]) flips.fetch_add(1, std::memory_order_relaxed);
      });
      if (round == 0) report.flips_prevented += flips.load();
      if (flips.load() == 0) break;
      const double factor = round < params.max_step_halvings ? 0.5 : 0.0;
      parallel_for(nv, [&](std::size_t v) {
        const auto ring = topo.vertex_faces.row(v);
        if (std::any_of(ring.begin(), ring.end(), [&](std::int32_t f) { return flagged[f] != 0; })) scale[v] *= factor;
      });
    }
    x.swap(trial);
    progress.report(stage, static_cast<double>(it + 1) / params.iterations);
  }
  return report;
}

}  // namespace medmesh::filters
