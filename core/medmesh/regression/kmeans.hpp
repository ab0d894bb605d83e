#pragma once
// k-means clustering of the uFND descriptors (the paper's §4.2.2; eq. 13 picks a network by the nearest centre):
// k-means++ seeding (Arthur & Vassilvitskii 2007), Lloyd iterations, best of several restarts; K = 4 [paper].
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "medmesh/progress.hpp"

namespace medmesh::regression {

// Rows are samples (row-major so a descriptor is contiguous).
using Samples = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The rows of `rows` listed in `index`, in that order (a cluster's or a split's samples).
Samples gather_rows(const Samples& rows, const std::vector<std::size_t>& index);

struct KMeansParams {
  int clusters = 4;          // K [paper]
  int restarts = 4;          // best inertia wins [proposal]
  int max_iterations = 100;  // Lloyd iterations per restart
  double tolerance = 1e-6;   // relative inertia change that ends a restart
  std::uint64_t seed = 1;
  // Lloyd iterations run on at most this many rows (uniform subsample); the final assignment covers all.
  std::size_t max_fit_samples = 200'000;
};

struct KMeansResult {
  Eigen::MatrixXd centroids;             // clusters × dims
  std::vector<std::int32_t> assignment;  // per sample, in [0, clusters)
  double inertia = 0.0;                  // mean squared distance to the assigned centroid
};

// Throws InvalidArgument when there are fewer samples than clusters or clusters < 1.
// Deterministic for a given seed (independent of the thread count).
KMeansResult kmeans(const Samples& samples, const KMeansParams& params = {}, const Progress& progress = {});

// Index of the nearest centroid for each row.
std::vector<std::int32_t> nearest_centroid(const Eigen::MatrixXd& centroids, const Samples& samples);

}  // namespace medmesh::regression
