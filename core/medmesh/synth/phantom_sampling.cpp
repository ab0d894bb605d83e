// Grid sampling and zero-set projection of phantoms (see phantom_sampling.hpp); the projection
// defaults (3 Newton steps, displacement capped at 0.5 mm) keep vertices within one grid cell.
#include "medmesh/synth/phantom_sampling.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::synth {

MaskVolume grid_around(const Box& box, double spacing, double margin_mm) {
  if (!(spacing > 0.0) || !std::isfinite(spacing))
    throw Error(ErrorKind::InvalidArgument, "grid spacing must be a positive number of mm");
  if (!(box.max.array() >= box.min.array()).all())
    throw Error(ErrorKind::InvalidArgument, "empty phantom bounding box");
  const double margin = std::max(margin_mm, spacing);
  MaskVolume grid;
  grid.frame = WorldFrame::RAS;
  grid.voxel_to_world.setIdentity();
  for (int i = 0; i < 3; ++i) {
    const double extent = box.max[i] - box.min[i] + 2.0 * margin;
    grid.dims[i] = static_cast<std::int64_t>(std::ceil(extent / spacing)) + 1;
    grid.voxel_to_world(i, i) = spacing;
    // Centre the grid on the box so that the margin is the same on both sides.
    grid.voxel_to_world(i, 3) = 0.5 * (box.min[i] + box.max[i]) - 0.5 * spacing * static_cast<double>(grid.dims[i] - 1);
  }
  return grid;
}

std::vector<float> sample_phantom(const Phantom& phantom, const MaskVolume& grid) {
  const auto [nx, ny, nz] = grid.dims;
  std::vector<float> field(static_cast<std::size_t>(nx * ny * nz));
  const Eigen::Matrix3d linear = grid.voxel_to_world.topLeftCorner<3, 3>();
  const Vec3 origin = grid.voxel_to_world.topRightCorner<3, 1>();
  parallel_for(
      static_cast<std::size_t>(nz),
      [&](std::size_t k) {
        const auto kk = static_cast<std::int64_t>(k);
        for (std::int64_t j = 0; j < ny; ++j)
          for (std::int64_t i = 0; i < nx; ++i) {
            const Vec3 p =
                origin + linear * Vec3(static_cast<double>(i), static_cast<double>(j), static_cast<double>(kk));
            field[grid.index(i, j, kk)] = static_cast<float>(phantom.eval(p));
          }
      },
      1);
  return field;
}

Box tight_bounds(const Phantom& phantom, double step) {
  if (!(step > 0.0)) throw Error(ErrorKind::InvalidArgument, "tight_bounds: step must be positive");
  const Box loose = phantom.bounds();
  const MaskVolume grid = grid_around(loose, step, step);
  const std::vector<float> field = sample_phantom(phantom, grid);
  Box box{Vec3::Constant(std::numeric_limits<double>::infinity()),
          Vec3::Constant(-std::numeric_limits<double>::infinity())};
  for (std::int64_t k = 0; k < grid.dims[2]; ++k)
    for (std::int64_t j = 0; j < grid.dims[1]; ++j)
      for (std::int64_t i = 0; i < grid.dims[0]; ++i) {
        if (field[grid.index(i, j, k)] >= 1.5 * step) continue;
        const Vec3 p = (grid.voxel_to_world * Eigen::Vector4d(double(i), double(j), double(k), 1.0)).head<3>();
        box.min = box.min.cwiseMin(p);
        box.max = box.max.cwiseMax(p);
      }
  if (!(box.max.array() >= box.min.array()).all())
    throw Error(ErrorKind::Unusable, std::string("phantom ") + to_string(phantom.kind()) + " has no inside region");
  box.min = (box.min - Vec3::Constant(step)).cwiseMax(loose.min);
  box.max = (box.max + Vec3::Constant(step)).cwiseMin(loose.max);
  return box;
}

double project_to_zero_set(Mesh& mesh, const Phantom& phantom, const ZeroSetProjection& params) {
  std::vector<double> moved(mesh.num_vertices(), 0.0);
  parallel_for(
      mesh.num_vertices(),
      [&](std::size_t v) {
        const Vec3 start = mesh.vertices.row(static_cast<Eigen::Index>(v)).transpose();
        Vec3 p = start;
        for (int it = 0; it < params.iterations; ++it) {
          const double f = phantom.eval(p);
          const Vec3 g = phantom_gradient(phantom, p);
          const double g2 = g.squaredNorm();
          if (g2 < 1e-12 || std::abs(f) < 1e-7) break;
          p -= (f / g2) * g;
        }
        const Vec3 step = p - start;
        const double length = step.norm();
        // A longer step means the gradient flow left the local sheet (near a crease or a thin
        // gap): keep the interpolated MC vertex there instead of tearing the mesh.
        if (length > params.max_displacement) return;
        mesh.vertices.row(static_cast<Eigen::Index>(v)) = p.transpose();
        moved[v] = length;
      },
      256);
  double largest = 0.0;
  for (double d : moved) largest = std::max(largest, d);
  return largest;
}

}  // namespace medmesh::synth
