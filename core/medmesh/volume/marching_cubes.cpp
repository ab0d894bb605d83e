// Marching Cubes (Lorensen & Cline 1987) with a case table generated from one face rule (on an
// ambiguous face the two inside corners are kept apart), so neighbouring cubes always agree and
// the surface is closed and 2-manifold; defaults: level 0.5 on the indicator, one-voxel padding.
// Written by hand: no Debian library runs MC on a plain array without pulling in VTK, and VTK's
// classic table leaves the face ambiguity unresolved (holes between neighbouring cubes).
#include "medmesh/volume/marching_cubes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::volume {
namespace {

// Cube corner c sits at (c & 1, (c >> 1) & 1, (c >> 2) & 1); edge e joins corners differing in one bit.
struct EdgeDef {
  int c0, c1, axis;
};

constexpr std::array<EdgeDef, 12> make_edges() {
  std::array<EdgeDef, 12> edges{};
  int n = 0;
  for (int a = 0; a < 3; ++a)
    for (int c = 0; c < 8; ++c)
      if (!((c >> a) & 1)) edges[static_cast<std::size_t>(n++)] = {c, c | (1 << a), a};
  return edges;
}
constexpr std::array<EdgeDef, 12> kEdges = make_edges();

Eigen::Vector3d corner_position(int c) { return {double(c & 1), double((c >> 1) & 1), double((c >> 2) & 1)}; }

int edge_between(int c0, int c1) {
  for (int e = 0; e < 12; ++e)
    if ((kEdges[e].c0 == c0 && kEdges[e].c1 == c1) || (kEdges[e].c0 == c1 && kEdges[e].c1 == c0)) return e;
  throw Error(ErrorKind::Internal, "marching cubes: corners are not adjacent");
}

Eigen::Vector3d edge_midpoint(int e) { return 0.5 * (corner_position(kEdges[e].c0) + corner_position(kEdges[e].c1)); }

// Bit mask of the two cube faces containing edge e (face 2a + s is the face at coordinate s on axis a).
int edge_faces(int e) {
  int faces = 0;
  for (int a = 0; a < 3; ++a)
    if (a != kEdges[e].axis) faces |= 1 << (2 * a + ((kEdges[e].c0 >> a) & 1));
  return faces;
}

// Triangulates one crossing loop (counter-clockwise seen from outside). No diagonal may join two
// crossings of one cube face: such a chord lies in the face, the cube across it can build the same
// chord, and a fan over it gave duplicate in-face triangles and non-manifold edges. Among the valid
// triangulations (interval DP over the <= 12 loop vertices at the edge midpoints) the one with the
// smallest summed aspect ratio wins; strict comparisons keep the choice deterministic.
void triangulate_loop(const std::vector<int>& loop, std::vector<std::array<std::uint8_t, 3>>& tris) {
  const int n = static_cast<int>(loop.size());
  constexpr double kInvalid = std::numeric_limits<double>::infinity();
  const auto vertex = [&](int i) { return edge_midpoint(loop[static_cast<std::size_t>(i)]); };
  // Loop neighbours are joined by face segments; any other pair is a diagonal.
  const auto chord_ok = [&](int i, int j) {
    return (j - i == 1) || (i == 0 && j == n - 1) ||
           (edge_faces(loop[static_cast<std::size_t>(i)]) & edge_faces(loop[static_cast<std::size_t>(j)])) == 0;
  };
  const auto aspect = [&](int i, int k, int j) {
    const Eigen::Vector3d a = vertex(i), b = vertex(k), c = vertex(j);
    const double area = 0.5 * (b - a).cross(c - a).norm();
    if (area <= 1e-12) return kInvalid;
    // 1 for an equilateral triangle, growing as it degenerates.
    return ((b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm()) / (4.0 * std::sqrt(3.0) * area);
  };
  // cost[i][j], split[i][j]: best triangulation of the sub-polygon loop[i..j] closed by chord (i, j).
  std::vector<double> cost(static_cast<std::size_t>(n * n), 0.0);
  std::vector<int> split(static_cast<std::size_t>(n * n), -1);
  const auto at = [n](int i, int j) { return static_cast<std::size_t>(i) * static_cast<std::size_t>(n) + j; };
  for (int len = 2; len < n; ++len)
    for (int i = 0; i + len < n; ++i) {
      const int j = i + len;
      cost[at(i, j)] = kInvalid;
      if (!chord_ok(i, j)) continue;
      for (int k = i + 1; k < j; ++k) {
        const double c = cost[at(i, k)] + cost[at(k, j)] + aspect(i, k, j);
        if (c < cost[at(i, j)]) {
          cost[at(i, j)] = c;
          split[at(i, j)] = k;
        }
      }
    }
  if (!(cost[at(0, n - 1)] < kInvalid))
    throw Error(ErrorKind::Internal, "marching cubes table: loop has no triangulation free of in-face chords");
  std::vector<std::array<int, 2>> stack{{0, n - 1}};
  while (!stack.empty()) {
    const auto [i, j] = stack.back();
    stack.pop_back();
    if (j - i < 2) continue;
    const int k = split[at(i, j)];
    tris.push_back({static_cast<std::uint8_t>(loop[static_cast<std::size_t>(i)]),
                    static_cast<std::uint8_t>(loop[static_cast<std::size_t>(k)]),
                    static_cast<std::uint8_t>(loop[static_cast<std::size_t>(j)])});
    stack.push_back({k, j});
    stack.push_back({i, k});
  }
}

struct CaseTable {
  std::array<std::uint16_t, 257> start{};         // triangles of case s: tris[start[s] .. start[s+1])
  std::vector<std::array<std::uint8_t, 3>> tris;  // cube edge ids, counter-clockwise seen from outside
};

// Per case: on each cube face, join the edge crossings by segments directed so that the inside
// lies on their left seen from outside the surface (t = d x n_face, d pointing from inside to
// outside corners); every crossing edge then has one outgoing and one incoming segment, the
// segments chain into closed loops, and each loop is fanned into triangles.
CaseTable build_case_table() {
  CaseTable table;
  for (int cs = 0; cs < 256; ++cs) {
    table.start[static_cast<std::size_t>(cs)] = static_cast<std::uint16_t>(table.tris.size());
    const auto inside = [cs](int c) { return ((cs >> c) & 1) != 0; };
    std::array<int, 12> next;
    next.fill(-1);
    const auto add_segment = [&](int ea, int eb, const Eigen::Vector3d& d, const Eigen::Vector3d& nf) {
      const Eigen::Vector3d t = d.cross(nf);
      if ((edge_midpoint(eb) - edge_midpoint(ea)).dot(t) < 0) std::swap(ea, eb);
      if (next[static_cast<std::size_t>(ea)] != -1)
        throw Error(ErrorKind::Internal, "marching cubes table: edge with two outgoing segments");
      next[static_cast<std::size_t>(ea)] = eb;
    };
    for (int a = 0; a < 3; ++a)
      for (int s = 0; s < 2; ++s) {
        const int b = (a + 1) % 3, d = (a + 2) % 3;
        std::array<int, 4> q{};
        const int bits[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        for (int m = 0; m < 4; ++m) q[m] = (s << a) | (bits[m][0] << b) | (bits[m][1] << d);
        std::array<bool, 4> in{};
        int n_in = 0;
        for (int m = 0; m < 4; ++m) n_in += (in[m] = inside(q[m])) ? 1 : 0;
        if (n_in == 0 || n_in == 4) continue;
        const Eigen::Vector3d nf = (s ? 1.0 : -1.0) * Eigen::Vector3d::Unit(a);
        const auto face_edge = [&](int m) { return edge_between(q[m], q[(m + 1) % 4]); };
        const auto cut_corner = [&](int m) {
          const int ea = face_edge((m + 3) % 4), eb = face_edge(m);
          const Eigen::Vector3d mid = 0.5 * (edge_midpoint(ea) + edge_midpoint(eb));
          const Eigen::Vector3d away = mid - corner_position(q[m]);
          add_segment(ea, eb, in[m] ? away : Eigen::Vector3d(-away), nf);
        };
        if (n_in == 1 || n_in == 3) {
          for (int m = 0; m < 4; ++m)
            if (in[m] == (n_in == 1)) cut_corner(m);
        } else if (in[0] == in[2]) {  // ambiguous face: separate the two inside corners
          for (int m = 0; m < 4; ++m)
            if (in[m]) cut_corner(m);
        } else {
          for (int m = 0; m < 4; ++m)
            if (in[m] && in[(m + 1) % 4]) {
              Eigen::Vector3d c_in = Eigen::Vector3d::Zero(), c_out = Eigen::Vector3d::Zero();
              for (int r = 0; r < 4; ++r) (in[r] ? c_in : c_out) += corner_position(q[r]);
              add_segment(face_edge((m + 3) % 4), face_edge((m + 1) % 4), c_out - c_in, nf);
            }
        }
      }
    std::array<bool, 12> visited{};
    for (int e0 = 0; e0 < 12; ++e0) {
      if (next[static_cast<std::size_t>(e0)] < 0 || visited[static_cast<std::size_t>(e0)]) continue;
      std::vector<int> loop;
      for (int e = e0; !visited[static_cast<std::size_t>(e)]; e = next[static_cast<std::size_t>(e)]) {
        if (e < 0) throw Error(ErrorKind::Internal, "marching cubes table: open segment chain");
        visited[static_cast<std::size_t>(e)] = true;
        loop.push_back(e);
      }
      if (loop.size() < 3 || next[static_cast<std::size_t>(loop.back())] != e0)
        throw Error(ErrorKind::Internal, "marching cubes table: segment chain does not close");
      triangulate_loop(loop, table.tris);
    }
  }
  table.start[256] = static_cast<std::uint16_t>(table.tris.size());
  return table;
}

const CaseTable& case_table() {
  static const CaseTable table = build_case_table();
  return table;
}

// Crossings this close to a grid point are pulled inward so that the vertices of one cube never
// coincide (a field value exactly at a corner would otherwise give zero-area triangles).
constexpr double kMinCrossing = 1e-3;
// Cube layers per work item; fixed (not thread dependent) so the output never depends on the pool.
constexpr std::int64_t kSlabLayers = 8;

// Where a grid row of one layer changes side: cells [first, last] hold every change between
// neighbours along x (first > last: none), `first_in` / `last_in` the side at its two ends. Outside
// the range the row is constant, so a row of cubes needs visiting only where one of its four grid
// rows changes, or where the four disagree at an end (Flying Edges' trimming, Schroeder et al. 2015).
struct RowExtent {
  std::int32_t first, last;
  bool first_in, last_in;
};

struct SlabOutput {
  std::vector<double> xyz;                // world positions
  std::vector<std::int32_t> tri;          // local vertex ids
  std::int32_t first_layer_vertices = 0;  // vertices on the slab's bottom grid layer (shared)
};

// The largest float t ≤ level: for any float v, v > t exactly when v > level, so the sides are
// decided in float (the loops vectorise, no conversion per sample) with the double level's answer.
float float_threshold(double level) {
  float t = static_cast<float>(level);
  if (double(t) > level) t = std::nextafter(t, -std::numeric_limits<float>::infinity());
  return t;
}

// Padded grid of P = dims + 2 points per axis; `fill(kp, out)` writes padded point layer kp
// ((P0 * P1) values, i fastest). Vertices are created per grid layer in raster order (x then y
// edges of layer k, then z edges between k and k+1), so a slab's bottom-layer vertices are exactly
// the previous slab's top-layer vertices in the same order and the merged output equals a serial run.
template <class Fill>
Mesh extract(const std::array<std::int64_t, 3>& dims, const Eigen::Matrix4d& affine, double level, const Fill& fill) {
  const std::int64_t P0 = dims[0] + 2, P1 = dims[1] + 2, P2 = dims[2] + 2;
  const std::size_t layer = static_cast<std::size_t>(P0 * P1);
  const std::int64_t cube_layers = P2 - 1;
  const std::int64_t num_slabs = (cube_layers + kSlabLayers - 1) / kSlabLayers;
  const CaseTable& table = case_table();
  const float above = float_threshold(level);
  const bool flip = affine.topLeftCorner<3, 3>().determinant() < 0;
  std::vector<SlabOutput> slabs(static_cast<std::size_t>(num_slabs));

  parallel_for(
      static_cast<std::size_t>(num_slabs),
      [&](std::size_t s) {
        SlabOutput& out = slabs[s];
        const std::int64_t k0 = static_cast<std::int64_t>(s) * kSlabLayers;
        const std::int64_t k1 = std::min(cube_layers, k0 + kSlabLayers);
        std::vector<float> val_lo(layer), val_hi(layer);
        std::vector<std::int32_t> ids_lo(2 * layer, -1), ids_hi(2 * layer, -1), ids_z(layer, -1);
        std::int32_t count = 0;
        const auto add_vertex = [&](double x, double y, double z) {
          const Eigen::Vector4d w = affine * Eigen::Vector4d(x - 1, y - 1, z - 1, 1);
          out.xyz.insert(out.xyz.end(), {w[0], w[1], w[2]});
          return count++;
        };
        const auto crossing = [level](float v0, float v1) {
          const double t = (level - v0) / (double(v1) - v0);
          return std::clamp(t, kMinCrossing, 1 - kMinCrossing);
        };
        // Only the entries of crossing edges are ever read, and those are written for every layer,
        // so the id arrays need no clearing between layers.
        // Per row of a layer: 0 all outside, 1 all inside, 2 both. A count of the inside samples
        // vectorises, so rows far from the surface (most of a fine field) skip the per-sample loops.
        const auto row_sides = [&](const std::vector<float>& v, std::vector<std::uint8_t>& sides) {
          for (std::int64_t j = 0; j < P1; ++j) {
            const float* row = v.data() + P0 * j;
            std::int32_t inside = 0;
            for (std::int64_t i = 0; i < P0; ++i) inside += row[i] > above ? 1 : 0;
            sides[static_cast<std::size_t>(j)] = inside == 0 ? 0 : inside == P0 ? 1 : 2;
          }
        };
        const auto layer_vertices = [&](const std::vector<float>& v, const std::vector<std::uint8_t>& sides,
                                        std::int64_t kp, std::vector<std::int32_t>& ids,
                                        std::vector<RowExtent>& extents) {
          for (std::int64_t j = 0; j < P1; ++j) {
            const std::uint8_t side = sides[static_cast<std::size_t>(j)];
            if (side != 2 && (j + 1 == P1 || sides[static_cast<std::size_t>(j + 1)] == side)) {
              // No crossing along the row nor to the next one.
              extents[static_cast<std::size_t>(j)] = {static_cast<std::int32_t>(P0), -1, side == 1, side == 1};
              continue;
            }
            RowExtent extent{static_cast<std::int32_t>(P0), -1, false, false};
            for (std::int64_t i = 0; i < P0; ++i) {
              const std::size_t p = static_cast<std::size_t>(i + P0 * j);
              const bool in = v[p] > above;
              if (i + 1 < P0 && in != (v[p + 1] > above)) {
                ids[2 * p] = add_vertex(double(i) + crossing(v[p], v[p + 1]), double(j), double(kp));
                extent.first = std::min(extent.first, static_cast<std::int32_t>(i));
                extent.last = static_cast<std::int32_t>(i);
              }
              if (j + 1 < P1 && in != (v[p + P0] > above))
                ids[2 * p + 1] = add_vertex(double(i), double(j) + crossing(v[p], v[p + P0]), double(kp));
            }
            extent.first_in = v[static_cast<std::size_t>(P0 * j)] > above;
            extent.last_in = v[static_cast<std::size_t>(P0 * j + P0 - 1)] > above;
            extents[static_cast<std::size_t>(j)] = extent;
          }
        };
        std::vector<RowExtent> extents_lo(static_cast<std::size_t>(P1)), extents_hi(static_cast<std::size_t>(P1));
        std::vector<std::uint8_t> sides_lo(static_cast<std::size_t>(P1)), sides_hi(static_cast<std::size_t>(P1));
        fill(k0, val_lo.data());
        row_sides(val_lo, sides_lo);
        layer_vertices(val_lo, sides_lo, k0, ids_lo, extents_lo);
        out.first_layer_vertices = count;
        for (std::int64_t kc = k0; kc < k1; ++kc) {
          fill(kc + 1, val_hi.data());
          row_sides(val_hi, sides_hi);
          for (std::int64_t row = 0; row < P1; ++row) {
            const std::uint8_t side = sides_lo[static_cast<std::size_t>(row)];
            if (side != 2 && side == sides_hi[static_cast<std::size_t>(row)]) continue;  // no crossing between the rows
            for (std::int64_t column = 0; column < P0; ++column) {
              const std::size_t p = static_cast<std::size_t>(column + P0 * row);
              if ((val_lo[p] > above) == (val_hi[p] > above)) continue;
              ids_z[p] = add_vertex(double(column), double(row), double(kc) + crossing(val_lo[p], val_hi[p]));
            }
          }
          layer_vertices(val_hi, sides_hi, kc + 1, ids_hi, extents_hi);
          const float* vals[2] = {val_lo.data(), val_hi.data()};
          const std::int32_t* xy[2] = {ids_lo.data(), ids_hi.data()};
          for (std::int64_t j = 0; j + 1 < P1; ++j) {
            const auto row = static_cast<std::size_t>(j);
            const RowExtent rows[4] = {extents_lo[row], extents_lo[row + 1], extents_hi[row], extents_hi[row + 1]};
            std::int32_t first = static_cast<std::int32_t>(P0), last = -1;
            bool same_first = true, same_last = true;
            for (const RowExtent& r : rows) {
              first = std::min(first, r.first);
              last = std::max(last, r.last);
              same_first = same_first && r.first_in == rows[0].first_in;
              same_last = same_last && r.last_in == rows[0].last_in;
            }
            if (last < 0 && same_first) continue;  // four constant rows on one side: no cube crosses
            const std::int64_t i_begin = last < 0 || !same_first ? 0 : first;
            const std::int64_t i_end = last < 0 || !same_last ? P0 - 1 : last + 1;
            for (std::int64_t i = i_begin; i < i_end; ++i) {
              const std::size_t p = static_cast<std::size_t>(i + P0 * j);
              int cs = 0;
              for (int c = 0; c < 8; ++c) {
                const std::size_t q = p + std::size_t(c & 1) + std::size_t((c >> 1) & 1) * std::size_t(P0);
                cs |= (vals[(c >> 2) & 1][q] > above ? 1 : 0) << c;
              }
              if (cs == 0 || cs == 255) continue;
              for (std::uint16_t t = table.start[cs]; t < table.start[cs + 1]; ++t) {
                std::array<std::int32_t, 3> v{};
                for (int r = 0; r < 3; ++r) {
                  const EdgeDef& e = kEdges[table.tris[t][r]];
                  const std::size_t q = p + std::size_t(e.c0 & 1) + std::size_t((e.c0 >> 1) & 1) * std::size_t(P0);
                  v[r] = e.axis == 2 ? ids_z[q] : xy[(e.c0 >> 2) & 1][2 * q + std::size_t(e.axis)];
                }
                if (flip) std::swap(v[1], v[2]);
                out.tri.insert(out.tri.end(), v.begin(), v.end());
              }
            }
          }
          std::swap(extents_lo, extents_hi);
          std::swap(sides_lo, sides_hi);
          std::swap(val_lo, val_hi);
          std::swap(ids_lo, ids_hi);
        }
      },
      1);

  // Slab s drops its bottom-layer vertices (the previous slab's top layer, same order).
  std::vector<std::int64_t> start(slabs.size() + 1, 0);
  std::int64_t num_faces = 0;
  for (std::size_t s = 0; s < slabs.size(); ++s) {
    const std::int64_t n = static_cast<std::int64_t>(slabs[s].xyz.size() / 3);
    start[s + 1] = start[s] + n - (s == 0 ? 0 : slabs[s].first_layer_vertices);
    num_faces += static_cast<std::int64_t>(slabs[s].tri.size() / 3);
  }
  if (start.back() >= std::numeric_limits<std::int32_t>::max() || num_faces >= std::numeric_limits<std::int32_t>::max())
    throw Error(ErrorKind::TooLarge, "marching cubes: surface has more than 2^31 vertices or faces");
  Mesh mesh;
  mesh.vertices.resize(start.back(), 3);
  mesh.faces.resize(num_faces, 3);
  std::int64_t face_offset = 0;
  for (std::size_t s = 0; s < slabs.size(); ++s) {
    const std::int64_t skip = s == 0 ? 0 : slabs[s].first_layer_vertices;
    const std::int64_t n = static_cast<std::int64_t>(slabs[s].xyz.size() / 3);
    for (std::int64_t v = skip; v < n; ++v)
      mesh.vertices.row(start[s] + v - skip) << slabs[s].xyz[3 * v], slabs[s].xyz[3 * v + 1], slabs[s].xyz[3 * v + 2];
    const std::int32_t shift = static_cast<std::int32_t>(start[s] - skip);
    const std::int64_t m = static_cast<std::int64_t>(slabs[s].tri.size() / 3);
    for (std::int64_t f = 0; f < m; ++f)
      mesh.faces.row(face_offset + f) << slabs[s].tri[3 * f] + shift, slabs[s].tri[3 * f + 1] + shift,
          slabs[s].tri[3 * f + 2] + shift;
    face_offset += m;
  }
  return mesh;
}

void check_geometry(const MaskVolume& geometry) {
  for (const std::int64_t d : geometry.dims)
    if (d <= 0) throw Error(ErrorKind::InvalidArgument, "marching cubes: volume has a zero dimension");
  if (!geometry.voxel_to_world.allFinite() ||
      std::abs(geometry.voxel_to_world.topLeftCorner<3, 3>().determinant()) < 1e-12)
    throw Error(ErrorKind::InvalidArgument, "marching cubes: voxel-to-world affine is singular or not finite");
}

}  // namespace

Mesh marching_cubes(const MaskVolume& volume, const MarchingCubesParams& params) {
  check_geometry(volume);
  if (volume.labels.size() != volume.num_voxels())
    throw Error(ErrorKind::InvalidArgument, "marching cubes: label array does not match the dimensions");
  if (!(params.level > 0 && params.level < 1))
    throw Error(ErrorKind::InvalidArgument, "marching cubes: level must lie strictly between 0 and 1");
  const auto selected = [&params](std::int32_t v) { return params.label ? v == *params.label : v != 0; };
  if (std::none_of(volume.labels.begin(), volume.labels.end(), selected))
    throw Error(ErrorKind::Unusable,
                params.label ? "marching cubes: label " + std::to_string(*params.label) + " is absent from the mask"
                             : std::string("marching cubes: the mask is empty"));
  const std::int64_t nx = volume.dims[0], ny = volume.dims[1], nz = volume.dims[2];
  Mesh mesh = extract(volume.dims, volume.voxel_to_world, params.level, [&](std::int64_t kp, float* out) {
    std::fill(out, out + (nx + 2) * (ny + 2), 0.0f);
    if (kp == 0 || kp == nz + 1) return;
    // The label test hoisted out of the row loop, so that the loop vectorises.
    const auto copy_rows = [&](auto inside) {
      for (std::int64_t j = 0; j < ny; ++j) {
        const std::int32_t* row = volume.labels.data() + volume.index(0, j, kp - 1);
        float* dst = out + (j + 1) * (nx + 2) + 1;
        for (std::int64_t i = 0; i < nx; ++i) dst[i] = inside(row[i]) ? 1.0f : 0.0f;
      }
    };
    if (params.label)
      copy_rows([label = *params.label](std::int32_t v) { return v == label; });
    else
      copy_rows([](std::int32_t v) { return v != 0; });
  });
  mesh.frame = volume.frame;
  if (params.slice_direction) {
    const double n = params.slice_direction->norm();
    if (!(n > 0) || !std::isfinite(n))
      throw Error(ErrorKind::InvalidArgument, "marching cubes: slice direction must be a non-zero vector");
    mesh.slice_direction = *params.slice_direction / n;
  } else {
    mesh.slice_direction = volume.slice_direction();
  }
  return mesh;
}

Mesh marching_cubes_rows(const MaskVolume& geometry, double level, const FieldRows& rows) {
  check_geometry(geometry);
  if (!std::isfinite(level)) throw Error(ErrorKind::InvalidArgument, "marching cubes: level is not finite");
  const std::int64_t nx = geometry.dims[0], ny = geometry.dims[1], nz = geometry.dims[2];
  const float outside = static_cast<float>(level - 1.0);  // padding: below the level everywhere
  Mesh mesh = extract(geometry.dims, geometry.voxel_to_world, level, [&](std::int64_t kp, float* out) {
    std::fill(out, out + (nx + 2) * (ny + 2), outside);
    if (kp == 0 || kp == nz + 1) return;
    for (std::int64_t j = 0; j < ny; ++j) {
      float* dst = out + (j + 1) * (nx + 2) + 1;
      rows(kp - 1, j, dst);
      // NaN samples count as outside rather than poisoning the crossings.
      for (std::int64_t i = 0; i < nx; ++i) dst[i] = std::isnan(dst[i]) ? outside : dst[i];
    }
  });
  mesh.frame = geometry.frame;
  mesh.slice_direction = geometry.slice_direction();
  return mesh;
}

Mesh marching_cubes_field(std::span<const float> field, const MaskVolume& geometry, double level) {
  check_geometry(geometry);
  if (field.size() != geometry.num_voxels())
    throw Error(ErrorKind::InvalidArgument, "marching cubes: field size does not match the dimensions");
  if (std::none_of(field.begin(), field.end(), [level](float v) { return v > level; }))
    throw Error(ErrorKind::Unusable, "marching cubes: no sample of the field lies above the level");
  return marching_cubes_rows(geometry, level, [&](std::int64_t k, std::int64_t j, float* row) {
    const float* from = field.data() + geometry.index(0, j, k);
    std::copy(from, from + geometry.dims[0], row);
  });
}

}  // namespace medmesh::volume
