// Area-uniform surface samples (Metro-style sampling beyond vertices; docs/algorithms.md, "Metrics").
// Face by cumulative area, point by the sqrt barycentric map (Osada et al. 2002).
#include "medmesh/metrics/surface_sampling.hpp"

#include <algorithm>
#include <random>
#include <vector>

#include "medmesh/error.hpp"

namespace medmesh::metrics {

namespace {
// std::uniform_real_distribution is implementation-defined; this mapping is the same everywhere.
double unit_uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
}  // namespace

Positions sample_surface(const Mesh& mesh, std::size_t count, std::uint64_t seed) {
  Positions samples(static_cast<Eigen::Index>(count), 3);
  if (count == 0) return samples;
  const Eigen::VectorXd area = face_areas(mesh);
  std::vector<double> cumulative(area.size());
  double total = 0;
  for (Eigen::Index f = 0; f < area.size(); ++f) cumulative[f] = total += area(f);
  if (!(total > 0)) throw Error(ErrorKind::Unusable, "cannot sample a surface of zero area");

  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < count; ++i) {
    const double target = unit_uniform(rng) * total;
    const auto it = std::upper_bound(cumulative.begin(), cumulative.end(), target);
    const auto f = std::min<std::ptrdiff_t>(it - cumulative.begin(), area.size() - 1);
    const double s = std::sqrt(unit_uniform(rng));
    const double t = unit_uniform(rng);
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0));
    const Vec3 b = mesh.vertices.row(mesh.faces(f, 1));
    const Vec3 c = mesh.vertices.row(mesh.faces(f, 2));
    samples.row(static_cast<Eigen::Index>(i)) = (1 - s) * a + s * (1 - t) * b + s * t * c;
  }
  return samples;
}

}  // namespace medmesh::metrics
