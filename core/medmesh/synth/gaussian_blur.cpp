// Separable Gaussian blur of a binary indicator (see gaussian_blur.hpp); truncation at 3 sigma,
// zero padding, so blurred values near the grid border are not inflated.
#include "medmesh/synth/gaussian_blur.hpp"

#include <cmath>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::synth {

std::vector<float> gaussian_blur_indicator(const MaskVolume& mask, double sigma_voxels) {
  if (!(sigma_voxels > 0.0) || sigma_voxels > 10.0)
    throw Error(ErrorKind::InvalidArgument, "blur sigma must be in (0, 10] voxels");
  if (mask.labels.size() != mask.num_voxels())
    throw Error(ErrorKind::InvalidArgument, "mask labels do not match its dimensions");
  const int radius = static_cast<int>(std::ceil(3.0 * sigma_voxels));
  std::vector<double> kernel(static_cast<std::size_t>(2 * radius + 1));
  double sum = 0.0;
  for (int t = -radius; t <= radius; ++t)
    sum += kernel[static_cast<std::size_t>(t + radius)] = std::exp(-0.5 * t * t / (sigma_voxels * sigma_voxels));
  for (double& w : kernel) w /= sum;

  std::vector<float> field(mask.num_voxels());
  for (std::size_t i = 0; i < field.size(); ++i) field[i] = mask.labels[i] != 0 ? 1.0f : 0.0f;
  const std::int64_t n0 = mask.dims[0], n1 = mask.dims[1];
  const std::int64_t strides[3] = {1, n0, n0 * n1};
  for (int axis = 0; axis < 3; ++axis) {
    const std::int64_t n = mask.dims[axis], stride = strides[axis];
    const std::size_t lines = mask.num_voxels() / static_cast<std::size_t>(n);
    parallel_for(
        lines,
        [&](std::size_t line) {
          const auto l = static_cast<std::int64_t>(line);
          // First voxel of the line: the line index enumerates the other two axes.
          const std::int64_t base = axis == 0 ? l * n0 : axis == 1 ? (l % n0) + (l / n0) * n0 * n1 : l;
          std::vector<float> in(static_cast<std::size_t>(n));
          for (std::int64_t t = 0; t < n; ++t)
            in[static_cast<std::size_t>(t)] = field[static_cast<std::size_t>(base + t * stride)];
          for (std::int64_t t = 0; t < n; ++t) {
            double acc = 0.0;
            for (int d = -radius; d <= radius; ++d) {
              const std::int64_t s = t + d;
              if (s >= 0 && s < n)
                acc += kernel[static_cast<std::size_t>(d + radius)] * in[static_cast<std::size_t>(s)];
            }
            field[static_cast<std::size_t>(base + t * stride)] = static_cast<float>(acc);
          }
        },
        64);
  }
  return field;
}

}  // namespace medmesh::synth
