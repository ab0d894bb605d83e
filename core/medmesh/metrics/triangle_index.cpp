// Exact closest point on a triangle surface through CGAL's AABB tree, and inside tests by ray parity.
// The only TU that instantiates the tree: CGAL compiles slowly, everything else uses TriangleIndex.
#include "medmesh/metrics/triangle_index.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <vector>

#include <tbb/parallel_sort.h>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::metrics {

namespace {
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using TriangleIterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleIterator>;
}  // namespace

// Named, not anonymous: TriangleIndex::Impl holds a tree of this kernel.
namespace tree_kernel {
// The closest point of a triangle to p by its Voronoi regions (Ericson, "Real-Time Collision
// Detection", 5.1.5): a few dot products. Written here because CGAL's generic projection builds the
// supporting plane and tests the point against each edge with constructions, which perf put at 30 %
// of evaluate() on 1M-face meshes; the tree only needs the point. Triangles are non-degenerate (the
// index drops the others), so every division below has a non-zero denominator.
struct ProjectOntoTriangle {
  Point operator()(const Triangle& t, const Point& p) const {
    const Point& a = t[0];
    const Point& b = t[1];
    const Point& c = t[2];
    const Kernel::Vector_3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab * ap, d2 = ac * ap;
    if (d1 <= 0.0 && d2 <= 0.0) return a;
    const Kernel::Vector_3 bp = p - b;
    const double d3 = ab * bp, d4 = ac * bp;
    if (d3 >= 0.0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
    const Kernel::Vector_3 cp = p - c;
    const double d5 = ab * cp, d6 = ac * cp;
    if (d6 >= 0.0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
    const double scale = 1.0 / (va + vb + vc);
    return a + (vb * scale) * ab + (vc * scale) * ac;
  }
};

// Simple_cartesian with that projection: AABB_traits takes its closest-point functor from the kernel.
struct TreeKernel : Kernel {
  using Construct_projected_point_3 = ProjectOntoTriangle;
  ProjectOntoTriangle construct_projected_point_3_object() const { return {}; }
};
}  // namespace tree_kernel

namespace {
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<tree_kernel::TreeKernel, Primitive>>;
}  // namespace

struct TriangleIndex::Impl {
  std::vector<Triangle> triangles;
  std::vector<std::int32_t> face_of;  // triangles[i] is face face_of[i] of the mesh
  Tree tree;
};

TriangleIndex::TriangleIndex(const Mesh& mesh) : impl_(std::make_unique<Impl>()) {
  const auto& V = mesh.vertices;
  const auto& F = mesh.faces;
  const auto nv = V.rows();
  impl_->triangles.reserve(mesh.num_faces());
  impl_->face_of.reserve(mesh.num_faces());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Point p[3];
    for (int k = 0; k < 3; ++k) {
      const auto v = F(f, k);
      if (v < 0 || v >= nv)
        throw Error(ErrorKind::InvalidInput, "face " + std::to_string(f) + " refers to vertex " + std::to_string(v) +
                                                 " of " + std::to_string(nv));
      p[k] = Point(V(v, 0), V(v, 1), V(v, 2));
    }
    Triangle t(p[0], p[1], p[2]);
    if (t.is_degenerate()) continue;
    impl_->triangles.push_back(t);
    impl_->face_of.push_back(static_cast<std::int32_t>(f));
  }
  if (impl_->triangles.empty())
    throw Error(ErrorKind::Unusable, "cannot index a surface without triangles of non-zero area");
  impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
  // Built here so that const queries never build lazily (thread safety).
  impl_->tree.build();
  impl_->tree.do_not_accelerate_distance_queries();
}

TriangleIndex::~TriangleIndex() = default;
TriangleIndex::TriangleIndex(TriangleIndex&&) noexcept = default;
TriangleIndex& TriangleIndex::operator=(TriangleIndex&&) noexcept = default;

namespace {
// Spreads the low 21 bits of x to every third bit (the Morton interleave of one coordinate).
std::uint64_t spread_bits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

// Row indices of `points` along a Z-order curve over their bounding box: neighbours in the order
// are neighbours in space, whatever order the caller's points come in.
std::vector<std::uint32_t> morton_order(const Positions& points) {
  const Vec3 lo = points.colwise().minCoeff().transpose();
  const Vec3 extent = (points.colwise().maxCoeff().transpose() - lo).cwiseMax(1e-12);
  const double cells = (1 << 21) - 1;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(static_cast<std::size_t>(points.rows()));
  parallel_for(keyed.size(), [&](std::size_t i) {
    const Vec3 u = (points.row(static_cast<Eigen::Index>(i)).transpose() - lo).cwiseQuotient(extent) * cells;
    std::uint64_t key = 0;
    for (int k = 0; k < 3; ++k)  // a non-finite coordinate sorts first instead of being cast (undefined)
      key |= spread_bits(static_cast<std::uint64_t>(std::isfinite(u[k]) ? std::clamp(u[k], 0.0, cells) : 0.0)) << k;
    keyed[i] = {key, static_cast<std::uint32_t>(i)};
  });
  tbb::parallel_sort(keyed.begin(), keyed.end());
  std::vector<std::uint32_t> order(keyed.size());
  for (std::size_t i = 0; i < keyed.size(); ++i) order[i] = keyed[i].second;
  return order;
}
}  // namespace

std::vector<ClosestPoint> TriangleIndex::closest_points(const Positions& queries) const {
  std::vector<ClosestPoint> out(static_cast<std::size_t>(queries.rows()));
  if (out.empty()) return out;
  const std::vector<std::uint32_t> order = morton_order(queries);
  const auto& tree = impl_->tree;
  using Hit = Tree::Point_and_primitive_id;
  const auto point_of = [&](std::uint32_t i) {
    const auto row = queries.row(static_cast<Eigen::Index>(i));
    return Point(row(0), row(1), row(2));
  };
  // The first query of every run, chained serially (they are neighbours along the curve too), then
  // every run in parallel, each query seeded with its predecessor's answer.
  constexpr std::size_t kRun = 256;
  const std::size_t runs = (order.size() + kRun - 1) / kRun;
  std::vector<Hit> run_start(runs);
  Hit previous = tree.any_reference_point_and_id();
  for (std::size_t r = 0; r < runs; ++r)
    run_start[r] = previous = tree.closest_point_and_primitive(point_of(order[r * kRun]), previous);
  parallel_for(
      runs,
      [&](std::size_t run) {
        const std::size_t end = std::min(order.size(), (run + 1) * kRun);
        Hit hit = run_start[run];
        for (std::size_t j = run * kRun; j < end; ++j) {
          const auto i = order[j];
          const Point q = point_of(i);
          if (j != run * kRun) hit = tree.closest_point_and_primitive(q, hit);
          const Vec3 p(hit.first.x(), hit.first.y(), hit.first.z());
          const auto t = static_cast<std::size_t>(hit.second - impl_->triangles.cbegin());
          out[i] = {p, impl_->face_of[t], std::sqrt(CGAL::squared_distance(hit.first, q))};
        }
      },
      1);
  return out;
}

bool TriangleIndex::encloses(const Vec3& query) const {
  // Three rays in fixed, irrational-looking directions; a ray through an edge or vertex can miscount
  // its crossings, so the majority of the three parities decides.
  static const Kernel::Vector_3 directions[3] = {
      {0.5773, 0.6133, 0.5392}, {-0.3719, 0.8468, -0.3805}, {0.7071, -0.2236, -0.6708}};
  const Point q(query.x(), query.y(), query.z());
  int odd = 0;
  for (const auto& d : directions) odd += impl_->tree.number_of_intersected_primitives(Kernel::Ray_3(q, d)) % 2;
  return odd >= 2;
}

std::pair<TriangleIndex, TriangleIndex> triangle_indexes(const Mesh& a, const Mesh& b) {
  std::optional<TriangleIndex> index_a, index_b;
  parallel_invoke([&] { index_a.emplace(a); }, [&] { index_b.emplace(b); });
  return {std::move(*index_a), std::move(*index_b)};
}

std::size_t TriangleIndex::num_indexed_faces() const { return impl_->triangles.size(); }

}  // namespace medmesh::metrics
