// Grid and mask recovery from a Marching Cubes mesh. Written by hand: it is lattice fitting
// specific to MC's edge-midpoint vertices, which no Debian library offers.
#include "medmesh/reconstruction/mc_grid_recovery.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>
#include <unordered_map>
#include <vector>

#include <Eigen/Dense>

namespace medmesh::reconstruction {
namespace {

using Key = std::array<std::int64_t, 3>;
struct KeyHash {
  std::size_t operator()(const Key& k) const noexcept {
    const auto u = [](std::int64_t v) { return static_cast<std::uint64_t>(v); };
    return static_cast<std::size_t>(u(k[0]) * 73856093u ^ u(k[1]) * 19349663u ^ u(k[2]) * 83492791u);
  }
};

const Vec3 kHalfSpace = Vec3(0.8017, 0.5345, 0.2673).normalized();  // no lattice vector is orthogonal to it

struct EdgeCluster {
  Vec3 centre;
  double weight = 0;
};

// The most frequent mesh edge vectors (up to sign), each the mean of the vectors within one cell
// of its own: MC meshes have a few dozen distinct edge vectors, all lattice vectors of the grid.
std::vector<EdgeCluster> frequent_edge_vectors(const Mesh& mesh, double cell, std::size_t count) {
  std::unordered_map<Key, std::pair<Vec3, double>, KeyHash> cells;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    for (int e = 0; e < 3; ++e) {
      Vec3 d = mesh.vertices.row(mesh.faces(f, (e + 1) % 3)) - mesh.vertices.row(mesh.faces(f, e));
      if (d.dot(kHalfSpace) < 0) d = -d;
      const Key key{std::llround(d[0] / cell), std::llround(d[1] / cell), std::llround(d[2] / cell)};
      auto& [sum, n] = cells.try_emplace(key, Vec3::Zero(), 0.0).first->second;
      sum += d;
      n += 1;
    }
  std::vector<std::pair<Key, double>> by_count;
  by_count.reserve(cells.size());
  for (const auto& [key, value] : cells) by_count.emplace_back(key, value.second);
  std::sort(by_count.begin(), by_count.end(), [](const auto& a, const auto& b) {
    return a.second != b.second ? a.second > b.second : a.first < b.first;
  });
  std::vector<EdgeCluster> clusters;
  for (const auto& [key, n] : by_count) {
    if (clusters.size() == count) break;
    if (!cells.contains(key)) continue;  // merged into a more frequent neighbour
    Vec3 sum = Vec3::Zero();
    double weight = 0;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells.find({key[0] + dx, key[1] + dy, key[2] + dz});
          if (it == cells.end()) continue;
          sum += it->second.first;
          weight += it->second.second;
          cells.erase(it);
        }
    clusters.push_back({sum / weight, weight});
  }
  return clusters;
}

// Doubled voxel coordinates 2x rounded, when x is within `tolerance` of a multiple of 0.5.
std::optional<Eigen::Vector3i> half_voxel_coordinates(const Vec3& x, double tolerance) {
  Eigen::Vector3i doubled;
  for (int a = 0; a < 3; ++a) {
    const double twice = 2 * x[a];
    if (!(std::abs(twice) < 1e9)) return std::nullopt;  // also NaN; the cast below is then defined
    // Round half away from zero by truncation: std::round is a library call on baseline x86-64,
    // and this loop runs for every candidate grid.
    const int r = static_cast<int>(twice + (twice < 0 ? -0.5 : 0.5));
    if (std::abs(twice - r) > 2 * tolerance) return std::nullopt;
    doubled[a] = r;
  }
  return doubled;
}

int odd_count(const Eigen::Vector3i& doubled) { return (doubled[0] & 1) + (doubled[1] & 1) + (doubled[2] & 1); }

// One representative of the 48 bases of a grid that differ by axis order and direction: column c
// the one most along world axis c, pointing its way, as scanners' grids usually are; so a mask's
// MC mesh recovers the mask's own axes, and the same surface tessellated the same way.
Eigen::Matrix3d canonical_axes(const Eigen::Matrix3d& axes) {
  std::array<int, 3> order{0, 1, 2}, best = order;
  double best_alignment = -1;
  do {
    double alignment = 0;
    for (int c = 0; c < 3; ++c) alignment += std::abs(axes(c, order[c])) / axes.col(order[c]).norm();
    if (alignment > best_alignment + 1e-9) {
      best_alignment = alignment;
      best = order;
    }
  } while (std::next_permutation(order.begin(), order.end()));
  Eigen::Matrix3d out;
  for (int c = 0; c < 3; ++c) out.col(c) = axes(c, best[c]) < 0 ? Vec3(-axes.col(best[c])) : Vec3(axes.col(best[c]));
  return out;
}

// Candidate grid axes (columns) under which the frequent edge vectors are MC edge vectors:
// half-voxel coordinates of at most one voxel, with zero or two half components. Ranked by the
// edges they explain, then by cell volume (finer bases explain a subset of the edge types too,
// while the true grid's lattice holds every one of them), then by orthogonality defect
// Π|axis| / volume: integer shears of the true grid span the same cells and can pass every test
// but the mask's, and scanners' grids are orthogonal or nearly so. Several candidates come back
// for the vertices to decide.
std::vector<Eigen::Matrix3d> lattice_axes(const std::vector<EdgeCluster>& clusters, double tolerance,
                                          std::size_t count) {
  std::vector<Vec3> candidates;
  candidates.reserve(clusters.size() * clusters.size());
  for (const EdgeCluster& c : clusters) candidates.push_back(c.centre);
  for (std::size_t i = 0; i < clusters.size(); ++i)
    for (std::size_t j = i + 1; j < clusters.size(); ++j) {
      candidates.push_back(clusters[i].centre + clusters[j].centre);
      candidates.push_back(clusters[i].centre - clusters[j].centre);
    }
  double scale = 0;
  for (const EdgeCluster& c : clusters) scale = std::max(scale, c.centre.norm());
  const double min_det = 1e-6 * scale * scale * scale;
  struct Ranked {
    double score;
    long long log_volume;  // per mille: volumes equal within noise compare equal
    double defect;
    Eigen::Matrix3d axes;
  };
  std::vector<Ranked> ranked;
  for (std::size_t a = 0; a < candidates.size(); ++a)
    for (std::size_t b = a + 1; b < candidates.size(); ++b)
      for (std::size_t c = b + 1; c < candidates.size(); ++c) {
        Eigen::Matrix3d basis;
        basis << candidates[a], candidates[b], candidates[c];
        const double det = std::abs(basis.determinant());
        if (!(det > min_det)) continue;
        const Eigen::Matrix3d inverse = basis.inverse();
        double score = 0;
        for (const EdgeCluster& cluster : clusters) {
          const auto doubled = half_voxel_coordinates(inverse * cluster.centre, tolerance);
          if (!doubled || doubled->cwiseAbs().maxCoeff() > 2 || doubled->isZero() || odd_count(*doubled) % 2) continue;
          score += cluster.weight;
        }
        if (score > 0)
          ranked.push_back({score, std::llround(1000 * std::log(det)),
                            basis.col(0).norm() * basis.col(1).norm() * basis.col(2).norm() / det, basis});
      }
  // Each grid appears as up to 48 signed permutations of its axes: the best few hundred hold the
  // `count` distinct grids wanted.
  const auto better = [](const Ranked& x, const Ranked& y) {
    return std::tuple(-x.score, -x.log_volume, x.defect) < std::tuple(-y.score, -y.log_volume, y.defect);
  };
  const std::size_t keep = std::min<std::size_t>(ranked.size(), 64 * count);
  std::partial_sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(keep), ranked.end(), better);
  std::vector<Eigen::Matrix3d> out;
  for (std::size_t r = 0; r < keep && out.size() < count; ++r) {
    const Eigen::Matrix3d axes = canonical_axes(ranked[r].axes);
    const bool seen = std::any_of(out.begin(), out.end(), [&](const Eigen::Matrix3d& other) {
      return (other - axes).cwiseAbs().maxCoeff() < tolerance * 0.1 * scale;
    });
    if (!seen) out.push_back(axes);
  }
  return out;
}

