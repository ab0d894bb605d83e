// Every-k-th-slice subsampling and slice-by-slice contour noise (see slice_subsample.hpp).
// Defaults: no noise; wiggle wavelengths 8-30 mm, six plane waves per slice.
#include "medmesh/synth/slice_subsample.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"
#include "medmesh/synth/random.hpp"

namespace medmesh::synth {
namespace {

void check_axis(int axis) {
  if (axis < 0 || axis > 2) throw Error(ErrorKind::InvalidArgument, "slice axis must be 0, 1 or 2");
}

// The two in-slice axes, ascending.
std::array<int, 2> in_slice_axes(int axis) {
  return axis == 0 ? std::array<int, 2>{1, 2} : axis == 1 ? std::array<int, 2>{0, 2} : std::array<int, 2>{0, 1};
}

}  // namespace

MaskVolume keep_every_kth_slice(const MaskVolume& hr, int axis, int k) {
  check_axis(axis);
  if (k < 1) throw Error(ErrorKind::InvalidArgument, "slice step k must be at least 1, got " + std::to_string(k));
  if (hr.labels.size() != hr.num_voxels() || hr.num_voxels() == 0)
    throw Error(ErrorKind::InvalidArgument, "high-resolution mask has no voxels");
  MaskVolume coarse;
  coarse.frame = hr.frame;
  coarse.source_type = VoxelType::UInt8;
  coarse.dims = hr.dims;
  coarse.dims[axis] = (hr.dims[axis] - 1 + k - 1) / k + 1;
  coarse.voxel_to_world = hr.voxel_to_world;
  coarse.voxel_to_world.block<3, 1>(0, axis) *= static_cast<double>(k);
  coarse.labels.assign(coarse.num_voxels(), 0);
  parallel_for(
      static_cast<std::size_t>(coarse.dims[2]),
      [&](std::size_t kz) {
        std::array<std::int64_t, 3> c{0, 0, static_cast<std::int64_t>(kz)};
        for (c[1] = 0; c[1] < coarse.dims[1]; ++c[1])
          for (c[0] = 0; c[0] < coarse.dims[0]; ++c[0]) {
            std::array<std::int64_t, 3> h = c;
            h[axis] *= k;
            if (h[axis] >= hr.dims[axis]) continue;
            coarse.labels[coarse.index(c[0], c[1], c[2])] = hr.at(h[0], h[1], h[2]) != 0 ? 1 : 0;
          }
      },
      1);
  return coarse;
}

std::size_t add_slice_boundary_noise(MaskVolume& mask, int axis, const SliceNoiseParams& params) {
  check_axis(axis);
  if (!(params.amplitude_voxels >= 0.0) || !std::isfinite(params.amplitude_voxels))
    throw Error(ErrorKind::InvalidArgument, "boundary noise amplitude must be >= 0 voxels");
  if (params.amplitude_voxels == 0.0) return 0;
  if (params.waves < 1 || !(params.min_wavelength_mm > 0.0) || params.max_wavelength_mm < params.min_wavelength_mm)
    throw Error(ErrorKind::InvalidArgument, "boundary noise needs >= 1 wave and 0 < min <= max wavelength");
  const auto [ua, va] = in_slice_axes(axis);
  const std::int64_t nu = mask.dims[ua], nv = mask.dims[va];
  const Eigen::Vector3d spacing = mask.spacing();
  const double su = spacing[ua], sv = spacing[va];
  const int window = static_cast<int>(std::ceil(params.amplitude_voxels)) + 1;
  std::atomic<std::size_t> flipped{0};

  parallel_for(
      static_cast<std::size_t>(mask.dims[axis]),
      [&](std::size_t s) {
        auto voxel = [&](std::int64_t u, std::int64_t v) {
          std::array<std::int64_t, 3> c{};
          c[axis] = static_cast<std::int64_t>(s);
          c[ua] = u;
          c[va] = v;
          return mask.index(c[0], c[1], c[2]);
        };
        std::vector<std::uint8_t> slice(static_cast<std::size_t>(nu * nv));
        bool any = false;
        for (std::int64_t v = 0; v < nv; ++v)
          for (std::int64_t u = 0; u < nu; ++u) {
            const bool inside = mask.labels[voxel(u, v)] != 0;
            slice[static_cast<std::size_t>(u + nu * v)] = inside;
            any |= inside;
          }
        if (!any) return;
        // This slice's contour displacement field (voxels): plane waves in in-slice mm.
        Rng rng = Rng::derived(params.seed, s);
        std::vector<std::array<double, 4>> waves;  // ku, kv, phase, weight
        double total = 0.0;
        for (int w = 0; w < params.waves; ++w) {
          const double angle = rng.uniform(0.0, 2.0 * 3.14159265358979323846);
          const double wavelength = rng.uniform(params.min_wavelength_mm, params.max_wavelength_mm);
          const double kk = 2.0 * 3.14159265358979323846 / wavelength;
          waves.push_back(
              {kk * std::cos(angle), kk * std::sin(angle), rng.uniform(0.0, 6.283185307179586), rng.uniform(0.5, 1.0)});
          total += waves.back()[3];
        }
        std::size_t local_flips = 0;
        for (std::int64_t v = 0; v < nv; ++v)
          for (std::int64_t u = 0; u < nu; ++u) {
            const bool inside = slice[static_cast<std::size_t>(u + nu * v)] != 0;
            double best2 = std::numeric_limits<double>::infinity();
            for (std::int64_t dv = -window; dv <= window; ++dv)
              for (std::int64_t du = -window; du <= window; ++du) {
                const std::int64_t uu = u + du, vv = v + dv;
                // Outside the grid counts as background.
                const bool other = uu < 0 || vv < 0 || uu >= nu || vv >= nv
                                       ? false
                                       : slice[static_cast<std::size_t>(uu + nu * vv)] != 0;
                if (other != inside) best2 = std::min(best2, static_cast<double>(du * du + dv * dv));
              }
            if (!std::isfinite(best2)) continue;  // farther than any displacement reaches
            const double d = std::sqrt(best2) - 0.5;
            const double signed_distance = inside ? -d : d;
            double n = 0.0;
            for (const auto& w : waves)
              n += w[3] * std::cos(w[0] * su * static_cast<double>(u) + w[1] * sv * static_cast<double>(v) + w[2]);
            n *= params.amplitude_voxels / total;
            const bool now_inside = signed_distance < n;
            if (now_inside != inside) {
              mask.labels[voxel(u, v)] = now_inside ? 1 : 0;
              ++local_flips;
            }
          }
        flipped += local_flips;
      },
      1);
  return flipped.load();
}

}  // namespace medmesh::synth
