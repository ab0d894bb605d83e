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

// ∇E = 2 L²f + 2w (f − f₀), L = Σₐ cₐ Dₐ (cₐ = 1/hₐ², Dₐ the 3-point second difference along a).
// L² is a 25-point stencil: Σₐ cₐ² (1, −4, 6, −4, 1) along each axis plus 2 cₐ c_b Dₐ D_b, a
// 3 × 3 cross in each coordinate plane; written out so that the compiler schedules its loads.
struct Stencil {
  float centre = 0;
  std::array<float, 3> near{}, far{}, corner{};
  std::int64_t sx = 1, sy = 1, sz = 1;
};

// Consecutive free samples along the first voxel axis: voxel index of the first, and its place in
// the free samples' arrays. Runs make every access of a step contiguous, so the loop vectorises.
struct Run {
  std::int64_t voxel;
  std::size_t first, length;
};

// The free samples' arrays, in voxel order.
struct FreeSamples {
  std::vector<Run> runs;
  std::vector<float> start, lower, upper, x, previous;
};

// One projected gradient step over `length` consecutive samples from the extrapolated point `y`:
// x ← clamp(y − 2·step·∇E(y)), the old x kept in `previous`. No reductions, so no reassociation
// either: the vector and scalar code give the same bits. The weights are copied to locals, which
// the compiler keeps in registers (read through `stencil` they might alias the stores).
[[gnu::always_inline]] inline void gradient_step(const Stencil& stencil, float two_step, float data,
                                                 const float* __restrict y, const float* __restrict start,
                                                 const float* __restrict lower, const float* __restrict upper,
                                                 float* __restrict x, float* __restrict previous, std::size_t length) {
  const float centre = stencil.centre, n0 = stencil.near[0], n1 = stencil.near[1], n2 = stencil.near[2];
  const float f0 = stencil.far[0], f1 = stencil.far[1], f2 = stencil.far[2];
  const float c0 = stencil.corner[0], c1 = stencil.corner[1], c2 = stencil.corner[2];
  const std::int64_t sx = stencil.sx, sy = stencil.sy, sz = stencil.sz;
  for (std::size_t j = 0; j < length; ++j) {
    const float* f = y + j;
    const float axes = n0 * (f[-sx] + f[sx]) + n1 * (f[-sy] + f[sy]) + n2 * (f[-sz] + f[sz]) +
                       f0 * (f[-2 * sx] + f[2 * sx]) + f1 * (f[-2 * sy] + f[2 * sy]) + f2 * (f[-2 * sz] + f[2 * sz]);
    const float planes = c0 * (f[-sx - sy] + f[-sx + sy] + f[sx - sy] + f[sx + sy]) +
                         c1 * (f[-sx - sz] + f[-sx + sz] + f[sx - sz] + f[sx + sz]) +
                         c2 * (f[-sy - sz] + f[-sy + sz] + f[sy - sz] + f[sy + sz]);
    const float g = centre * f[0] + axes + planes + data * (f[0] - start[j]);
    previous[j] = x[j];
    x[j] = std::clamp(f[0] - two_step * g, lower[j], upper[j]);
  }
}

// The step over free samples [begin, end) (run `r` holds `begin`), then its sums in sample order.
[[gnu::always_inline]] inline StepSums step_block(const Stencil& stencil, float two_step, float data,
                                                  const float* dense, FreeSamples& s, std::size_t r, std::size_t begin,
                                                  std::size_t end) {
  StepSums sums;
  for (std::size_t i = begin; i < end; ++r) {
    const Run& run = s.runs[r];
    const std::size_t offset = i - run.first, length = std::min(end, run.first + run.length) - i;
    const float* y = dense + run.voxel + static_cast<std::int64_t>(offset);
    if (r + 8 < s.runs.size()) {
      const float* ahead = dense + s.runs[r + 8].voxel;
      for (const std::int64_t d :
           {2 * stencil.sz, stencil.sz + stencil.sy, stencil.sz - stencil.sy, stencil.sz, 2 * stencil.sy})
        __builtin_prefetch(ahead + d);
    }
    gradient_step(stencil, two_step, data, y, &s.start[i], &s.lower[i], &s.upper[i], &s.x[i], &s.previous[i], length);
    for (std::size_t j = 0; j < length; ++j) {
      const float next = s.x[i + j], before = s.previous[i + j];
      sums.max_change = std::max(sums.max_change, double(std::abs(next - before)));
      sums.restart += double(y[j] - next) * double(next - before);
    }
    i += length;
  }
  return sums;
}

