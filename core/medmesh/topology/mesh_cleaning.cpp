// Mesh cleaning on compact arrays: tolerance vertex merge, degenerate/duplicate face removal, edge/vertex
// manifoldness, BFS orientation and outward flips by signed volume (docs/algorithms.md, "Mesh conventions":
// CCW seen from outside). Defaults in CleaningParams (tolerance 1e-9 of the diagonal).
#include "medmesh/topology/mesh_cleaning.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <unordered_map>
#include <vector>

#include <tbb/parallel_sort.h>

namespace medmesh::topology {
namespace {

struct UnionFind {
  std::vector<std::int32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::int32_t find(std::int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(std::int32_t a, std::int32_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

struct Cell {
  std::int64_t x, y, z;
  bool operator==(const Cell&) const = default;
};
struct CellHash {
  std::size_t operator()(const Cell& c) const noexcept {
    return static_cast<std::size_t>(c.x * 73856093LL ^ c.y * 19349663LL ^ c.z * 83492791LL);
  }
};

// Maps every vertex to the first earlier vertex within `tol` (or itself); returns the number of
// distinct vertices, numbered in order of first appearance. Cells are much larger than tol, so a
// vertex only looks into a neighbouring cell when it lies within tol of that cell's face.
std::int32_t merge_vertices(const Positions& v, double tol, double cell, std::vector<std::int32_t>& new_index) {
  const Vec3 lo = v.colwise().minCoeff();
  std::unordered_map<Cell, std::int32_t, CellHash> head;  // cell -> last representative
  head.reserve(static_cast<std::size_t>(v.rows()));
  std::vector<std::int32_t> next;        // chain of representatives in a cell
  std::vector<std::int32_t> rep_vertex;  // representative -> original vertex
  new_index.assign(static_cast<std::size_t>(v.rows()), -1);
  const double tol2 = tol * tol;
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    const Vec3 p = v.row(i).transpose();
    const Vec3 q = (p - lo) / cell;
    const Cell c{static_cast<std::int64_t>(std::floor(q.x())), static_cast<std::int64_t>(std::floor(q.y())),
                 static_cast<std::int64_t>(std::floor(q.z()))};
    int lo_off[3], hi_off[3];
    for (int a = 0; a < 3; ++a) {
      const double frac = (q[a] - std::floor(q[a])) * cell;
      lo_off[a] = frac < tol ? -1 : 0;
      hi_off[a] = cell - frac <= tol ? 1 : 0;
    }
    std::int32_t found = -1;
    for (int dx = lo_off[0]; dx <= hi_off[0] && found < 0; ++dx)
      for (int dy = lo_off[1]; dy <= hi_off[1] && found < 0; ++dy)
        for (int dz = lo_off[2]; dz <= hi_off[2] && found < 0; ++dz) {
          const auto it = head.find({c.x + dx, c.y + dy, c.z + dz});
          for (std::int32_t r = it == head.end() ? -1 : it->second; r >= 0; r = next[r])
            if ((v.row(rep_vertex[r]).transpose() - p).squaredNorm() <= tol2) {
              found = r;
              break;
            }
        }
    if (found < 0) {
      found = static_cast<std::int32_t>(rep_vertex.size());
      rep_vertex.push_back(static_cast<std::int32_t>(i));
      auto [it, inserted] = head.try_emplace(c, found);
      next.push_back(inserted ? -1 : it->second);
      it->second = found;
    }
    new_index[i] = found;
  }
  return static_cast<std::int32_t>(rep_vertex.size());
}

// Topology analysis and orientation of a clean mesh (no repeated indices). Fills the topology
// fields of `report` and returns, per face, whether it must be flipped.
std::vector<std::uint8_t> analyze(const Mesh& mesh, const CleaningParams& params, CleaningReport& report) {
  const auto nf = static_cast<std::int32_t>(mesh.num_faces());
  const Triangles& F = mesh.faces;
  // Half-edges 3f+k run from corner k to corner k+1; grouped by undirected edge.
  std::vector<std::pair<std::uint64_t, std::int32_t>> edges(3 * static_cast<std::size_t>(nf));
  for (std::int32_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint32_t>(F(f, k)), b = static_cast<std::uint32_t>(F(f, (k + 1) % 3));
      edges[3 * f + k] = {(std::uint64_t{std::min(a, b)} << 32) | std::max(a, b), 3 * f + k};
    }
  // Keys are unique (the half-edge id breaks ties), so the parallel sort gives std::sort's order.
  tbb::parallel_sort(edges.begin(), edges.end());

  std::vector<std::int32_t> partner(3 * static_cast<std::size_t>(nf), -1);  // -1 boundary/non-manifold
  std::vector<std::uint8_t> manifold_edge(3 * static_cast<std::size_t>(nf), 0);
  UnionFind components(static_cast<std::size_t>(nf));
  UnionFind corners(3 * static_cast<std::size_t>(nf));  // corners joined across manifold edges
  auto corner_of = [&](std::int32_t f, std::int32_t vertex) {
    for (int k = 0; k < 3; ++k)
      if (F(f, k) == vertex) return 3 * f + k;
    return -1;
  };
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].first == edges[i].first) ++j;
    const std::size_t count = j - i;
    if (count == 1) ++report.boundary_edges;
    if (count > 2) ++report.non_manifold_edges;
    for (std::size_t e = i + 1; e < j; ++e) components.unite(edges[i].second / 3, edges[e].second / 3);
    if (count == 2) {
      const std::int32_t h = edges[i].second, g = edges[i + 1].second;
      partner[h] = g, partner[g] = h;
      manifold_edge[h] = manifold_edge[g] = 1;
      const std::int32_t f0 = h / 3, f1 = g / 3;
      for (std::int32_t vertex : {F(f0, h % 3), F(f0, (h % 3 + 1) % 3)})
        corners.unite(corner_of(f0, vertex), corner_of(f1, vertex));
    }
    i = j;
  }
  for (std::int32_t f = 0; f < nf; ++f)
    if (components.find(f) == f) ++report.components;

