#include "medmesh/filters/laplacian_weights.hpp"

#include <algorithm>

#include "medmesh/parallel.hpp"

namespace medmesh::filters {

namespace {

// cot of the angle at corner o of the triangle (o, p, q), clamped to [0, c_max]. Obtuse angles
// (negative cot) give 0 and slivers give c_max, so no ring can cancel or explode.
double clamped_cot(const Vec3& o, const Vec3& p, const Vec3& q, double c_max) {
  const Vec3 a = p - o, b = q - o;
  const double cross = a.cross(b).norm();
  const double dot = a.dot(b);
  if (dot <= 0.0) return 0.0;
  if (cross <= dot / c_max) return c_max;  // also catches zero-area triangles without dividing
  return dot / cross;
}

// Index into topo.vertex_vertices.indices of neighbour u of v (rows are sorted).
std::size_t entry_of(const Csr& vv, std::int32_t v, std::int32_t u) {
  const auto begin = vv.indices.begin() + vv.offsets[v];
  const auto end = vv.indices.begin() + vv.offsets[v + 1];
  return static_cast<std::size_t>(std::lower_bound(begin, end, u) - vv.indices.begin());
}

}  // namespace

std::size_t laplacian_weights(const Positions& vertices, const Triangles& faces, const MeshTopology& topo,
                              LaplacianWeighting weighting, const CotangentParams& cot, std::vector<double>& weights) {
  const Csr& vv = topo.vertex_vertices;
  weights.assign(vv.indices.size(), 0.0);
  std::vector<std::uint8_t> fell_back(vv.rows(), 0);
  parallel_for(vv.rows(), [&](std::size_t v) {
    const std::size_t begin = static_cast<std::size_t>(vv.offsets[v]);
    const std::size_t end = static_cast<std::size_t>(vv.offsets[v + 1]);
    if (begin == end) return;
    double sum = 0.0;
    if (weighting == LaplacianWeighting::Cotangent) {
      const auto iv = static_cast<std::int32_t>(v);
      for (const auto f : topo.vertex_faces.row(v)) {
        int k = 0;
        while (faces(f, k) != iv) ++k;
        const std::int32_t j = faces(f, (k + 1) % 3), l = faces(f, (k + 2) % 3);
        if (j == iv || l == iv || j == l) continue;  // collapsed index triple
        const Vec3 xv = vertices.row(v), xj = vertices.row(j), xl = vertices.row(l);
        // Edge (v, j) is opposite the corner l, edge (v, l) opposite the corner j.
        const double cot_l = clamped_cot(xl, xv, xj, cot.c_max);
        const double cot_j = clamped_cot(xj, xv, xl, cot.c_max);
        weights[entry_of(vv, iv, j)] += cot_l;
        weights[entry_of(vv, iv, l)] += cot_j;
        sum += cot_l + cot_j;
      }
    }
    if (weighting == LaplacianWeighting::Uniform || sum <= cot.min_weight_sum) {
      fell_back[v] = weighting == LaplacianWeighting::Cotangent;
      const double w = 1.0 / static_cast<double>(end - begin);
      std::fill(weights.begin() + begin, weights.begin() + end, w);
      return;
    }
    for (std::size_t e = begin; e < end; ++e) weights[e] /= sum;
  });
  return static_cast<std::size_t>(std::count(fell_back.begin(), fell_back.end(), 1));
}

void neighbour_average(const Positions& x, const MeshTopology& topo, std::span<const double> weights, Positions& out) {
  const Csr& vv = topo.vertex_vertices;
  out.resize(x.rows(), 3);
  parallel_for(vv.rows(), [&](std::size_t v) {
    if (vv.offsets[v] == vv.offsets[v + 1])
      out.row(v) = x.row(v);
    else
      out.row(v) = weighted_ring_sum(x, topo, weights, v).transpose();
  });
}

}  // namespace medmesh::filters
