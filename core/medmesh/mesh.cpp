#include "medmesh/mesh.hpp"

#include <algorithm>
#include <numeric>
#include <vector>

#include <tbb/enumerable_thread_specific.h>

#include "medmesh/parallel.hpp"

namespace medmesh {

const char* to_string(WorldFrame frame) noexcept {
  switch (frame) {
    case WorldFrame::RAS: return "RAS";
    case WorldFrame::LPS: return "LPS";
    case WorldFrame::Unknown: return "unknown";
  }
  return "unknown";
}

std::optional<WorldFrame> parse_world_frame(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "ras") return WorldFrame::RAS;
  if (t == "lps") return WorldFrame::LPS;
  return std::nullopt;
}

void convert_frame(Mesh& mesh, WorldFrame target) {
  if (target == WorldFrame::Unknown || mesh.frame == WorldFrame::Unknown || mesh.frame == target) return;
  // RAS <-> LPS is a rotation by 180° about z: determinant +1, so winding stays outward.
  mesh.vertices.col(0) *= -1.0;
  mesh.vertices.col(1) *= -1.0;
  if (mesh.slice_direction) {
    (*mesh.slice_direction)(0) *= -1.0;
    (*mesh.slice_direction)(1) *= -1.0;
  }
  mesh.frame = target;
}

namespace {

// Builds a CSR from (row, value) pairs given as a count pass and a fill pass.
template <class ForEachPair>
Csr build_csr(std::size_t rows, ForEachPair&& for_each_pair) {
  Csr csr;
  csr.offsets.assign(rows + 1, 0);
  for_each_pair([&](std::int32_t r, std::int32_t) { ++csr.offsets[r + 1]; });
  std::partial_sum(csr.offsets.begin(), csr.offsets.end(), csr.offsets.begin());
  csr.indices.resize(csr.offsets.back());
  std::vector<std::int32_t> cursor(csr.offsets.begin(), csr.offsets.end() - 1);
  for_each_pair([&](std::int32_t r, std::int32_t v) { csr.indices[cursor[r]++] = v; });
  return csr;
}

// A CSR whose rows are computed independently, in parallel: row(r, out) appends row r's entries to
// `out`. Each row is computed twice (once to size the CSR, once to fill it): the rows are short
// and this keeps both passes free of shared writes.
template <class Row>
Csr build_csr_by_rows(std::size_t rows, const Row& row) {
  Csr csr;
  csr.offsets.assign(rows + 1, 0);
  tbb::enumerable_thread_specific<std::vector<std::int32_t>> scratch;
  parallel_for(rows, [&](std::size_t r) {
    auto& entries = scratch.local();
    entries.clear();
    row(r, entries);
    csr.offsets[r + 1] = static_cast<std::int32_t>(entries.size());
  });
  std::partial_sum(csr.offsets.begin(), csr.offsets.end(), csr.offsets.begin());
  csr.indices.resize(static_cast<std::size_t>(csr.offsets.back()));
  parallel_for(rows, [&](std::size_t r) {
    auto& entries = scratch.local();
    entries.clear();
    row(r, entries);
    std::copy(entries.begin(), entries.end(), csr.indices.begin() + csr.offsets[r]);
  });
  return csr;
}

// Sorts `entries`, drops repeats and `self`.
void sort_unique_without(std::vector<std::int32_t>& entries, std::int32_t self) {
  std::sort(entries.begin(), entries.end());
  entries.erase(std::unique(entries.begin(), entries.end()), entries.end());
  entries.erase(std::remove(entries.begin(), entries.end(), self), entries.end());
}

// The faces other than f holding both a and b (with repeats where a face repeats a corner).
template <class Emit>
void faces_sharing_edge(const MeshTopology& topo, std::int32_t f, std::int32_t a, std::int32_t b, Emit&& emit) {
  const auto ring_b = topo.vertex_faces.row(static_cast<std::size_t>(b));
  for (const auto g : topo.vertex_faces.row(static_cast<std::size_t>(a)))
    if (g != f && std::find(ring_b.begin(), ring_b.end(), g) != ring_b.end()) emit(g);
}

// Vertex rings and boundary flags (a vertex is on the boundary when one of its faces' edges has
// no other face).
MeshTopology vertex_rings(const Mesh& mesh) {
  const auto nv = mesh.num_vertices();
  const auto nf = mesh.num_faces();
  const auto& F = mesh.faces;
  MeshTopology topo;
  topo.vertex_faces = build_csr(nv, [&](auto&& emit) {
    for (std::size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) emit(F(f, k), static_cast<std::int32_t>(f));
  });
  topo.vertex_vertices = build_csr_by_rows(nv, [&](std::size_t v, std::vector<std::int32_t>& out) {
    for (const auto f : topo.vertex_faces.row(v))
      for (int k = 0; k < 3; ++k) out.push_back(F(f, k));
    sort_unique_without(out, static_cast<std::int32_t>(v));
  });
  std::vector<std::uint8_t> open_edges(nf, 0);  // bit k: edge (k, k+1) of the face has no other face
  parallel_for(nf, [&](std::size_t f) {
    for (int k = 0; k < 3; ++k) {
      bool shared = false;
      faces_sharing_edge(topo, static_cast<std::int32_t>(f), F(f, k), F(f, (k + 1) % 3),
                         [&](std::int32_t) { shared = true; });
      if (!shared) open_edges[f] |= static_cast<std::uint8_t>(1 << k);
    }
  });
  topo.boundary_vertex.assign(nv, 0);
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      if (open_edges[f] & (1 << k)) topo.boundary_vertex[F(f, k)] = topo.boundary_vertex[F(f, (k + 1) % 3)] = 1;
  return topo;
}

}  // namespace

