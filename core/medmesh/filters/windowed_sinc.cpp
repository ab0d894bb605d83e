// Differences from VTK, both deliberate: the Newton search on σ uses the exact derivative of the
// transfer function with respect to σ (VTK differentiates in x, a slower but same-root iteration),
// and fixed vertices stay at their own position in every Chebyshev term (VTK zeroes them there).
#include "medmesh/filters/windowed_sinc.hpp"

#include <cmath>
#include <numbers>

#include "medmesh/filters/laplacian_weights.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::filters {

namespace {

double window_weight(SincWindow window, int i, int n) {
  const double u = i * std::numbers::pi / (n + 1);  // 0 at the centre, π one past the end
  switch (window) {
    case SincWindow::Hamming: return 0.54 + 0.46 * std::cos(u);
    case SincWindow::Nuttall:
      return 0.355768 + 0.487396 * std::cos(u) + 0.144232 * std::cos(2 * u) + 0.012604 * std::cos(3 * u);
  }
  return 1.0;
}

// Edge (v, u) lies on the boundary when exactly one face holds both.
bool is_boundary_edge(const Mesh& mesh, const MeshTopology& topo, std::int32_t v, std::int32_t u) {
  int shared = 0;
  for (const auto f : topo.vertex_faces.row(v))
    for (int k = 0; k < 3; ++k) shared += mesh.faces(f, k) == u;
  return shared == 1;
}

}  // namespace

std::vector<double> windowed_sinc_coefficients(const WindowedSincParams& params) {
  const int n = params.iterations;
  if (n <= 0) return {1.0};
  const double theta_pb = std::acos(1.0 - 0.5 * params.pass_band);
  std::vector<double> w(n + 1), c(n + 1), dc(n + 1);
  for (int i = 0; i <= n; ++i) w[i] = window_weight(params.window, i, n);
  double sigma = 0.0;
  for (int step = 0; step < 500; ++step) {
    const double theta = theta_pb + sigma;
    c[0] = w[0] * theta / std::numbers::pi;
    dc[0] = w[0] / std::numbers::pi;
    for (int i = 1; i <= n; ++i) {
      c[i] = 2.0 * w[i] * std::sin(i * theta) / (i * std::numbers::pi);
      dc[i] = 2.0 * w[i] * std::cos(i * theta) / std::numbers::pi;
    }
    // Transfer function at the pass band: Σ c_i T_i(1 − k_PB/2) = Σ c_i cos(i θ_PB).
    double f = 0.0, df = 0.0;
    for (int i = 0; i <= n; ++i) {
      f += c[i] * std::cos(i * theta_pb);
      df += dc[i] * std::cos(i * theta_pb);
    }
    // A degree-1 filter has no freedom left to meet f = 1 (VTK keeps σ = 0 too).
    if (n == 1 || std::abs(f - 1.0) < 1e-3 || df == 0.0) break;
    sigma -= (f - 1.0) / df;
  }
  return c;
}

void windowed_sinc(Mesh& mesh, const MeshTopology& topo, const WindowedSincParams& params, const Progress& progress,
                   std::string_view stage) {
  if (params.iterations <= 0 || mesh.vertices.rows() == 0) return;
  const std::vector<double> c = windowed_sinc_coefficients(params);
  const Csr& vv = topo.vertex_vertices;
  const std::size_t nv = mesh.num_vertices();

  // Uniform weights as VTK; boundary vertices are fixed or move along their two boundary edges.
  std::vector<double> weights;
  laplacian_weights(mesh.vertices, mesh.faces, topo, LaplacianWeighting::Uniform, {}, weights);
  std::vector<std::uint8_t> fixed(nv, 0);
  const double cos_edge_angle = std::cos(params.edge_angle_degrees * std::numbers::pi / 180.0);
  parallel_for(nv, [&](std::size_t v) {
    if (vv.row(v).empty()) fixed[v] = 1;
    if (!topo.boundary_vertex[v]) return;
    if (!params.boundary_smoothing) {
      fixed[v] = 1;
      return;
    }
    const auto iv = static_cast<std::int32_t>(v);
    std::int32_t ends[2];
    int count = 0;
    for (std::size_t e = vv.offsets[v]; e < static_cast<std::size_t>(vv.offsets[v + 1]); ++e) {
      const bool on_boundary = is_boundary_edge(mesh, topo, iv, vv.indices[e]);
      if (on_boundary && count < 2) ends[count] = vv.indices[e];
      count += on_boundary;
      weights[e] = on_boundary ? 0.5 : 0.0;
    }
    if (count != 2) {
      fixed[v] = 1;  // a non-manifold boundary corner cannot be smoothed along a curve
      return;
    }
    const Vec3 x = mesh.vertices.row(v);
    const Vec3 l1 = (x - Vec3(mesh.vertices.row(ends[0]))).normalized();
    const Vec3 l2 = (Vec3(mesh.vertices.row(ends[1])) - x).normalized();
    if (l1.dot(l2) < cos_edge_angle) fixed[v] = 1;  // a boundary corner stays sharp
  });

  // Chebyshev terms x_k = T_k(I − K/2) x_0 with K = I − W: x_1 = x_0 + (W x_0 − x_0)/2 and
  // x_{k+1} = x_k + W x_k − x_{k−1}; the output is Σ c_k x_k.
  Vec3 centre = Vec3::Zero();
  double scale = 1.0;
  if (params.normalize_coordinates) {
    const Vec3 lo = mesh.vertices.colwise().minCoeff(), hi = mesh.vertices.colwise().maxCoeff();
    centre = (lo + hi) / 2.0;
    if ((hi - lo).norm() > 0.0) scale = (hi - lo).norm();
  }
  Positions x0 = (mesh.vertices.rowwise() - centre.transpose()) / scale;
  Positions x1(x0.rows(), 3), x2(x0.rows(), 3), out(x0.rows(), 3);
  // (W x)_v: the neighbours' weighted mean; a fixed vertex keeps its position.
  const auto smoothed = [&](const Positions& x, std::size_t v) -> Vec3 {
    return fixed[v] ? Vec3(x.row(v).transpose()) : weighted_ring_sum(x, topo, weights, v);
  };
  // Each term and its share of the output in one pass over the vertices: as whole-array
  // expressions they were serial passes over the arrays, most of the filter's time on two cores.
  parallel_for(nv, [&](std::size_t v) {
    const Vec3 a = smoothed(x0, v), p0 = x0.row(v).transpose();
    const Vec3 p1 = p0 + 0.5 * (a - p0);
    x1.row(v) = p1.transpose();
    out.row(v) = (c[0] * p0 + c[1] * p1).transpose();
  });
  progress.report(stage, 1.0 / params.iterations);
  for (int k = 2; k <= params.iterations; ++k) {
    parallel_for(nv, [&](std::size_t v) {
      const Vec3 p2 = Vec3(x1.row(v).transpose()) + smoothed(x1, v) - Vec3(x0.row(v).transpose());
      x2.row(v) = p2.transpose();
      out.row(v) += c[static_cast<std::size_t>(k)] * p2.transpose();
    });
    x0.swap(x1);
    x1.swap(x2);
    progress.report(stage, static_cast<double>(k) / params.iterations);
  }
  parallel_for(nv, [&](std::size_t v) {
    if (!fixed[v]) mesh.vertices.row(v) = out.row(v) * scale + centre.transpose();
  });
}

}  // namespace medmesh::filters
