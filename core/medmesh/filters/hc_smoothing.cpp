// Cotangent HC on Marching Cubes meshes (measured, β = 0.2, c_max = 10): cotangent weights vanish
// on the split-square diagonals of the voxel grid and the most negative eigenvalue of W drops to
// μ ≈ −0.95 (power iteration on MC spheres; −0.49 with uniform weights). An HC step maps a mode by
// β + 2(1−β)μ − (1−β)μ², ≈ −2.0 there (−0.78 uniform): every mode with μ < −0.58 grows.
// MC of a sphere mask, 1×1×2.5 mm voxels: input 27.0°; hc-cot 17.3° (5 its), 30.2° (10), 32.3°
// (300, volume 0.62); uniform hc 4.4°. Isotropic voxels: 20.1° → hc-cot 8.3° (5), 15.0° (40,
// volume 0.98), uniform hc 2.3°. So hc-cot gets worse with iterations and ends above the input
// error on thick-slice data; it is kept as the paper's baseline (cotangent weights), not corrected.
#include "medmesh/filters/hc_smoothing.hpp"

#include <vector>

#include "medmesh/parallel.hpp"

namespace medmesh::filters {

void hc_smoothing(Mesh& mesh, const MeshTopology& topo, const HcParams& params, std::span<const double> step_weights,
                  const Progress& progress, std::string_view stage) {
  const Positions original = mesh.vertices;
  const std::size_t n = mesh.num_vertices();
  std::vector<double> weights;
  Positions p, b, b_mean;
  for (int it = 0; it < params.iterations; ++it) {
    if (it == 0 || params.weighting == LaplacianWeighting::Cotangent)
      laplacian_weights(mesh.vertices, mesh.faces, topo, params.weighting, params.cot, weights);
    const Positions& q = mesh.vertices;
    neighbour_average(q, topo, weights, p);
    // A fixed vertex averages to itself, so its b is 0 and it pushes its neighbours by nothing.
    const auto is_fixed = [&](std::size_t v) { return params.fix_boundary && topo.boundary_vertex[v]; };
    parallel_for(n, [&](std::size_t v) {
      if (is_fixed(v)) p.row(v) = q.row(v);
    });
    b = p - (params.alpha * original + (1.0 - params.alpha) * q);
    neighbour_average(b, topo, weights, b_mean);
    parallel_for(n, [&](std::size_t v) {
      if (is_fixed(v)) return;
      const Eigen::RowVector3d moved = p.row(v) - (params.beta * b.row(v) + (1.0 - params.beta) * b_mean.row(v));
      const double s = step_weights.empty() ? 1.0 : step_weights[v];
      p.row(v) = q.row(v) + s * (moved - q.row(v));
    });
    mesh.vertices.swap(p);
    progress.report(stage, static_cast<double>(it + 1) / params.iterations);
  }
}

}  // namespace medmesh::filters
