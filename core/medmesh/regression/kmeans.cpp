// k-means of the paper's §4.2.2 (docs/algorithms.md, "Clustering, networks and training"): k-means++
// seeding (Arthur & Vassilvitskii 2007), Lloyd iterations on a ≤ 200k-row subsample, best of 4 restarts,
// K = 4; then all rows assigned.
#include "medmesh/regression/kmeans.hpp"

#include <algorithm>
#include <numeric>
#include <random>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::regression {
namespace {

// Sums run serially in row order and every per-row step is independent, so the result does not
// depend on how TBB splits the loops.
using Centres = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Assignment {
  std::vector<std::int32_t> label;
  std::vector<double> distance2;  // to the assigned centre
  double inertia = 0.0;           // mean of distance2
};

void assign(const Samples& x, const Centres& centres, Assignment& out) {
  const auto n = static_cast<std::size_t>(x.rows());
  out.label.resize(n);
  out.distance2.resize(n);
  parallel_for(n, [&](std::size_t i) {
    const auto r = static_cast<Eigen::Index>(i);
    std::int32_t best = 0;
    float best_d = (x.row(r) - centres.row(0)).squaredNorm();
    for (Eigen::Index c = 1; c < centres.rows(); ++c) {
      const float d = (x.row(r) - centres.row(c)).squaredNorm();
      if (d < best_d) best_d = d, best = static_cast<std::int32_t>(c);
    }
    out.label[i] = best;
    out.distance2[i] = best_d;
  });
  out.inertia = std::accumulate(out.distance2.begin(), out.distance2.end(), 0.0) / static_cast<double>(n);
}

Centres seed_plus_plus(const Samples& x, int clusters, std::mt19937_64& rng) {
  const auto n = static_cast<std::size_t>(x.rows());
  Centres centres(clusters, x.cols());
  centres.row(0) = x.row(static_cast<Eigen::Index>(std::uniform_int_distribution<std::size_t>(0, n - 1)(rng)));
  std::vector<double> d2(n);
  parallel_for(n, [&](std::size_t i) { d2[i] = (x.row(static_cast<Eigen::Index>(i)) - centres.row(0)).squaredNorm(); });
  for (int c = 1; c < clusters; ++c) {
    const double total = std::accumulate(d2.begin(), d2.end(), 0.0);
    std::size_t pick = 0;
    if (total > 0.0) {  // D² sampling: row i with probability d2[i] / total
      const double target = std::uniform_real_distribution<double>(0.0, total)(rng);
      double running = 0.0;
      while (pick + 1 < n && (running += d2[pick]) <= target) ++pick;
      while (d2[pick] == 0.0 && pick > 0) --pick;  // never land on an existing centre by rounding
    } else {                                       // every row coincides with a centre: any row does
      pick = std::uniform_int_distribution<std::size_t>(0, n - 1)(rng);
    }
    centres.row(c) = x.row(static_cast<Eigen::Index>(pick));
    parallel_for(n, [&](std::size_t i) {
      d2[i] =
          std::min(d2[i], static_cast<double>((x.row(static_cast<Eigen::Index>(i)) - centres.row(c)).squaredNorm()));
    });
  }
  return centres;
}

// Centroids of the current labels; an empty cluster takes the row farthest from its centre.
void update_centres(const Samples& x, Assignment& a, Centres& centres) {
  const Eigen::Index k = centres.rows();
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(k, x.cols());
  std::vector<std::size_t> count(static_cast<std::size_t>(k), 0);
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const std::int32_t c = a.label[static_cast<std::size_t>(r)];
    sum.row(c) += x.row(r).cast<double>();
    ++count[static_cast<std::size_t>(c)];
  }
  for (Eigen::Index c = 0; c < k; ++c) {
    if (count[static_cast<std::size_t>(c)] > 0) {
      centres.row(c) = (sum.row(c) / static_cast<double>(count[static_cast<std::size_t>(c)])).cast<float>();
      continue;
    }
    const auto far =
        static_cast<std::size_t>(std::max_element(a.distance2.begin(), a.distance2.end()) - a.distance2.begin());
    centres.row(c) = x.row(static_cast<Eigen::Index>(far));
    a.distance2[far] = 0.0;  // not the farthest row for the next empty cluster
  }
}

