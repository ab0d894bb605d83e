// Exact closest point on a triangle surface through CGAL's AABB tree, and inside tests by ray parity.
// The only TU that instantiates the tree: CGAL compiles slowly, everything else uses TriangleIndex.
#include "medmesh/metrics/triangle_index.hpp"

#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include "medmesh/error.hpp"

namespace medmesh::metrics {

namespace {
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using TriangleIterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleIterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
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
  // Both builds happen here so that const queries never build lazily (thread safety).
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
}

TriangleIndex::~TriangleIndex() = default;
TriangleIndex::TriangleIndex(TriangleIndex&&) noexcept = default;
TriangleIndex& TriangleIndex::operator=(TriangleIndex&&) noexcept = default;

ClosestPoint TriangleIndex::closest_point(const Vec3& query) const {
  const Point q(query.x(), query.y(), query.z());
  const auto [point, primitive] = impl_->tree.closest_point_and_primitive(q);
  const Vec3 p(point.x(), point.y(), point.z());
  const auto i = static_cast<std::size_t>(primitive - impl_->triangles.cbegin());
  return {p, impl_->face_of[i], (p - query).norm()};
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

std::size_t TriangleIndex::num_indexed_faces() const { return impl_->triangles.size(); }

}  // namespace medmesh::metrics
