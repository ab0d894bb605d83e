#pragma once
// Exact closest point on a triangle surface through CGAL's AABB tree (Simple_cartesian<double>),
// the spatial index behind every distance metric (docs/algorithms.md, "Metrics") and training pairs.
#include <cstdint>
#include <memory>

#include "medmesh/mesh.hpp"

namespace medmesh::metrics {

struct ClosestPoint {
  Vec3 point;         // nearest point on the surface
  std::int32_t face;  // index of the triangle holding it, in the indexed mesh's face array
  double distance;    // Euclidean distance from the query, mm
};

// Holds its own copy of the geometry, so the mesh may change or go away afterwards. Zero-area
// triangles are left out: their points lie on neighbouring edges and CGAL cannot project onto
// them. closest_point() is const and safe to call from many threads at once (the tree and its
// distance-acceleration structure are built in the constructor).
class TriangleIndex {
 public:
  explicit TriangleIndex(const Mesh& mesh);  // throws Unusable when no triangle has area
  ~TriangleIndex();
  TriangleIndex(TriangleIndex&&) noexcept;
  TriangleIndex& operator=(TriangleIndex&&) noexcept;

  ClosestPoint closest_point(const Vec3& query) const;
  // Whether a closed surface encloses the point (ray-crossing parity, majority of three rays).
  bool encloses(const Vec3& query) const;
  std::size_t num_indexed_faces() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace medmesh::metrics
