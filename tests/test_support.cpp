#include "test_support.hpp"

#include <cmath>
#include <cstdlib>
#include <map>
#include <random>

#include "medmesh/parallel.hpp"

namespace medmesh::test {

#ifdef MEDMESH_TBB_SERIAL
// ThreadSanitizer build: one thread for parallel loops, as in the programs the tests start. (Other
// builds leave TBB's default alone, initialised on first use.)
const auto test_parallelism = parallelism_limit(1);
#endif

ErrorKind thrown_kind(const std::function<void()>& f, std::string* message) {
  try {
    f();
  } catch (const Error& e) {
    if (message) *message = e.what();
    return e.kind();
  }
  return ErrorKind::Internal;  // no test expects Internal, so "nothing thrown" fails the comparison
}

Mesh icosphere(double radius, int subdivisions, const Vec3& centre) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return midpoint[key] = static_cast<int>(v.size() - 1);
    };
    std::vector<std::array<int, 3>> next;
    for (auto [a, b, c] : f) {
      const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      next.push_back({a, ab, ca});
      next.push_back({b, bc, ab});
      next.push_back({c, ca, bc});
      next.push_back({ab, bc, ca});
    }
    f = std::move(next);
  }
  Mesh m;
  m.vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) m.vertices.row(i) = centre + radius * v[i];
  m.faces.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t i = 0; i < f.size(); ++i) m.faces.row(i) << f[i][0], f[i][1], f[i][2];
  return m;
}

Mesh grid_mesh(int n, double cell, const Vec3& origin) {
  Mesh m;
  m.vertices.resize((n + 1) * (n + 1), 3);
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) m.vertices.row(i * (n + 1) + j) = origin + cell * Vec3(j, i, 0);
  m.faces.resize(2 * n * n, 3);
  int f = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      m.faces.row(f++) << a, b, d;
      m.faces.row(f++) << a, d, c;
    }
  return m;
}

void add_normal_noise(Mesh& mesh, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  const Positions n = vertex_normals(mesh);
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) mesh.vertices.row(i) += noise(rng) * n.row(i);
}

MaskVolume ellipsoid_mask(const Vec3& semi_axes, double slice_mm, const Vec3& centre) {
  MaskVolume v;
  v.dims = {static_cast<std::int64_t>(std::ceil(2 * centre[0] / 0.5)),
            static_cast<std::int64_t>(std::ceil(2 * centre[1] / 0.5)),
            static_cast<std::int64_t>(std::ceil(2 * centre[2] / slice_mm))};
  v.voxel_to_world = Eigen::Vector4d(0.5, 0.5, slice_mm, 1).asDiagonal();
  v.voxel_to_world(2, 3) = 0.37;
  v.frame = WorldFrame::RAS;
  v.labels.resize(v.num_voxels());
  for (std::int64_t k = 0; k < v.dims[2]; ++k)
    for (std::int64_t j = 0; j < v.dims[1]; ++j)
      for (std::int64_t i = 0; i < v.dims[0]; ++i) {
        const Vec3 p = (v.voxel_to_world * Eigen::Vector4d(double(i), double(j), double(k), 1)).head<3>();
        v.labels[v.index(i, j, k)] = (p - centre).cwiseQuotient(semi_axes).squaredNorm() < 1.0;
      }
  return v;
}

double mean_ellipsoid_error(const Mesh& m, const Vec3& semi_axes, const Vec3& centre) {
  double sum = 0;
  for (Eigen::Index v = 0; v < m.vertices.rows(); ++v) {
    const Vec3 d = m.vertices.row(v).transpose() - centre;
    const double scale = 1.0 / d.cwiseQuotient(semi_axes).norm();  // surface point = centre + scale * d
    sum += std::abs(1.0 - scale) * d.norm();
  }
  return sum / double(m.vertices.rows());
}

std::optional<std::filesystem::path> shared_data_dir() {
  if (const char* env = std::getenv("MEDMESH_SHARED_DATA")) return std::filesystem::path(env);
  std::filesystem::path p = MEDMESH_SHARED_DATA_DIR;
  if (std::filesystem::is_directory(p / "real")) return p;
  return std::nullopt;
}

std::filesystem::path temp_dir() {
  static const std::filesystem::path root = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "medmesh-test-XXXXXX").string();
    std::filesystem::path p = mkdtemp(tmpl.data());
    static struct Cleanup {
      std::filesystem::path p;
      ~Cleanup() {
        std::error_code ec;
        std::filesystem::remove_all(p, ec);
      }
    } cleanup{p};
    return p;
  }();
  static int counter = 0;
  auto dir = root / std::to_string(counter++);
  std::filesystem::create_directories(dir);
  return dir;
}

Vec3 solid_centroid(const Mesh& mesh) {
  Vec3 sum = Vec3::Zero();
  double volume = 0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
               c = mesh.vertices.row(mesh.faces(f, 2));
    const double v = a.dot(b.cross(c)) / 6.0;
    volume += v;
    sum += v * (a + b + c) / 4.0;
  }
  return sum / volume;
}

}  // namespace medmesh::test
