#pragma once
// Internal: a nanoflann kd-tree over rows of a 3-column point array, shared by the Gauss-sphere
// density of the slice-direction estimate and the staircase distances d_v of eq. 7.
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include <nanoflann.hpp>

#include "medmesh/mesh.hpp"

namespace medmesh::staircase::detail {

// Points are copied so the tree never dangles; rows are unit normals or vertex positions.
class PointKdTree {
 public:
  explicit PointKdTree(Positions points) : cloud_{std::move(points)}, tree_(3, cloud_, {10}) { tree_.buildIndex(); }
  PointKdTree(const PointKdTree&) = delete;  // the tree refers to cloud_
  PointKdTree& operator=(const PointKdTree&) = delete;
  std::size_t size() const { return static_cast<std::size_t>(cloud_.points.rows()); }
  const Positions& points() const { return cloud_.points; }

  // Indices and squared distances of the points within `radius` of q (unsorted).
  void within(const Vec3& q, double radius, std::vector<std::pair<std::size_t, double>>& out) const {
    out.clear();
    nanoflann::SearchParams params;
    params.sorted = false;
    tree_.radiusSearch(q.data(), radius * radius, out, params);
  }
  // Euclidean distance to the nearest point.
  double nearest_distance(const Vec3& q) const {
    std::size_t index = 0;
    double sq = 0.0;
    tree_.knnSearch(q.data(), 1, &index, &sq);
    return std::sqrt(sq);
  }

 private:
  struct Cloud {
    Positions points;
    std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(points.rows()); }
    double kdtree_get_pt(std::size_t i, std::size_t d) const {
      return points(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d));
    }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3, std::size_t>;
  Cloud cloud_;
  Tree tree_;
};

}  // namespace medmesh::staircase::detail