// AVX2 where the CPU has it (8 lanes instead of SSE2's 4). AVX2 alone has no FMA, so nothing is
// contracted and both copies round alike: `vector_units` off must give the same field bit for bit.
[[gnu::target("avx2")]] StepSums step_block_avx2(const Stencil& stencil, float two_step, float data, const float* dense,
                                                 FreeSamples& s, std::size_t r, std::size_t begin, std::size_t end) {
  return step_block(stencil, two_step, data, dense, s, r, begin, end);
}

StepSums step_block_baseline(const Stencil& stencil, float two_step, float data, const float* dense, FreeSamples& s,
                             std::size_t r, std::size_t begin, std::size_t end) {
  return step_block(stencil, two_step, data, dense, s, r, begin, end);
}

}  // namespace

ConstrainedImplicitReport solve_constrained_implicit(std::span<float> field, const MaskVolume& geometry,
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

  const double c_sum = c[0] + c[1] + c[2];
  Stencil stencil;
  double centre = 0;
  for (std::size_t a = 0; a < 3; ++a) {
    stencil.near[a] = static_cast<float>(-4 * c[a] * c[a] - 4 * c[a] * (c_sum - c[a]));
    stencil.far[a] = static_cast<float>(c[a] * c[a]);
    centre += 6 * c[a] * c[a] + 4 * c[a] * (c_sum - c[a]);
  }
  stencil.corner = {static_cast<float>(2 * c[0] * c[1]), static_cast<float>(2 * c[0] * c[2]),
                    static_cast<float>(2 * c[1] * c[2])};
  stencil.centre = static_cast<float>(centre);
  stencil.sx = stride[0];
  stencil.sy = stride[1];
  stencil.sz = stride[2];
  const auto laplacian = [&](const float* f) {
    double sum = 0;
    for (std::size_t a = 0; a < 3; ++a) sum += c[a] * (double(f[stride[a]]) + f[-stride[a]] - 2.0 * f[0]);
    return sum;
  };

  // The free samples (in the band, two samples from the grid's faces so that the stencil stays
  // inside), in voxel order, with their bounds: found plane by plane in parallel, then joined.
  ConstrainedImplicitReport report;
  float* const dense = field.data();
  const std::int64_t planes = std::max<std::int64_t>(0, dims[2] - 4);
  std::vector<FreeSamples> per_plane(static_cast<std::size_t>(planes));
  std::vector<std::size_t> constrained(per_plane.size(), 0);
  parallel_for(
      per_plane.size(),
      [&](std::size_t plane) {
        const std::int64_t k = std::int64_t(plane) + 2;
        FreeSamples& out = per_plane[plane];
        for (std::int64_t j = 2; j + 2 < dims[1]; ++j)
          for (std::int64_t i = 2; i + 2 < dims[0]; ++i) {
            const auto p = static_cast<std::int64_t>(geometry.index(i, j, k));
            const float f = dense[p];
            if (!(std::abs(f) < band)) continue;
            const std::int64_t along =
                std::array<std::int64_t, 3>{i, j, k}[static_cast<std::size_t>(kept.axis)] - kept.first;
            const bool on_kept = along >= 0 && along % kept.stride == 0 && along / kept.stride < kept.count;
            const std::size_t n = out.start.size();
            if (out.runs.empty() || out.runs.back().voxel + std::int64_t(out.runs.back().length) != p)
              out.runs.push_back({p, n, 0});
            ++out.runs.back().length;
            out.start.push_back(f);
            out.lower.push_back(on_kept && f > 0 ? margin : -kInf);
            out.upper.push_back(on_kept && f <= 0 ? -margin : kInf);
            constrained[plane] += on_kept;
          }
      },
      1);
  FreeSamples s;
  for (std::size_t plane = 0; plane < per_plane.size(); ++plane) {
    FreeSamples& part = per_plane[plane];
    for (Run run : part.runs) {
      run.first += s.start.size();
      s.runs.push_back(run);
    }
    s.start.insert(s.start.end(), part.start.begin(), part.start.end());
    s.lower.insert(s.lower.end(), part.lower.begin(), part.lower.end());
    s.upper.insert(s.upper.end(), part.upper.begin(), part.upper.end());
    report.constrained_samples += constrained[plane];
    part = {};
  }
  report.free_samples = s.start.size();
  if (s.runs.empty()) return report;
  const std::size_t n = s.start.size();
  const auto for_each_run_sample = [&](auto&& body) {
    for (const Run& run : s.runs)
      for (std::size_t j = 0; j < run.length; ++j) body(run.voxel + std::int64_t(j), run.first + j);
  };
  const auto band_energy = [&] {
    double e = 0;
    for_each_run_sample([&](std::int64_t q, std::size_t) { e += std::pow(laplacian(dense + q), 2); });
    return e;
  };

  // FISTA over the free samples: `x` the iterate, `previous` the one before; the dense field holds
  // the extrapolated point y the stencil reads (fixed samples hold f₀ throughout).
  s.x.resize(n);
  s.previous.resize(n);
  for_each_run_sample(
      [&](std::int64_t q, std::size_t i) { dense[q] = s.x[i] = std::clamp(dense[q], s.lower[i], s.upper[i]); });
  report.energy_before = band_energy();
  const double data = params.data_weight / std::pow(pixel_mm, 4);
  // ‖L‖ ≤ Σ 4cₐ, so 2 (Σ 4cₐ)² + 2w bounds the gradient's Lipschitz constant; the step is its inverse.
  const double l1 = 4 * (c[0] + c[1] + c[2]);
  const auto step = static_cast<float>(1.0 / (2 * l1 * l1 + 2 * data));
  const float two_step = 2 * step;
  const auto data_f = static_cast<float>(data);
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  // Per block, the run that holds its first sample.
  std::vector<std::size_t> block_run(blocks);
  for (std::size_t b = 0, r = 0; b < blocks; ++b) {
    while (s.runs[r].first + s.runs[r].length <= b * kBlock) ++r;
    block_run[b] = r;
  }
  const auto step_kernel =
      params.vector_units && __builtin_cpu_supports("avx2") ? step_block_avx2 : step_block_baseline;
  std::vector<StepSums> sums(blocks);
  double t = 1;
  bool momentum_step = false;  // whether this step starts from an extrapolated point
  for (int it = 0; it < params.max_iterations; ++it) {
    if (it % 16 == 0) progress.report("constrained implicit", double(it) / params.max_iterations);
    parallel_for(
        blocks,
        [&](std::size_t b) {
          sums[b] =
              step_kernel(stencil, two_step, data_f, dense, s, block_run[b], b * kBlock, std::min(n, (b + 1) * kBlock));
        },
        1);
    StepSums total;
    for (const StepSums& b : sums) {
      total.max_change = std::max(total.max_change, b.max_change);
      total.restart += b.restart;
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
    if (done) break;
    parallel_for(
        s.runs.size(),
        [&](std::size_t r) {
          const Run& run = s.runs[r];
          float* y = dense + run.voxel;
          const float* x = &s.x[run.first];
          const float* previous = &s.previous[run.first];
          if (r + 8 < s.runs.size()) __builtin_prefetch(dense + s.runs[r + 8].voxel, 1);
          for (std::size_t j = 0; j < run.length; ++j) y[j] = x[j] + momentum * (x[j] - previous[j]);
        },
        256);
  }
  for_each_run_sample([&](std::int64_t q, std::size_t i) { dense[q] = s.x[i]; });
  report.energy_after = band_energy();
  return report;
}

Mesh constrained_implicit_surface(const MaskVolume& volume, const ShapeInterpolationParams& interpolation,
                                  const ConstrainedImplicitParams& params, const Progress& progress) {
  const SliceStack stack(volume, interpolation);
  SampleField field = stack.field();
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