  // A vertex whose corners fall into more than one group has more than one fan.
  std::vector<std::uint8_t> fans(mesh.num_vertices(), 0);
  for (std::int32_t c = 0; c < 3 * nf; ++c)
    if (corners.find(c) == c) {
      auto& n = fans[F(c / 3, c % 3)];
      if (n < 2 && ++n == 2) ++report.non_manifold_vertices;
    }

  // BFS over manifold edges: a neighbour traversing the shared edge in the same direction must
  // be flipped relative to its predecessor.
  std::vector<std::uint8_t> flip(nf, 0), visited(nf, 0);
  std::vector<std::int32_t> patch, queue;
  for (std::int32_t seed = 0; seed < nf; ++seed) {
    if (visited[seed]) continue;
    patch.clear();
    queue.assign(1, seed);
    visited[seed] = 1;
    bool closed = true, consistent = true;
    std::size_t flipped = 0;
    while (!queue.empty()) {
      const std::int32_t f = queue.back();
      queue.pop_back();
      patch.push_back(f);
      flipped += flip[f];
      for (int k = 0; k < 3; ++k) {
        const std::int32_t h = 3 * f + k, g = partner[h];
        if (!manifold_edge[h]) {
          closed = false;
          continue;
        }
        const std::int32_t nb = g / 3;
        const bool same_direction = F(f, k) == F(nb, g % 3);
        const std::uint8_t want = flip[f] ^ static_cast<std::uint8_t>(same_direction);
        if (!visited[nb]) {
          visited[nb] = 1;
          flip[nb] = want;
          queue.push_back(nb);
        } else if (flip[nb] != want) {
          consistent = false;
        }
      }
    }
    if (!consistent) report.orientable = false;
    // Keep the orientation most faces already have, then make closed patches enclose volume.
    bool invert = 2 * flipped > patch.size();
    if (params.orient_outward && closed && consistent) {
      const Vec3 o = mesh.vertices.row(F(patch.front(), 0)).transpose();
      double volume = 0.0;
      for (std::int32_t f : patch) {
        const Vec3 a = mesh.vertices.row(F(f, 0)).transpose() - o;
        Vec3 b = mesh.vertices.row(F(f, 1)).transpose() - o, c = mesh.vertices.row(F(f, 2)).transpose() - o;
        if (flip[f]) std::swap(b, c);
        volume += a.dot(b.cross(c));
      }
      invert = volume < 0.0;
    }
    if (invert)
      for (std::int32_t f : patch) flip[f] ^= 1;
  }
  report.closed = nf > 0 && report.boundary_edges == 0 && report.non_manifold_edges == 0;
  return flip;
}

}  // namespace

