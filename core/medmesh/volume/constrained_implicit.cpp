// The constrained implicit (constrained_implicit.hpp), solved by FISTA (Beck & Teboulle 2009) with
// gradient restart (O'Donoghue & Candès 2015) on the band's samples: each step is one projected
// gradient step of the quadratic energy, whose Lipschitz constant is known in closed form, so no
// line search and no sparse matrix. No Debian library solves a bound-constrained quadratic on a
// masked grid without assembling it; the band is ~10⁷ samples on a CT organ and the gradient one
// 25-point stencil, so it is written over the field itself: the only extra memory is five floats
// and an index per band sample.
#include "medmesh/volume/constrained_implicit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/slice_stack.hpp"

namespace medmesh::volume {
namespace {

constexpr std::size_t kBlock = 4096;  // fixed reduction blocks: the same sums for any thread count

struct StepSums {
  double max_change = 0, restart = 0;
};

}  // namespace

ConstrainedImplicitReport solve_constrained_implicit(std::vector<float>& field, const MaskVolume& geometry,
                                                     const KeptPlanes& kept, double pixel_mm,
                                                     const ConstrainedImplicitParams& params,
                                                     const Progress& progress) {
  if (field.size() != geometry.num_voxels())
    throw Error(ErrorKind::InvalidArgument, "constrained implicit: field does not match its grid");
  if (!(params.band_pixels > 0) || params.max_iterations < 0 || !(params.margin_pixels >= 0) ||
      !(params.data_weight >= 0) || !(pixel_mm > 0))
    throw Error(ErrorKind::InvalidArgument,
                "constrained implicit: band and pixel must be positive; margin, data weight and iterations "
                "must not be negative");
  if (kept.axis < 0 || kept.axis > 2 || kept.stride <= 0 || kept.count < 0)
    throw Error(ErrorKind::InvalidArgument,
                "constrained implicit: kept planes need an axis 0..2 and a positive stride");
  const Eigen::Vector3d spacing = geometry.spacing();
  const std::array<std::int64_t, 3> dims = geometry.dims;
  const std::array<std::int64_t, 3> stride{1, dims[0], dims[0] * dims[1]};
  const std::array<double, 3> c{1 / (spacing[0] * spacing[0]), 1 / (spacing[1] * spacing[1]),
                                1 / (spacing[2] * spacing[2])};
  const auto band = static_cast<float>(params.band_pixels * pixel_mm);
  const auto margin = static_cast<float>(params.margin_pixels * pixel_mm);
  constexpr float kInf = std::numeric_limits<float>::infinity();

  // ∇E = 2 L²f + 2w (f − f₀), L = Σₐ cₐ Dₐ (cₐ = 1/hₐ², Dₐ the 3-point second difference along a).
  // L² is a 25-point stencil: Σₐ cₐ² (1, −4, 6, −4, 1) along each axis plus 2 cₐ c_b Dₐ D_b, a
  // 3 × 3 cross in each coordinate plane; written out so that the compiler schedules its loads.
  const double c_sum = c[0] + c[1] + c[2];
  std::array<float, 3> near{}, far{};
  double centre = 0;
  for (std::size_t a = 0; a < 3; ++a) {
    near[a] = static_cast<float>(-4 * c[a] * c[a] - 4 * c[a] * (c_sum - c[a]));
    far[a] = static_cast<float>(c[a] * c[a]);
    centre += 6 * c[a] * c[a] + 4 * c[a] * (c_sum - c[a]);
  }
  const std::array<float, 3> corner{static_cast<float>(2 * c[0] * c[1]), static_cast<float>(2 * c[0] * c[2]),
                                    static_cast<float>(2 * c[1] * c[2])};
  const auto centre_f = static_cast<float>(centre);
  const std::int64_t sx = stride[0], sy = stride[1], sz = stride[2];
  const auto biharmonic = [&](const float* f) {
    const float axes = near[0] * (f[-sx] + f[sx]) + near[1] * (f[-sy] + f[sy]) + near[2] * (f[-sz] + f[sz]) +
                       far[0] * (f[-2 * sx] + f[2 * sx]) + far[1] * (f[-2 * sy] + f[2 * sy]) +
                       far[2] * (f[-2 * sz] + f[2 * sz]);
    const float planes = corner[0] * (f[-sx - sy] + f[-sx + sy] + f[sx - sy] + f[sx + sy]) +
                         corner[1] * (f[-sx - sz] + f[-sx + sz] + f[sx - sz] + f[sx + sz]) +
                         corner[2] * (f[-sy - sz] + f[-sy + sz] + f[sy - sz] + f[sy + sz]);
    return centre_f * f[0] + axes + planes;
  };
  const auto laplacian = [&](const float* f) {
    double sum = 0;
    for (std::size_t a = 0; a < 3; ++a) sum += c[a] * (double(f[stride[a]]) + f[-stride[a]] - 2.0 * f[0]);
    return sum;
  };

  // The free samples (in the band, two samples from the grid's faces so that the stencil stays
  // inside), in voxel order, with their bounds.
  ConstrainedImplicitReport report;
  std::vector<std::int64_t> free_set;
  std::vector<float> lower, upper;
  for (std::int64_t k = 2; k + 2 < dims[2]; ++k)
    for (std::int64_t j = 2; j + 2 < dims[1]; ++j)
      for (std::int64_t i = 2; i + 2 < dims[0]; ++i) {
        const auto p = static_cast<std::int64_t>(geometry.index(i, j, k));
        const float f = field[static_cast<std::size_t>(p)];
        if (!(std::abs(f) < band)) continue;
        const std::int64_t along =
            std::array<std::int64_t, 3>{i, j, k}[static_cast<std::size_t>(kept.axis)] - kept.first;
        const bool on_kept = along >= 0 && along % kept.stride == 0 && along / kept.stride < kept.count;
        free_set.push_back(p);
        lower.push_back(on_kept && f > 0 ? margin : -kInf);
        upper.push_back(on_kept && f <= 0 ? -margin : kInf);
        report.constrained_samples += on_kept;
      }
  report.free_samples = free_set.size();
  if (free_set.empty()) return report;
  const std::size_t n = free_set.size();
  float* const dense = field.data();
  const auto band_energy = [&] {
    double e = 0;
    for (const std::int64_t q : free_set) e += std::pow(laplacian(dense + q), 2);
    return e;
  };

  // FISTA over the free samples: `x` the iterate, `previous` the one before; the dense field holds
  // the extrapolated point y the stencil reads (fixed samples hold f₀ throughout).
  std::vector<float> start(n), x(n), previous(n);
  for (std::size_t i = 0; i < n; ++i) {
    float& f = dense[free_set[i]];
    start[i] = f;
    f = x[i] = std::clamp(f, lower[i], upper[i]);
  }
  report.energy_before = band_energy();
  const double data = params.data_weight / std::pow(pixel_mm, 4);
  // ‖L‖ ≤ Σ 4cₐ, so 2 (Σ 4cₐ)² + 2w bounds the gradient's Lipschitz constant; the step is its inverse.
  const double l1 = 4 * (c[0] + c[1] + c[2]);
  const auto step = static_cast<float>(1.0 / (2 * l1 * l1 + 2 * data));
  const auto data_f = static_cast<float>(data);
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<StepSums> sums(blocks);
  double t = 1;
  bool momentum_step = false;  // whether this step starts from an extrapolated point
  for (int it = 0; it < params.max_iterations; ++it) {
    if (it % 16 == 0) progress.report("constrained implicit", double(it) / params.max_iterations);
    parallel_for(
        blocks,
        [&](std::size_t b) {
          StepSums s;
          for (std::size_t i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i) {
            const float* y = dense + free_set[i];
            const float g = biharmonic(y) + data_f * (*y - start[i]);
            const float next = std::clamp(*y - 2 * step * g, lower[i], upper[i]);
            const float before = x[i];
            previous[i] = before;
            x[i] = next;
            s.max_change = std::max(s.max_change, double(std::abs(next - before)));
            s.restart += double(*y - next) * double(next - before);
          }
          sums[b] = s;
        },
        1);
    StepSums total;
    for (const StepSums& s : sums) {
      total.max_change = std::max(total.max_change, s.max_change);
      total.restart += s.restart;
    }
    report.iterations = it + 1;
    double t_next = 0.5 * (1 + std::sqrt(1 + 4 * t * t));
    auto momentum = static_cast<float>((t - 1) / t_next);
    if (total.restart > 0) t_next = 1, momentum = 0;  // the step went uphill of the momentum: restart
    t = t_next;
    // A step without momentum moves a slow mode by only its share of the Lipschitz bound, so only a
    // momentum step that barely moves says the solve has converged.
    const bool done = momentum_step && total.max_change < params.tolerance_mm;
    momentum_step = momentum > 0;
    parallel_for(n, [&](std::size_t i) { dense[free_set[i]] = done ? x[i] : x[i] + momentum * (x[i] - previous[i]); });
    if (done) break;
  }
  if (report.iterations == params.max_iterations) parallel_for(n, [&](std::size_t i) { dense[free_set[i]] = x[i]; });
  report.energy_after = band_energy();
  return report;
}

Mesh constrained_implicit_surface(const MaskVolume& volume, const ShapeInterpolationParams& interpolation,
                                  const ConstrainedImplicitParams& params, const Progress& progress) {
  const SliceStack stack(volume, interpolation);
  std::vector<float> field = stack.field();
  const KeptPlanes kept{stack.slice_axis(), stack.steps_per_slice(), stack.steps_per_slice(), stack.kept_slices()};
  const Eigen::Vector3d s = volume.spacing();
  const int axis = volume.slice_axis();
  solve_constrained_implicit(field, stack.geometry(), kept, std::min(s[(axis + 1) % 3], s[(axis + 2) % 3]), params,
                             progress);
  Mesh mesh = marching_cubes_field(field, stack.geometry(), 0.0);
  mesh.slice_direction = volume.slice_direction();
  return mesh;
}

}  // namespace medmesh::volume