constexpr const char* kNotOnGrid = "its vertices are not all edge midpoints of one voxel grid";

struct LatticeVertices {
  std::vector<Eigen::Vector3i> doubled;  // per vertex: doubled voxel coordinates, exactly one odd
  Eigen::Matrix3d axes;
  Vec3 origin;
};

// Each vertex's edge midpoint relative to vertex 0, then axes and origin refit by least squares
// over all vertices (v = origin + axes * t), and every vertex checked within tolerance.
std::optional<LatticeVertices> fit_vertices(const Mesh& mesh, const Eigen::Matrix3d& axes, double tolerance,
                                            std::string& reason) {
  const Eigen::Index n = mesh.vertices.rows();
  const Eigen::Matrix3d inverse = axes.inverse();
  const Vec3 v0 = mesh.vertices.row(0).transpose();
  LatticeVertices out;
  for (int axis = 0; axis < 3; ++axis) {  // the edge axis of vertex 0
    out.doubled.clear();
    for (Eigen::Index v = 0; v < n; ++v) {
      const Vec3 x = inverse * (mesh.vertices.row(v).transpose() - v0) + 0.5 * Vec3::Unit(axis);
      const auto doubled = half_voxel_coordinates(x, tolerance);
      if (!doubled || odd_count(*doubled) != 1) break;
      out.doubled.push_back(*doubled);
    }
    if (static_cast<Eigen::Index>(out.doubled.size()) == n) break;
  }
  if (static_cast<Eigen::Index>(out.doubled.size()) != n) {
    reason = kNotOnGrid;
    return std::nullopt;
  }
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 3> rhs = Eigen::Matrix<double, 4, 3>::Zero();
  for (Eigen::Index v = 0; v < n; ++v) {
    const Eigen::Vector4d row(0.5 * out.doubled[v][0], 0.5 * out.doubled[v][1], 0.5 * out.doubled[v][2], 1.0);
    normal += row * row.transpose();
    rhs += row * mesh.vertices.row(v);
  }
  const Eigen::Matrix<double, 4, 3> solution = normal.ldlt().solve(rhs);
  out.axes = solution.topRows<3>().transpose();
  out.origin = solution.row(3).transpose();
  if (!out.axes.allFinite() || std::abs(out.axes.determinant()) < 1e-12) {
    reason = "its vertices do not span a voxel grid";
    return std::nullopt;
  }
  const Eigen::Matrix3d refined_inverse = out.axes.inverse();
  for (Eigen::Index v = 0; v < n; ++v) {
    const Vec3 x = refined_inverse * (mesh.vertices.row(v).transpose() - out.origin);
    if ((2 * x - out.doubled[v].cast<double>()).cwiseAbs().maxCoeff() > 2 * tolerance) {
      reason = kNotOnGrid;
      return std::nullopt;
    }
  }
  return out;
}

