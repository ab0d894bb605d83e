#pragma once
// One cascade stage's regressor (the paper's eq. 11–13): K k-means clusters of the descriptors, one RBF
// network per cluster; at runtime the nearest centroid picks the network (K = 4 [paper]).
#include <vector>

#include "medmesh/regression/kmeans.hpp"
#include "medmesh/regression/rbf_network.hpp"
#include "medmesh/regression/train_rbf_network.hpp"

namespace medmesh::regression {

struct NormalRegressor {
  Eigen::MatrixXd centroids;         // clusters × dims
  std::vector<RbfNetwork> networks;  // one per centroid
};

struct RegressorTrainingParams {
  KMeansParams clustering;
  RbfTrainingParams network;
};

struct RegressorTrainingReport {
  std::vector<RbfTrainingReport> clusters;  // one per cluster
  std::vector<std::size_t> cluster_sizes;
  double validation_angle_deg = 0.0;  // sample-weighted mean over clusters
};

// Clusters, then trains each cluster's network (a cluster with fewer than 10 samples gets the
// network of the whole data set instead). Throws InvalidArgument on mismatched sizes.
NormalRegressor train_normal_regressor(const Samples& descriptors, const Samples& targets,
                                       const RegressorTrainingParams& params, RegressorTrainingReport* report = nullptr,
                                       const Progress& progress = {});

// Unit normals (rows) for descriptor rows; zero rows where a network's output vanished. Reports
// (and may be cancelled) before each cluster's network.
Samples predict(const NormalRegressor& regressor, const Samples& descriptors, const Progress& progress = {});

}  // namespace medmesh::regression