CleaningReport clean_mesh(Mesh& mesh, const CleaningParams& params) {
  CleaningReport report;
  if (mesh.num_vertices() == 0) {
    mesh.faces.resize(0, 3);
    return report;
  }
  const double diag = (mesh.vertices.colwise().maxCoeff() - mesh.vertices.colwise().minCoeff()).norm();
  const double tol = std::max(params.merge_tolerance, 0.0) * diag;
  const double cell = tol > 0.0 ? 1024.0 * tol : (diag > 0.0 ? 1e-6 * diag : 1.0);
  std::vector<std::int32_t> new_index;
  const std::int32_t merged_count = merge_vertices(mesh.vertices, tol, cell, new_index);
  report.merged_vertices = mesh.num_vertices() - static_cast<std::size_t>(merged_count);

  // Faces on merged indices: drop repeated indices, zero area (at merge resolution), duplicates.
  const double min_double_area = tol * tol;
  std::vector<std::array<std::int32_t, 3>> faces;
  faces.reserve(mesh.num_faces());
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const std::array<std::int32_t, 3> t{new_index[mesh.faces(f, 0)], new_index[mesh.faces(f, 1)],
                                        new_index[mesh.faces(f, 2)]};
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
               c = mesh.vertices.row(mesh.faces(f, 2));
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || (b - a).cross(c - a).norm() <= min_double_area) {
      ++report.removed_degenerate_faces;
      continue;
    }
    faces.push_back(t);
  }
  std::vector<std::pair<std::array<std::int32_t, 3>, std::int32_t>> keyed(faces.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    keyed[f] = {faces[f], static_cast<std::int32_t>(f)};
    std::sort(keyed[f].first.begin(), keyed[f].first.end());
  }
  tbb::parallel_sort(keyed.begin(), keyed.end());  // unique keys (face index last): a total order
  std::vector<std::uint8_t> keep(faces.size(), 1);
  for (std::size_t i = 1; i < keyed.size(); ++i)
    if (keyed[i].first == keyed[i - 1].first) keep[keyed[i].second] = 0, ++report.removed_duplicate_faces;

  // Compact vertices (first occurrence keeps its relative order) and faces.
  std::vector<std::int32_t> final_index(static_cast<std::size_t>(merged_count), -1);
  std::vector<std::uint8_t> referenced(static_cast<std::size_t>(merged_count), params.remove_unreferenced ? 0 : 1);
  for (std::size_t f = 0; f < faces.size(); ++f)
    if (keep[f])
      for (std::int32_t v : faces[f]) referenced[v] = 1;
  Positions vertices(std::count(referenced.begin(), referenced.end(), 1), 3);
  std::int32_t next = 0;
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) {
    const std::int32_t r = new_index[i];
    if (referenced[r] && final_index[r] < 0) {
      final_index[r] = next;
      vertices.row(next++) = mesh.vertices.row(i);
    }
  }
  report.removed_unreferenced_vertices = static_cast<std::size_t>(merged_count - next);
  Triangles out(std::count(keep.begin(), keep.end(), 1), 3);
  Eigen::Index row = 0;
  for (std::size_t f = 0; f < faces.size(); ++f)
    if (keep[f]) out.row(row++) << final_index[faces[f][0]], final_index[faces[f][1]], final_index[faces[f][2]];
  mesh.vertices = std::move(vertices);
  mesh.faces = std::move(out);

  const std::vector<std::uint8_t> flip = analyze(mesh, params, report);
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    if (flip[f]) {
      std::swap(mesh.faces(f, 1), mesh.faces(f, 2));
      ++report.flipped_faces;
    }
  return report;
}

CleaningReport inspect_mesh(const Mesh& mesh) {
  Mesh copy = mesh;
  return clean_mesh(copy);
}

}  // namespace medmesh::topology