int edge_axis(const Eigen::Vector3i& doubled) { return (doubled[0] & 1) ? 0 : (doubled[1] & 1) ? 1 : 2; }

// Voxel (in the recovered mask) on the lower side of a vertex's edge.
std::array<std::int64_t, 3> lower_voxel(const Eigen::Vector3i& doubled, const std::array<std::int64_t, 3>& offset) {
  std::array<std::int64_t, 3> voxel;
  for (int a = 0; a < 3; ++a) voxel[a] = ((doubled[a] - (doubled[a] & 1)) >> 1) + offset[a];
  return voxel;
}

// The mask behind the mesh if `axes` is its grid, with every check of the header's contract.
std::optional<MaskVolume> recover_on_axes(const Mesh& mesh, const Eigen::Matrix3d& axes,
                                          const GridRecoveryParams& params, std::string& reason) {
  const auto fit = fit_vertices(mesh, axes, params.tolerance_voxels, reason);
  if (!fit) return std::nullopt;

  // Voxel bounds of both ends of every vertex's edge, one empty voxel of margin around them.
  Eigen::Vector3i lo = Eigen::Vector3i::Constant(INT32_MAX), hi = Eigen::Vector3i::Constant(INT32_MIN);
  for (const Eigen::Vector3i& d : fit->doubled)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], (d[a] - (d[a] & 1)) >> 1);
      hi[a] = std::max(hi[a], (d[a] + (d[a] & 1)) >> 1);
    }
  MaskVolume mask;
  std::array<std::int64_t, 3> offset;
  double voxels = 1;
  for (int a = 0; a < 3; ++a) {
    mask.dims[a] = std::int64_t(hi[a]) - lo[a] + 3;
    offset[a] = 1 - std::int64_t(lo[a]);
    voxels *= double(mask.dims[a]);
  }
  if (voxels > double(params.max_voxels)) {
    reason = "its voxel grid would have " + std::to_string(std::llround(voxels)) + " voxels, over the limit of " +
             std::to_string(params.max_voxels);
    return std::nullopt;
  }

  // Crossing parity along the first axis: a closed surface crosses each grid line an even number
  // of times, and the voxels between the 1st and 2nd, 3rd and 4th, … crossings are inside.
  std::vector<std::array<std::int64_t, 3>> crossings;  // (k, j, lower i) of the first-axis vertices
  for (const Eigen::Vector3i& d : fit->doubled)
    if (edge_axis(d) == 0) {
      const auto voxel = lower_voxel(d, offset);
      crossings.push_back({voxel[2], voxel[1], voxel[0]});
    }
  std::sort(crossings.begin(), crossings.end());
  mask.labels.assign(mask.num_voxels(), 0);
  for (std::size_t c = 0; c < crossings.size(); c += 2) {
    const auto& enter = crossings[c];
    if (c + 1 == crossings.size() || crossings[c + 1][0] != enter[0] || crossings[c + 1][1] != enter[1]) {
      reason = "it is not closed along the voxel grid's lines";
      return std::nullopt;
    }
    for (std::int64_t i = enter[2] + 1; i <= crossings[c + 1][2]; ++i)
      mask.labels[mask.index(i, enter[1], enter[0])] = 1;
  }

  // MC of the mask has a vertex on exactly its crossing edges: those must be the mesh's vertices.
  std::size_t crossing_edges = 0;
  for (std::int64_t k = 0; k < mask.dims[2]; ++k)
    for (std::int64_t j = 0; j < mask.dims[1]; ++j)
      for (std::int64_t i = 0; i < mask.dims[0]; ++i) {
        const std::int32_t here = mask.at(i, j, k);
        crossing_edges += (i + 1 < mask.dims[0] && mask.at(i + 1, j, k) != here) +
                          (j + 1 < mask.dims[1] && mask.at(i, j + 1, k) != here) +
                          (k + 1 < mask.dims[2] && mask.at(i, j, k + 1) != here);
      }
  bool all_on_crossings = crossing_edges == fit->doubled.size();
  for (std::size_t v = 0; all_on_crossings && v < fit->doubled.size(); ++v) {
    const auto voxel = lower_voxel(fit->doubled[v], offset);
    auto upper = voxel;
    upper[edge_axis(fit->doubled[v])] += 1;
    all_on_crossings = mask.at(voxel[0], voxel[1], voxel[2]) != mask.at(upper[0], upper[1], upper[2]);
  }
  if (!all_on_crossings) {
    reason = "Marching Cubes of the mask its vertices imply does not reproduce them";
    return std::nullopt;
  }

  mask.voxel_to_world.setIdentity();
  mask.voxel_to_world.topLeftCorner<3, 3>() = fit->axes;
  const Vec3 first_voxel(-double(offset[0]), -double(offset[1]), -double(offset[2]));
  mask.voxel_to_world.topRightCorner<3, 1>() = fit->origin + fit->axes * first_voxel;
  mask.frame = mesh.frame;
  mask.source_type = VoxelType::UInt8;
  return mask;
}

}  // namespace

