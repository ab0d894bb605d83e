// Felzenszwalb–Huttenlocher exact squared EDT (2012, Algorithm 1 "DT(f)" per axis, with sample
// positions in mm so anisotropic pixels are exact). Written by hand: the Debian options (ITK,
// scipy) would add a heavy dependency for a 40-line routine.
#include "medmesh/volume/distance_transform.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "medmesh/error.hpp"

namespace medmesh::volume {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// d[p] = min_q f[q] + (spacing (p - q))^2 over the n samples at stride `stride`. Infinite samples
// take no part in the envelope, so a line without features stays infinite.
struct Envelope {
  std::vector<double> f, z, out;
  std::vector<std::int64_t> v;

  void run(double* data, std::int64_t n, std::int64_t stride, double spacing) {
    f.resize(static_cast<std::size_t>(n));
    out.resize(static_cast<std::size_t>(n));
    v.resize(static_cast<std::size_t>(n));
    z.resize(static_cast<std::size_t>(n) + 1);
    for (std::int64_t q = 0; q < n; ++q) f[q] = data[q * stride];
    std::int64_t k = -1;
    for (std::int64_t q = 0; q < n; ++q) {
      if (!std::isfinite(f[q])) continue;
      const double xq = q * spacing;
      double s = -kInf;
      while (k >= 0) {
        const double xv = v[k] * spacing;
        s = ((f[q] + xq * xq) - (f[v[k]] + xv * xv)) / (2 * (xq - xv));
        if (s > z[k]) break;
        --k;
      }
      ++k;
      v[k] = q;
      z[k] = k == 0 ? -kInf : s;
      z[k + 1] = kInf;
    }
    if (k < 0) {
      for (std::int64_t p = 0; p < n; ++p) data[p * stride] = kInf;
      return;
    }
    std::int64_t j = 0;
    for (std::int64_t p = 0; p < n; ++p) {
      const double xp = p * spacing;
      while (z[j + 1] < xp) ++j;
      const double dx = xp - v[j] * spacing;
      out[p] = f[v[j]] + dx * dx;
    }
    for (std::int64_t p = 0; p < n; ++p) data[p * stride] = out[p];
  }
};

}  // namespace

std::vector<double> squared_distance_transform_2d(std::span<const std::uint8_t> feature, std::int64_t nx,
                                                  std::int64_t ny, double sx, double sy) {
  if (nx <= 0 || ny <= 0 || feature.size() != static_cast<std::size_t>(nx * ny))
    throw Error(ErrorKind::InvalidArgument, "distance transform: image size mismatch");
  if (!(sx > 0) || !(sy > 0)) throw Error(ErrorKind::InvalidArgument, "distance transform: spacing must be positive");
  std::vector<double> d(feature.size());
  for (std::size_t n = 0; n < d.size(); ++n) d[n] = feature[n] ? 0.0 : kInf;
  Envelope env;
  for (std::int64_t y = 0; y < ny; ++y) env.run(d.data() + y * nx, nx, 1, sx);
  for (std::int64_t x = 0; x < nx; ++x) env.run(d.data() + x, ny, nx, sy);
  return d;
}

std::vector<float> signed_distance_2d(std::span<const std::uint8_t> inside, std::int64_t nx, std::int64_t ny, double sx,
                                      double sy, double clamp) {
  std::vector<std::uint8_t> outside(inside.size());
  for (std::size_t n = 0; n < inside.size(); ++n) outside[n] = inside[n] ? 0 : 1;
  const std::vector<double> to_inside = squared_distance_transform_2d(inside, nx, ny, sx, sy);
  const std::vector<double> to_outside = squared_distance_transform_2d(outside, nx, ny, sx, sy);
  std::vector<float> sdf(inside.size());
  for (std::size_t n = 0; n < sdf.size(); ++n) {
    const double d = inside[n] ? std::sqrt(to_outside[n]) : -std::sqrt(to_inside[n]);
    sdf[n] = static_cast<float>(std::clamp(d, -clamp, clamp));
  }
  return sdf;
}

}  // namespace medmesh::volume
