#include "medmesh/training/training_pairs.hpp"

#include <algorithm>

#include "medmesh/parallel.hpp"

namespace medmesh::training {

ReferenceSurface::ReferenceSurface(Mesh m)
    : mesh(std::move(m)),
      topo(MeshTopology::build(mesh)),
      normals(face_normals(mesh)),
      centroids(face_centroids(mesh)),
      areas(face_areas(mesh)),
      index(mesh) {}

FacetPairs match_reference_normals(const Mesh& coarse, const ReferenceSurface& reference, const PairParams& params) {
  const Positions centroids = face_centroids(coarse);
  const double edge = mean_edge_length(coarse);
  const double radius = params.average_radius_edges * edge, max_distance = params.max_distance_edges * edge;
  const auto faces = static_cast<std::size_t>(coarse.num_faces());
  Positions normals(static_cast<Eigen::Index>(faces), 3);
  std::vector<double> distances(faces);
  std::vector<std::uint8_t> keep(faces, 0);
  const std::vector<metrics::ClosestPoint> hits = reference.index.closest_points(centroids);
  parallel_for(
      faces,
      [&](std::size_t f) {
        const auto& hit = hits[f];
        distances[f] = hit.distance;
        if (hit.distance > max_distance) return;
        // Breadth-first over edge neighbours of the hit face, keeping faces whose centroid lies within radius.
        std::vector<std::int32_t> visited{hit.face};
        Vec3 sum = Vec3::Zero();
        for (std::size_t q = 0; q < visited.size(); ++q) {
          const auto g = visited[q];
          sum += reference.areas(g) * Vec3(reference.normals.row(g));
          if (static_cast<int>(visited.size()) >= params.max_average_faces) continue;
          for (const auto h : reference.topo.face_edge_faces.row(static_cast<std::size_t>(g))) {
            if (std::find(visited.begin(), visited.end(), h) != visited.end()) continue;
            if ((Vec3(reference.centroids.row(h)) - hit.point).norm() > radius) continue;
            visited.push_back(h);
            if (static_cast<int>(visited.size()) >= params.max_average_faces) break;
          }
        }
        const double len = sum.norm();
        if (len <= 0.0) return;
        normals.row(static_cast<Eigen::Index>(f)) = sum / len;
        keep[f] = 1;
      },
      256);
  FacetPairs out;
  for (std::size_t f = 0; f < faces; ++f)
    if (keep[f]) out.faces.push_back(static_cast<std::int32_t>(f));
  out.rejected = faces - out.faces.size();
  out.normals.resize(static_cast<Eigen::Index>(out.faces.size()), 3);
  out.distances.reserve(out.faces.size());
  for (std::size_t i = 0; i < out.faces.size(); ++i) {
    out.normals.row(static_cast<Eigen::Index>(i)) = normals.row(out.faces[i]);
    out.distances.push_back(distances[static_cast<std::size_t>(out.faces[i])]);
  }
  return out;
}

double mean_vertex_distance(const Mesh& mesh, const ReferenceSurface& reference) {
  const std::vector<metrics::ClosestPoint> hits = reference.index.closest_points(mesh.vertices);
  double sum = 0.0;
  for (const auto& hit : hits) sum += hit.distance;  // fixed order: deterministic
  return hits.empty() ? 0.0 : sum / static_cast<double>(hits.size());
}

}  // namespace medmesh::training
