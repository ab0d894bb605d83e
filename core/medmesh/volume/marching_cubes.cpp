// Marching Cubes (Lorensen & Cline 1987) with a case table generated from one face rule (on an
// ambiguous face the two inside corners are kept apart), so neighbouring cubes always agree and
// the surface is closed and 2-manifold; defaults: level 0.5 on the indicator, one-voxel padding.
// Written by hand: no Debian library runs MC on a plain array without pulling in VTK, and VTK's
// classic table leaves the face ambiguity unresolved (holes between neighbouring cubes).
#include "medmesh/volume/marching_cubes.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/task_arena.h>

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

// One grid layer as the extraction reads it: the samples, their sides (1 above the level), the ids
// of the vertices on its x and y edges, and per row the side summary and the extent of changes.
struct GridLayer {
  std::vector<float> values;
  std::vector<std::uint8_t> inside;
  std::vector<std::int32_t> ids;    // 2 p + axis: the vertex on the x (0) or y (1) edge leaving point p
  std::vector<std::uint8_t> sides;  // per row: 0 all outside, 1 all inside, 2 both
  std::vector<RowExtent> extents;
  void resize(std::size_t points, std::size_t rows) {
    values.resize(points);
    inside.resize(points);
    ids.resize(2 * points);
    sides.resize(rows);
    extents.resize(rows);
  }
};

// A worker's memory for its slabs, kept across slabs: allocated per slab, its pages (several MB of
// ids on a 512 x 512 layer) were faulted in afresh every time, a quarter of the time on large masks.
// Only the ids of crossing edges are ever read, and those are written for every layer, so nothing
// needs clearing between slabs.
struct SlabScratch {
  GridLayer lo, hi;
  std::vector<std::int32_t> ids_z;  // the vertex on the z edge leaving point p of the lower layer
  std::vector<std::uint8_t> flags;  // one row's crossings, or its cubes' cases
  std::vector<std::uint8_t> mixed;  // one row of cubes: 1 where the cube has corners on both sides
};

// Calls visit(i) for each i in [begin, end) with flags[i] != 0, in increasing order, skipping eight
// zero flags at a time: a row that meets the surface changes side in few of its samples.
template <class Visit>
void for_each_flagged(const std::uint8_t* flags, std::int64_t begin, std::int64_t end, const Visit& visit) {
  static_assert(std::endian::native == std::endian::little, "the byte order of a word is its flags' order");
  std::int64_t i = begin;
  for (; i + 8 <= end; i += 8) {
    std::uint64_t word = 0;
    std::memcpy(&word, flags + i, sizeof word);
    while (word != 0) {
      const int byte = std::countr_zero(word) / 8;
      visit(i + byte);
      word &= ~(std::uint64_t{0xff} << (8 * byte));
    }
  }
  for (; i < end; ++i)
    if (flags[i] != 0) visit(i);
}

// The byte loops of the extraction, as functions of plain pointers and lengths so that they
// vectorise (inside a lambda, a byte store might alias the captured bounds, and GCC gives up).
// in[p] = 1 where the sample lies above the level.
void mark_inside(const float* __restrict values, std::size_t n, float above, std::uint8_t* __restrict in) {
  for (std::size_t p = 0; p < n; ++p) in[p] = values[p] > above ? 1 : 0;
}

// Per sample i of a row of n: bit 0 when the x edge to i + 1 changes side, bit 1 when the y edge to
// the next row (`row + n`, read only when has_next) does.
void mark_row_crossings(const std::uint8_t* __restrict row, std::int64_t n, bool has_next,
                        std::uint8_t* __restrict flags) {
  if (has_next)
    for (std::int64_t i = 0; i + 1 < n; ++i)
      flags[i] = static_cast<std::uint8_t>((row[i] ^ row[i + 1]) | (row[i] ^ row[i + n]) << 1);
  else
    for (std::int64_t i = 0; i + 1 < n; ++i) flags[i] = row[i] ^ row[i + 1];
  flags[n - 1] = has_next ? static_cast<std::uint8_t>((row[n - 1] ^ row[2 * n - 1]) << 1) : 0;
}

void mark_differences(const std::uint8_t* __restrict a, const std::uint8_t* __restrict b, std::int64_t n,
                      std::uint8_t* __restrict flags) {
  for (std::int64_t i = 0; i < n; ++i) flags[i] = a[i] ^ b[i];
}

