#pragma once
// Exact closest point on a triangle surface through CGAL's AABB tree (Simple_cartesian<double>),
// the spatial index behind every distance metric (docs/algorithms.md, "Metrics") and training pairs.
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "medmesh/mesh.hpp"

namespace medmesh::metrics {

struct ClosestPoint {
  Vec3 point;         // nearest point on the surface
  std::int32_t face;  // index of the triangle holding it, in the indexed mesh's face array
  double distance;    // Euclidean distance from the query, mm
};

// Holds its own copy of the geometry, so the mesh may change or go away afterwards. Zero-area
// triangles are left out: their points lie on neighbouring edges and CGAL cannot project onto
// them. Queries are const and safe to call from many threads at once (the tree is built in the
// constructor).
class TriangleIndex {
 public:
  explicit TriangleIndex(const Mesh& mesh);  // throws Unusable when no triangle has area
  ~TriangleIndex();
  TriangleIndex(TriangleIndex&&) noexcept;
  TriangleIndex& operator=(TriangleIndex&&) noexcept;

  // The closest point of every row of `queries`, in parallel. Queries run along a Morton curve,
  // each seeded with its predecessor's answer: that tight first bound prunes the tree better than
  // CGAL's kd-tree hint, which is not built (half the build time on 1M faces).
  std::vector<ClosestPoint> closest_points(const Positions& queries) const;
  // Whether a closed surface encloses the point (ray-crossing parity, majority of three rays).
  bool encloses(const Vec3& query) const;
  std::size_t num_indexed_faces() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The indexes of two meshes, built at the same time.
std::pair<TriangleIndex, TriangleIndex> triangle_indexes(const Mesh& a, const Mesh& b);

}  // namespace medmesh::metrics