// A uniform subsample of `limit` rows, kept in ascending row order.
Samples subsample_rows(const Samples& samples, std::size_t limit, std::uint64_t seed) {
  const auto n = static_cast<std::size_t>(samples.rows());
  std::vector<std::size_t> index(n);
  std::iota(index.begin(), index.end(), std::size_t{0});
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < limit; ++i)  // partial Fisher–Yates
    std::swap(index[i], index[std::uniform_int_distribution<std::size_t>(i, n - 1)(rng)]);
  index.resize(limit);
  std::sort(index.begin(), index.end());
  Samples rows(static_cast<Eigen::Index>(limit), samples.cols());
  for (std::size_t i = 0; i < limit; ++i)
    rows.row(static_cast<Eigen::Index>(i)) = samples.row(static_cast<Eigen::Index>(index[i]));
  return rows;
}

}  // namespace

KMeansResult kmeans(const Samples& samples, const KMeansParams& params, const Progress& progress) {
  if (params.clusters < 1) throw Error(ErrorKind::InvalidArgument, "k-means: clusters must be at least 1");
  if (params.restarts < 1 || params.max_iterations < 1 || params.max_fit_samples < 1 || !(params.tolerance >= 0.0))
    throw Error(ErrorKind::InvalidArgument,
                "k-means: restarts, max_iterations and max_fit_samples must be positive, tolerance non-negative");
  if (samples.cols() < 1) throw Error(ErrorKind::InvalidArgument, "k-means: samples have no dimensions");
  if (samples.rows() < params.clusters)
    throw Error(ErrorKind::InvalidArgument, "k-means: " + std::to_string(samples.rows()) + " samples for " +
                                                std::to_string(params.clusters) + " clusters");
  if (!samples.allFinite()) throw Error(ErrorKind::InvalidArgument, "k-means: samples contain NaN or infinity");

  const std::size_t fit_limit = std::max(params.max_fit_samples, static_cast<std::size_t>(params.clusters));
  Samples subsample;
  if (static_cast<std::size_t>(samples.rows()) > fit_limit) subsample = subsample_rows(samples, fit_limit, params.seed);
  const Samples& fit = subsample.rows() > 0 ? subsample : samples;
  Centres best;
  double best_inertia = 0.0;
  Assignment a;
  for (int restart = 0; restart < params.restarts; ++restart) {
    std::seed_seq seq{static_cast<std::uint32_t>(params.seed), static_cast<std::uint32_t>(params.seed >> 32),
                      static_cast<std::uint32_t>(restart + 1)};
    std::mt19937_64 rng(seq);
    Centres centres = seed_plus_plus(fit, params.clusters, rng);
    assign(fit, centres, a);
    for (int it = 0; it < params.max_iterations; ++it) {
      const double previous = a.inertia;
      update_centres(fit, a, centres);
      assign(fit, centres, a);
      progress.report("cluster", (restart + (it + 1.0) / params.max_iterations) / params.restarts);
      if (previous - a.inertia <= params.tolerance * previous) break;
    }
    if (restart == 0 || a.inertia < best_inertia) best = centres, best_inertia = a.inertia;
  }

  assign(samples, best, a);
  KMeansResult result;
  result.centroids = best.cast<double>();
  result.assignment = std::move(a.label);
  result.inertia = a.inertia;
  progress.report("cluster", 1.0);
  return result;
}

std::vector<std::int32_t> nearest_centroid(const Eigen::MatrixXd& centroids, const Samples& samples) {
  if (centroids.rows() < 1 || centroids.cols() != samples.cols())
    throw Error(ErrorKind::InvalidArgument, "nearest centroid: " + std::to_string(samples.cols()) +
                                                "-dimensional samples for " + std::to_string(centroids.cols()) +
                                                "-dimensional centroids");
  Assignment a;
  if (samples.rows() == 0) return {};
  assign(samples, centroids.cast<float>(), a);
  return std::move(a.label);
}

Samples gather_rows(const Samples& rows, const std::vector<std::size_t>& index) {
  Samples out(static_cast<Eigen::Index>(index.size()), rows.cols());
  parallel_for(index.size(), [&](std::size_t i) {
    out.row(static_cast<Eigen::Index>(i)) = rows.row(static_cast<Eigen::Index>(index[i]));
  });
  return out;
}

}  // namespace medmesh::regression