// The cases of the cubes [begin, end) of a row whose lower and upper grid layers start at `lo` and
// `hi` (rows `stride` apart): bit c of the case is the side of corner c (x, y, z = bits 0, 1, 2 of c).
// mixed[i] = 1 where the cube has corners on both sides.
void mark_cube_cases(const std::uint8_t* __restrict lo, const std::uint8_t* __restrict hi, std::int64_t stride,
                     std::int64_t begin, std::int64_t end, std::uint8_t* __restrict cases,
                     std::uint8_t* __restrict mixed) {
  for (std::int64_t i = begin; i < end; ++i) {
    const auto cs =
        static_cast<std::uint8_t>(lo[i] | lo[i + 1] << 1 | lo[i + stride] << 2 | lo[i + stride + 1] << 3 | hi[i] << 4 |
                                  hi[i + 1] << 5 | hi[i + stride] << 6 | hi[i + stride + 1] << 7);
    cases[i] = cs;
    mixed[i] = static_cast<std::uint8_t>(cs + 1) > 1 ? 1 : 0;  // neither 0 nor 255
  }
}

// Padded grid of P = dims + 2 points per axis; `fill(kp, out)` writes padded point layer kp
// ((P0 * P1) values, i fastest). Vertices are created per grid layer in raster order (x then y
// edges of layer k, then z edges between k and k+1), so a slab's bottom-layer vertices are exactly
// the previous slab's top-layer vertices in the same order and the merged output equals a serial run.
// Every per-sample test runs over byte rows of sides that vectorise; the loops that create vertices
// and triangles visit only the flagged samples.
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
  tbb::enumerable_thread_specific<SlabScratch> scratches;

  parallel_for(
      static_cast<std::size_t>(num_slabs),
      [&](std::size_t s) {
        SlabOutput& out = slabs[s];
        const std::int64_t k0 = static_cast<std::int64_t>(s) * kSlabLayers;
        const std::int64_t k1 = std::min(cube_layers, k0 + kSlabLayers);
        SlabScratch& scratch = scratches.local();
        scratch.lo.resize(layer, static_cast<std::size_t>(P1));
        scratch.hi.resize(layer, static_cast<std::size_t>(P1));
        scratch.ids_z.resize(layer);
        scratch.flags.resize(static_cast<std::size_t>(P0));
        scratch.mixed.resize(static_cast<std::size_t>(P0));
        std::uint8_t* const flags = scratch.flags.data();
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
        // Fills layer kp: samples, sides, and the per-row count of inside samples, so that rows
        // far from the surface (most of a fine field) skip every later loop.
        const auto load_layer = [&](std::int64_t kp, GridLayer& g) {
          // Isolated: were `fill` to run a parallel loop, this thread must not take up another slab
          // (and this thread's scratch) while it waits.
          tbb::this_task_arena::isolate([&] { fill(kp, g.values.data()); });
          mark_inside(g.values.data(), layer, above, g.inside.data());
          for (std::int64_t j = 0; j < P1; ++j) {
            const std::uint8_t* row = g.inside.data() + P0 * j;
            std::int32_t inside = 0;
            for (std::int64_t i = 0; i < P0; ++i) inside += row[i];
            g.sides[static_cast<std::size_t>(j)] = inside == 0 ? 0 : inside == P0 ? 1 : 2;
          }
        };
        const auto layer_vertices = [&](GridLayer& g, std::int64_t kp) {
          const float* v = g.values.data();
          const std::uint8_t* in = g.inside.data();
          for (std::int64_t j = 0; j < P1; ++j) {
            const std::uint8_t side = g.sides[static_cast<std::size_t>(j)];
            const bool has_next = j + 1 < P1;
            if (side != 2 && (!has_next || g.sides[static_cast<std::size_t>(j + 1)] == side)) {
              // No crossing along the row nor to the next one.
              g.extents[static_cast<std::size_t>(j)] = {static_cast<std::int32_t>(P0), -1, side == 1, side == 1};
              continue;
            }
            const std::uint8_t* row = in + P0 * j;
            mark_row_crossings(row, P0, has_next, flags);
            RowExtent extent{static_cast<std::int32_t>(P0), -1, row[0] != 0, row[P0 - 1] != 0};
            for_each_flagged(flags, 0, P0, [&](std::int64_t i) {
              const std::size_t p = static_cast<std::size_t>(i + P0 * j);
              if (flags[i] & 1) {
                g.ids[2 * p] = add_vertex(double(i) + crossing(v[p], v[p + 1]), double(j), double(kp));
                extent.first = std::min(extent.first, static_cast<std::int32_t>(i));
                extent.last = static_cast<std::int32_t>(i);
              }
              if (flags[i] & 2)
                g.ids[2 * p + 1] = add_vertex(double(i), double(j) + crossing(v[p], v[p + P0]), double(kp));
            });
            g.extents[static_cast<std::size_t>(j)] = extent;
          }
        };
        load_layer(k0, scratch.lo);
        layer_vertices(scratch.lo, k0);
        out.first_layer_vertices = count;
        for (std::int64_t kc = k0; kc < k1; ++kc) {
          // The two layers trade roles every step: the upper one becomes the next step's lower one.
          GridLayer& lo = (kc - k0) % 2 == 0 ? scratch.lo : scratch.hi;
          GridLayer& hi = (kc - k0) % 2 == 0 ? scratch.hi : scratch.lo;
          load_layer(kc + 1, hi);
          for (std::int64_t row = 0; row < P1; ++row) {
            const std::uint8_t side = lo.sides[static_cast<std::size_t>(row)];
            if (side != 2 && side == hi.sides[static_cast<std::size_t>(row)]) continue;  // no crossing between the rows
            const std::uint8_t* in_lo = lo.inside.data() + P0 * row;
            const std::uint8_t* in_hi = hi.inside.data() + P0 * row;
            mark_differences(in_lo, in_hi, P0, flags);
            for_each_flagged(flags, 0, P0, [&](std::int64_t column) {
              const std::size_t p = static_cast<std::size_t>(column + P0 * row);
              scratch.ids_z[p] =
                  add_vertex(double(column), double(row), double(kc) + crossing(lo.values[p], hi.values[p]));
            });
          }
          layer_vertices(hi, kc + 1);
          for (std::int64_t j = 0; j + 1 < P1; ++j) {
            const auto row = static_cast<std::size_t>(j);
            const RowExtent rows[4] = {lo.extents[row], lo.extents[row + 1], hi.extents[row], hi.extents[row + 1]};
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
            mark_cube_cases(lo.inside.data() + P0 * j, hi.inside.data() + P0 * j, P0, i_begin, i_end, flags,
                            scratch.mixed.data());
            for_each_flagged(scratch.mixed.data(), i_begin, i_end, [&](std::int64_t i) {
              const std::size_t p = static_cast<std::size_t>(i + P0 * j);
              const int cs = flags[i];
              for (std::uint16_t t = table.start[cs]; t < table.start[cs + 1]; ++t) {
                std::array<std::int32_t, 3> v{};
                for (int r = 0; r < 3; ++r) {
                  const EdgeDef& e = kEdges[table.tris[t][r]];
                  const std::size_t q = p + std::size_t(e.c0 & 1) + std::size_t((e.c0 >> 1) & 1) * std::size_t(P0);
                  v[r] = e.axis == 2 ? scratch.ids_z[q] : ((e.c0 >> 2) & 1 ? hi : lo).ids[2 * q + std::size_t(e.axis)];
                }
                if (flip) std::swap(v[1], v[2]);
                out.tri.insert(out.tri.end(), v.begin(), v.end());
              }
            });
          }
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

// Writes the padding of padded layer kp (its first and last rows, each row's two ends) with
// `outside`, or the whole layer when it is a padding layer; returns whether it was.
bool fill_padding(const std::array<std::int64_t, 3>& dims, std::int64_t kp, float outside, float* out) {
  const std::int64_t row_length = dims[0] + 2, rows = dims[1] + 2;
  if (kp == 0 || kp == dims[2] + 1) {
    std::fill(out, out + row_length * rows, outside);
    return true;
  }
  std::fill(out, out + row_length, outside);
  std::fill(out + row_length * (rows - 1), out + row_length * rows, outside);
  for (std::int64_t j = 1; j + 1 < rows; ++j) out[j * row_length] = out[j * row_length + row_length - 1] = outside;
  return false;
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
  const std::int64_t nx = volume.dims[0], ny = volume.dims[1];
  Mesh mesh = extract(volume.dims, volume.voxel_to_world, params.level, [&](std::int64_t kp, float* out) {
    if (fill_padding(volume.dims, kp, 0.0f, out)) return;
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
  const std::int64_t nx = geometry.dims[0], ny = geometry.dims[1];
  const float outside = static_cast<float>(level - 1.0);  // padding: below the level everywhere
  Mesh mesh = extract(geometry.dims, geometry.voxel_to_world, level, [&](std::int64_t kp, float* out) {
    if (fill_padding(geometry.dims, kp, outside, out)) return;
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