MeshTopology MeshTopology::build_vertex_rings(const Mesh& mesh) { return vertex_rings(mesh); }

MeshTopology MeshTopology::build(const Mesh& mesh) {
  const auto& F = mesh.faces;
  MeshTopology topo = vertex_rings(mesh);
  // N_V(f): union of the incident-face lists of f's three vertices.
  topo.face_faces = build_csr_by_rows(mesh.num_faces(), [&](std::size_t f, std::vector<std::int32_t>& out) {
    for (int k = 0; k < 3; ++k) {
      const auto ring = topo.vertex_faces.row(static_cast<std::size_t>(F(f, k)));
      out.insert(out.end(), ring.begin(), ring.end());
    }
    sort_unique_without(out, static_cast<std::int32_t>(f));
  });
  // N_E(f): the faces sharing an edge with f.
  topo.face_edge_faces = build_csr_by_rows(mesh.num_faces(), [&](std::size_t f, std::vector<std::int32_t>& out) {
    for (int k = 0; k < 3; ++k)
      faces_sharing_edge(topo, static_cast<std::int32_t>(f), F(f, k), F(f, (k + 1) % 3),
                         [&](std::int32_t g) { out.push_back(g); });
    sort_unique_without(out, static_cast<std::int32_t>(f));
  });
  return topo;
}

namespace {
inline Vec3 corner(const Mesh& m, std::size_t f, int k) { return m.vertices.row(m.faces(f, k)); }
}  // namespace

Positions face_normals(const Mesh& mesh) {
  Positions n(mesh.num_faces(), 3);
  parallel_for(mesh.num_faces(), [&](std::size_t f) {
    const Vec3 a = corner(mesh, f, 0);
    const Vec3 c = (corner(mesh, f, 1) - a).cross(corner(mesh, f, 2) - a);
    const double len = c.norm();
    n.row(f) = len > 0 ? Vec3(c / len) : Vec3::Zero();
  });
  return n;
}

Eigen::VectorXd face_areas(const Mesh& mesh) {
  Eigen::VectorXd area(mesh.num_faces());
  parallel_for(mesh.num_faces(), [&](std::size_t f) {
    const Vec3 a = corner(mesh, f, 0);
    area(f) = 0.5 * (corner(mesh, f, 1) - a).cross(corner(mesh, f, 2) - a).norm();
  });
  return area;
}

Positions face_centroids(const Mesh& mesh) {
  Positions c(mesh.num_faces(), 3);
  parallel_for(mesh.num_faces(),
               [&](std::size_t f) { c.row(f) = (corner(mesh, f, 0) + corner(mesh, f, 1) + corner(mesh, f, 2)) / 3.0; });
  return c;
}

Positions vertex_normals(const Mesh& mesh) {
  Positions n = Positions::Zero(mesh.num_vertices(), 3);
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const Vec3 a = corner(mesh, f, 0);
    const Vec3 c = (corner(mesh, f, 1) - a).cross(corner(mesh, f, 2) - a);  // 2 A n
    for (int k = 0; k < 3; ++k) n.row(mesh.faces(f, k)) += c.transpose();
  }
  for (Eigen::Index v = 0; v < n.rows(); ++v) {
    const double len = n.row(v).norm();
    if (len > 0) n.row(v) /= len;
  }
  return n;
}

double mean_edge_length(const Mesh& mesh) {
  if (mesh.empty()) return 0.0;
  double sum = 0.0;
  for (std::size_t f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) sum += (corner(mesh, f, k) - corner(mesh, f, (k + 1) % 3)).norm();
  return sum / (3.0 * static_cast<double>(mesh.num_faces()));
}

double signed_volume(const Mesh& mesh) {
  if (mesh.empty()) return 0.0;
  // Relative to a vertex of the mesh: far-from-origin patient coordinates lose no precision.
  const Vec3 o = mesh.vertices.row(mesh.faces(0, 0));
  double v = 0.0;
  for (std::size_t f = 0; f < mesh.num_faces(); ++f)
    v += (corner(mesh, f, 0) - o).dot((corner(mesh, f, 1) - o).cross(corner(mesh, f, 2) - o));
  return v / 6.0;
}

double surface_area(const Mesh& mesh) { return face_areas(mesh).sum(); }

}  // namespace medmesh
