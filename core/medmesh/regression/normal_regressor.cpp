// One cascade stage's regressor (the paper's eq. 11–13): k-means (K = 4) of the descriptors, then one RBF
// network per cluster trained in sequence (each parallel inside); the nearest centroid picks it.
#include "medmesh/regression/normal_regressor.hpp"

#include <optional>
#include <string>

#include "medmesh/error.hpp"

namespace medmesh::regression {
namespace {

// Fewer rows than this cannot be split into training and validation sensibly.
constexpr std::size_t kMinClusterSamples = 10;

std::vector<std::vector<std::size_t>> members(const std::vector<std::int32_t>& assignment, std::size_t clusters) {
  std::vector<std::vector<std::size_t>> rows(clusters);
  for (std::size_t i = 0; i < assignment.size(); ++i) rows[static_cast<std::size_t>(assignment[i])].push_back(i);
  return rows;
}

// Maps a sub-stage's [0, 1] onto [begin, end] of the caller's progress.
Progress sub_progress(const Progress& outer, double begin, double end) {
  return Progress([&outer, begin, end](std::string_view stage, double fraction) {
    outer.report(stage, begin + (end - begin) * fraction);
    return true;
  });
}

}  // namespace

NormalRegressor train_normal_regressor(const Samples& descriptors, const Samples& targets,
                                       const RegressorTrainingParams& params, RegressorTrainingReport* report,
                                       const Progress& progress) {
  if (descriptors.rows() != targets.rows() || targets.cols() != 3)
    throw Error(ErrorKind::InvalidArgument, "normal regressor: " + std::to_string(descriptors.rows()) +
                                                " descriptors need as many 3-vector targets, got " +
                                                std::to_string(targets.rows()) + " × " +
                                                std::to_string(targets.cols()));

  const auto clusters = static_cast<std::size_t>(std::max(params.clustering.clusters, 0));
  // k-means is cheap next to training: a tenth of the bar, the networks share the rest.
  const KMeansResult clustering = kmeans(descriptors, params.clustering, sub_progress(progress, 0.0, 0.1));
  const auto rows = members(clustering.assignment, clusters);

  NormalRegressor regressor;
  regressor.centroids = clustering.centroids;
  RegressorTrainingReport summary;
  std::optional<std::pair<RbfNetwork, RbfTrainingReport>> whole;  // trained once, only when needed
  double weighted_angle = 0.0;
  for (std::size_t c = 0; c < clusters; ++c) {
    const Progress stage = sub_progress(progress, 0.1 + 0.9 * c / clusters, 0.1 + 0.9 * (c + 1) / clusters);
    RbfTrainingReport r;
    if (rows[c].size() < kMinClusterSamples) {
      if (!whole) {
        whole.emplace();
        whole->first = train_rbf_network(descriptors, targets, params.network, &whole->second, stage);
      }
      regressor.networks.push_back(whole->first);
      r = whole->second;
    } else {
      RbfTrainingParams network_params = params.network;
      network_params.seed += c;  // distinct initialisations and splits per cluster
      regressor.networks.push_back(train_rbf_network(gather_rows(descriptors, rows[c]), gather_rows(targets, rows[c]),
                                                     network_params, &r, stage));
    }
    weighted_angle += r.validation_angle_deg * static_cast<double>(rows[c].size());
    summary.clusters.push_back(r);
    summary.cluster_sizes.push_back(rows[c].size());
  }
  summary.validation_angle_deg = weighted_angle / static_cast<double>(descriptors.rows());
  if (report) *report = std::move(summary);
  return regressor;
}

Samples predict(const NormalRegressor& regressor, const Samples& descriptors, const Progress& progress) {
  if (regressor.networks.size() != static_cast<std::size_t>(regressor.centroids.rows()) || regressor.networks.empty())
    throw Error(ErrorKind::InvalidArgument, "normal regressor: needs one network per centroid");
  const auto assignment = nearest_centroid(regressor.centroids, descriptors);
  const auto rows = members(assignment, regressor.networks.size());
  Samples result(descriptors.rows(), 3);
  for (std::size_t c = 0; c < rows.size(); ++c) {
    progress.report("normal regression", static_cast<double>(c) / static_cast<double>(rows.size()));
    if (rows[c].empty()) continue;
    const Samples out = evaluate(regressor.networks[c], gather_rows(descriptors, rows[c]));
    for (std::size_t i = 0; i < rows[c].size(); ++i)
      result.row(static_cast<Eigen::Index>(rows[c][i])) = out.row(static_cast<Eigen::Index>(i));
  }
  return result;
}

}  // namespace medmesh::regression