GridRecovery recover_marching_cubes_grid(const Mesh& mesh, const GridRecoveryParams& params) {
  GridRecovery out;
  if (mesh.faces.rows() < 8 || !mesh.vertices.allFinite()) {
    out.reason = "too few faces or non-finite vertices for a Marching Cubes surface";
    return out;
  }
  const double cell = 0.1 * mean_edge_length(mesh);
  if (!(cell > 0) || !std::isfinite(cell) || mesh.vertices.cwiseAbs().maxCoeff() > 1e6 * cell) {
    out.reason = "its edges are degenerate or tiny against its extent";
    return out;
  }
  const std::vector<EdgeCluster> clusters = frequent_edge_vectors(mesh, cell, 10);
  double clustered = 0;
  for (const EdgeCluster& c : clusters) clustered += c.weight;
  out.reason = "its edges do not follow a voxel grid";
  // MC meshes have a few dozen edge vectors: the ten most frequent held 72-79 % of the edges on
  // the held-out pairs (bench/README.md), smoothed MC meshes about 30 %. Below half, no candidate
  // grid is worth enumerating, which keeps the recovery's cost off ordinary mesh uploads.
  if (clustered < 0.5 * 3.0 * double(mesh.faces.rows())) return out;
  const auto candidates = lattice_axes(clusters, params.tolerance_voxels, 6);
  for (std::size_t c = 0; c < candidates.size() && !out.mask; ++c) {
    std::string reason;
    out.mask = recover_on_axes(mesh, candidates[c], params, reason);
    if (c == 0 || (out.reason == kNotOnGrid && reason != kNotOnGrid)) out.reason = reason;  // the furthest objection
  }
  if (out.mask) out.reason.clear();
  return out;
}

}  // namespace medmesh::reconstruction
