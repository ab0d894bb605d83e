#include "medmesh/mesh.hpp"

#include <algorithm>
#include <numeric>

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

// Sorts each row and removes repeated entries (and `self` when asked).
void sort_unique_rows(Csr& csr, bool drop_self) {
  std::vector<std::int32_t> offsets(csr.offsets.size(), 0);
  std::size_t out = 0;
  for (std::size_t r = 0; r < csr.rows(); ++r) {
    auto begin = csr.indices.begin() + csr.offsets[r];
    auto end = csr.indices.begin() + csr.offsets[r + 1];
    std::sort(begin, end);
    end = std::unique(begin, end);
    offsets[r] = static_cast<std::int32_t>(out);
    for (auto it = begin; it != end; ++it) {
      if (drop_self && *it == static_cast<std::int32_t>(r)) continue;
      csr.indices[out++] = *it;
    }
  }
  offsets.back() = static_cast<std::int32_t>(out);
  csr.indices.resize(out);
  csr.offsets = std::move(offsets);
}

}  // namespace

namespace {

// Vertex rings and boundary flags; `edge_neighbours` (optional) receives N_E(f) per face from the
// same pass: an edge (a,b) is shared by the faces present in both vertex lists.
MeshTopology vertex_rings(const Mesh& mesh, std::vector<std::vector<std::int32_t>>* edge_neighbours) {
  const auto nv = mesh.num_vertices();
  const auto nf = mesh.num_faces();
  const auto& F = mesh.faces;
  MeshTopology topo;
  topo.vertex_faces = build_csr(nv, [&](auto&& emit) {
    for (std::size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) emit(F(f, k), static_cast<std::int32_t>(f));
  });
  topo.vertex_vertices = build_csr(nv, [&](auto&& emit) {
    for (std::size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        emit(F(f, k), F(f, (k + 1) % 3));
        emit(F(f, k), F(f, (k + 2) % 3));
      }
  });
  sort_unique_rows(topo.vertex_vertices, true);
  topo.boundary_vertex.assign(nv, 0);
  if (edge_neighbours) edge_neighbours->assign(nf, {});
  for (std::size_t f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const auto a = F(f, k), b = F(f, (k + 1) % 3);
      int shared = 0;
      for (auto g : topo.vertex_faces.row(a)) {
        if (g == static_cast<std::int32_t>(f)) continue;
        const auto r = topo.vertex_faces.row(b);
        if (std::find(r.begin(), r.end(), g) != r.end()) {
          if (edge_neighbours) (*edge_neighbours)[f].push_back(g);
          ++shared;
        }
      }
      if (shared == 0) topo.boundary_vertex[a] = topo.boundary_vertex[b] = 1;
    }
  }
  return topo;
}

}  // namespace

MeshTopology MeshTopology::build_vertex_rings(const Mesh& mesh) { return vertex_rings(mesh, nullptr); }

MeshTopology MeshTopology::build(const Mesh& mesh) {
  const auto nf = mesh.num_faces();
  const auto& F = mesh.faces;
  std::vector<std::vector<std::int32_t>> edge_neighbours;
  MeshTopology topo = vertex_rings(mesh, &edge_neighbours);
  // N_V(f): union of the incident-face lists of f's three vertices.
  topo.face_faces = build_csr(nf, [&](auto&& emit) {
    for (std::size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k)
        for (auto g : topo.vertex_faces.row(F(f, k))) emit(static_cast<std::int32_t>(f), g);
  });
  sort_unique_rows(topo.face_faces, true);
  topo.face_edge_faces = build_csr(nf, [&](auto&& emit) {
    for (std::size_t f = 0; f < nf; ++f)
      for (auto g : edge_neighbours[f]) emit(static_cast<std::int32_t>(f), g);
  });
  sort_unique_rows(topo.face_edge_faces, true);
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
