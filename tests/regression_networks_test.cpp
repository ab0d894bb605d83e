// k-means, RBF network loss/gradient, L-BFGS training with early stopping, and the per-cluster
// regressor, on synthetic data with known structure.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <string>

#include <tbb/global_control.h>

#include "medmesh/error.hpp"
#include "medmesh/regression/kmeans.hpp"
#include "medmesh/regression/normal_regressor.hpp"
#include "medmesh/regression/rbf_network.hpp"
#include "medmesh/regression/train_rbf_network.hpp"

using namespace medmesh;
using namespace medmesh::regression;

namespace {

constexpr int kDims = 27;

void expect_invalid(const std::function<void()>& call) {
  try {
    call();
    FAIL() << "expected InvalidArgument";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument) << e.what();
  }
}

Samples gaussian_rows(Eigen::Index n, Eigen::Index dims, std::mt19937_64& rng) {
  std::normal_distribution<float> g(0.0f, 1.0f);
  Samples x(n, dims);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < dims; ++j) x(i, j) = g(rng);
  return x;
}

Samples unit_rows(Samples v) {
  for (Eigen::Index i = 0; i < v.rows(); ++i) v.row(i).normalize();
  return v;
}

// A smooth, non-linear unit-vector field of 27-dim inputs.
Samples smooth_targets(const Samples& x) {
  std::mt19937_64 rng(77);
  const Samples u = unit_rows(gaussian_rows(3, x.cols(), rng));
  Samples v(x.rows(), 3);
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    const float p = x.row(i).dot(u.row(0)), q = x.row(i).dot(u.row(1)), r = x.row(i).dot(u.row(2));
    v.row(i) << 1.0f + std::tanh(p), std::sin(q), 0.6f * r;
  }
  return unit_rows(v);
}

double mean_angle_deg(const Samples& a, const Samples& b) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    sum += std::acos(std::clamp(static_cast<double>(a.row(i).dot(b.row(i))), -1.0, 1.0));
  return sum / static_cast<double>(a.rows()) * 180.0 / std::numbers::pi;
}

Samples rows_of(const Samples& x, const std::vector<std::size_t>& index) {
  Samples out(static_cast<Eigen::Index>(index.size()), x.cols());
  for (std::size_t i = 0; i < index.size(); ++i)
    out.row(static_cast<Eigen::Index>(i)) = x.row(static_cast<Eigen::Index>(index[i]));
  return out;
}

RbfNetwork random_network(int hidden, int dims, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  RbfNetwork n;
  n.mean = Eigen::VectorXd::Zero(dims);
  n.scale = Eigen::VectorXd::Ones(dims);
  n.weights = Eigen::MatrixXd::NullaryExpr(hidden, dims, [&] { return g(rng) / std::sqrt(dims); });
  n.bias = Eigen::VectorXd::NullaryExpr(hidden, [&] { return g(rng); });
  n.output = Eigen::MatrixXd::NullaryExpr(hidden, 3, [&] { return g(rng); });
  return n;
}

// 4 blobs (σ = 1) in 27 dims with centres about 40 apart, rows interleaved; truth[i] is the blob.
Samples blobs(int per_blob, std::vector<int>& truth, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Samples centres = 30.0f * unit_rows(gaussian_rows(4, kDims, rng));
  Samples x = gaussian_rows(4 * per_blob, kDims, rng);
  truth.resize(static_cast<std::size_t>(x.rows()));
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    truth[static_cast<std::size_t>(i)] = static_cast<int>(i % 4);
    x.row(i) += centres.row(i % 4);
  }
  return x;
}

// Each found cluster holds one blob only, and the map blob → cluster is one-to-one.
double purity(const std::vector<std::int32_t>& assignment, const std::vector<int>& truth) {
  std::map<std::int32_t, std::map<int, std::size_t>> counts;
  for (std::size_t i = 0; i < truth.size(); ++i) ++counts[assignment[i]][truth[i]];
  std::size_t majority = 0;
  std::set<int> blobs_seen;
  for (const auto& [cluster, by_blob] : counts) {
    std::size_t best = 0;
    int blob = -1;
    for (const auto& [b, c] : by_blob)
      if (c > best) best = c, blob = b;
    majority += best;
    blobs_seen.insert(blob);
  }
  return blobs_seen.size() == counts.size() ? static_cast<double>(majority) / truth.size() : 0.0;
}

}  // namespace

TEST(RbfLoss, GradientMatchesCentralDifferences) {
  std::mt19937_64 rng(3);
  const RbfNetwork net = random_network(6, 5, rng);
  const Samples x = gaussian_rows(80, 5, rng);
  const Samples t = unit_rows(gaussian_rows(80, 3, rng));
  const double lambda = 0.02;
  Eigen::VectorXd g;
  rbf_loss(net, x, t, lambda, &g, LossPrecision::Double);
  const Eigen::VectorXd theta = pack_parameters(net);
  ASSERT_EQ(g.size(), theta.size());
  Eigen::VectorXd fd(theta.size());
  RbfNetwork probe = net;
  const double h = 1e-5;
  for (Eigen::Index p = 0; p < theta.size(); ++p) {
    Eigen::VectorXd plus = theta, minus = theta;
    plus[p] += h;
    minus[p] -= h;
    unpack_parameters(plus, probe);
    const double fp = rbf_loss(probe, x, t, lambda, nullptr, LossPrecision::Double);
    unpack_parameters(minus, probe);
    const double fm = rbf_loss(probe, x, t, lambda, nullptr, LossPrecision::Double);
    fd[p] = (fp - fm) / (2 * h);
  }
  EXPECT_LT((fd - g).norm() / g.norm(), 1e-4);
  EXPECT_LT((fd - g).lpNorm<Eigen::Infinity>() / g.lpNorm<Eigen::Infinity>(), 1e-4);

  // The float GEMM path agrees with the double reference up to float rounding.
  Eigen::VectorXd gf;
  const double ef = rbf_loss(net, x, t, lambda, &gf);
  const double ed = rbf_loss(net, x, t, lambda, nullptr, LossPrecision::Double);
  EXPECT_NEAR(ef, ed, 1e-5 * ed);
  EXPECT_LT((gf - g).norm() / g.norm(), 1e-4);
}

TEST(RbfNetwork, PackUnpackRoundTripsAndEvaluateGivesUnitRows) {
  std::mt19937_64 rng(4);
  RbfNetwork net = random_network(7, 4, rng);
  const Eigen::VectorXd theta = pack_parameters(net);
  EXPECT_EQ(theta.size(), 7 * (4 + 4));
  EXPECT_EQ(theta[1], net.weights(0, 1));             // weights row-major first
  EXPECT_EQ(theta[7 * 4 + 2], net.bias[2]);           // then bias
  EXPECT_EQ(theta[7 * 4 + 7 + 4], net.output(1, 1));  // then output row-major
  RbfNetwork copy = net;
  copy.weights.setZero();
  unpack_parameters(theta, copy);
  EXPECT_EQ(copy.weights, net.weights);
  EXPECT_EQ(copy.output, net.output);

  net.mean = Eigen::VectorXd::Constant(4, 3.0);
  net.scale = Eigen::VectorXd::Constant(4, 0.5);
  const Samples raw = gaussian_rows(3000, 4, rng);
  const Samples y = evaluate(net, raw);
  ASSERT_EQ(y.rows(), raw.rows());
  for (Eigen::Index i = 0; i < y.rows(); ++i) EXPECT_NEAR(y.row(i).norm(), 1.0f, 1e-5f);
  // evaluate standardises exactly as standardise() does.
  EXPECT_LT((standardise(net, raw).row(5) - (raw.row(5).array() - 3.0f).matrix() * 0.5f).norm(), 1e-6f);

  // Activations that vanish give zero rows (the caller keeps its normal there).
  RbfNetwork dead = net;
  dead.output.setZero();
  EXPECT_EQ(evaluate(dead, raw).cwiseAbs().maxCoeff(), 0.0f);
}

TEST(KMeans, RecoversSeparatedBlobsDeterministically) {
  std::vector<int> truth;
  const Samples x = blobs(600, truth, 11);
  KMeansParams p;
  p.seed = 5;
  const KMeansResult a = kmeans(x, p);
  EXPECT_EQ(purity(a.assignment, truth), 1.0);
  EXPECT_EQ(a.centroids.rows(), 4);
  EXPECT_NEAR(a.inertia, kDims, 0.1 * kDims);  // σ = 1 per dimension around the true centres

  const KMeansResult again = kmeans(x, p);
  EXPECT_EQ(again.assignment, a.assignment);
  EXPECT_EQ(again.centroids, a.centroids);
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    const KMeansResult serial = kmeans(x, p);
    EXPECT_EQ(serial.assignment, a.assignment);
    EXPECT_EQ(serial.centroids, a.centroids);
  }
  EXPECT_EQ(nearest_centroid(a.centroids, x), a.assignment);

  // Fitting on a subsample still finds the blobs; the final assignment covers every row.
  p.max_fit_samples = 300;
  const KMeansResult sub = kmeans(x, p);
  ASSERT_EQ(sub.assignment.size(), truth.size());
  EXPECT_EQ(purity(sub.assignment, truth), 1.0);
}

TEST(TrainRbfNetwork, LearnsSmoothTargetWellBelowTrivialPredictor) {
  std::mt19937_64 rng(21);
  const Samples x = gaussian_rows(6000, kDims, rng);
  const Samples t = smooth_targets(x);
  RbfTrainingParams p;
  p.max_iterations = 150;
  RbfTrainingReport report;
  const RbfNetwork net = train_rbf_network(x, t, p, &report);
  EXPECT_EQ(report.validation_samples, 1200u);
  EXPECT_EQ(report.train_samples, 4800u);

  // Trivial predictor: the mean training direction everywhere.
  const auto split = split_train_validation(6000, p.validation_fraction, p.seed);
  Eigen::RowVector3f mean = rows_of(t, split.train).colwise().sum().normalized();
  const Samples val_t = rows_of(t, split.validation);
  Samples trivial(val_t.rows(), 3);
  trivial.rowwise() = mean;
  const double trivial_deg = mean_angle_deg(trivial, val_t);
  const double trained_deg = mean_angle_deg(evaluate(net, rows_of(x, split.validation)), val_t);
  EXPECT_NEAR(trained_deg, report.validation_angle_deg, 1e-6);
  // Measured: trivial 44.7°, trained 8.7° (early stop at iteration 36, best 31).
  EXPECT_GT(trivial_deg, 35.0);
  EXPECT_LT(trained_deg, 0.4 * trivial_deg);
  EXPECT_LT(report.validation_loss, report.train_loss + 0.05);  // no overfitting at 4800 rows
}

TEST(TrainRbfNetwork, IndependentOfThreadCount) {
  std::mt19937_64 rng(22);
  const Samples x = gaussian_rows(5000, kDims, rng);  // several row blocks
  const Samples t = smooth_targets(x);
  RbfTrainingParams p;
  p.max_iterations = 5;
  const Eigen::VectorXd parallel = pack_parameters(train_rbf_network(x, t, p));
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  EXPECT_EQ(pack_parameters(train_rbf_network(x, t, p)), parallel);
}

TEST(TrainRbfNetwork, EarlyStoppingRestoresBestValidationParameters) {
  // Few samples, many hidden nodes, no penalty and unrelated targets: validation worsens quickly.
  std::mt19937_64 rng(8);
  const Samples x = gaussian_rows(60, 6, rng);
  const Samples t = unit_rows(gaussian_rows(60, 3, rng));
  RbfTrainingParams p;
  p.hidden = 32;
  p.lambda = 0.0;
  p.patience = 3;
  std::vector<double> fractions;
  const Progress progress([&](std::string_view stage, double f) {
    EXPECT_EQ(stage, "train network");
    fractions.push_back(f);
    return true;
  });
  RbfTrainingReport report;
  const RbfNetwork net = train_rbf_network(x, t, p, &report, progress);
  ASSERT_LT(report.iterations, p.max_iterations);
  EXPECT_GE(report.best_iteration, 1);  // measured: best 1, stopped at 4
  EXPECT_EQ(report.iterations, report.best_iteration + p.patience);
  EXPECT_GE(fractions.size(), static_cast<std::size_t>(report.iterations));
  EXPECT_EQ(fractions.back(), 1.0);

  const auto split = split_train_validation(60, p.validation_fraction, p.seed);
  const double recomputed =
      rbf_loss(net, standardise(net, rows_of(x, split.validation)), rows_of(t, split.validation), 0.0);
  EXPECT_DOUBLE_EQ(report.validation_loss, recomputed);
  EXPECT_DOUBLE_EQ(report.train_loss,
                   rbf_loss(net, standardise(net, rows_of(x, split.train)), rows_of(t, split.train), 0.0));

  // Deterministic for the seed.
  const RbfNetwork again = train_rbf_network(x, t, p);
  EXPECT_EQ(pack_parameters(again), pack_parameters(net));
}

TEST(TrainValidationSplit, DisjointSortedAndSeeded) {
  const auto s = split_train_validation(1000, 0.2, 9);
  EXPECT_EQ(s.validation.size(), 200u);
  EXPECT_EQ(s.train.size(), 800u);
  EXPECT_TRUE(std::is_sorted(s.train.begin(), s.train.end()));
  std::set<std::size_t> all(s.train.begin(), s.train.end());
  all.insert(s.validation.begin(), s.validation.end());
  EXPECT_EQ(all.size(), 1000u);
  EXPECT_EQ(split_train_validation(1000, 0.2, 9).validation, s.validation);
  EXPECT_NE(split_train_validation(1000, 0.2, 10).validation, s.validation);
}

TEST(NormalRegressor, PredictsUnitRowsPerCluster) {
  std::vector<int> truth;
  Samples x = blobs(700, truth, 12);
  const Samples t = smooth_targets(x);
  RegressorTrainingParams p;
  p.network.max_iterations = 40;
  RegressorTrainingReport report;
  const NormalRegressor r = train_normal_regressor(x, t, p, &report);
  ASSERT_EQ(r.networks.size(), 4u);
  ASSERT_EQ(report.cluster_sizes.size(), 4u);
  for (const std::size_t size : report.cluster_sizes) EXPECT_EQ(size, 700u);
  const Samples y = predict(r, x);
  ASSERT_EQ(y.rows(), x.rows());
  for (Eigen::Index i = 0; i < y.rows(); ++i) ASSERT_NEAR(y.row(i).norm(), 1.0f, 1e-5f);
  // 80 % of the rows were training rows, fitted at least as well as the validation ones.
  EXPECT_LT(mean_angle_deg(y, t), 1.2 * report.validation_angle_deg);
  EXPECT_GT(report.validation_angle_deg, 0.0);
}

TEST(NormalRegressor, TinyClusterUsesTheWholeDataNetwork) {
  std::vector<int> truth;
  Samples x = blobs(300, truth, 13);
  // Three blobs plus five far outliers: 4-means gives the outliers a cluster of their own.
  Samples three(3 * 300 + 5, kDims);
  Eigen::Index k = 0;
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    if (truth[static_cast<std::size_t>(i)] != 3) three.row(k++) = x.row(i);
  std::mt19937_64 rng(2);
  for (int i = 0; i < 5; ++i) three.row(k++) = gaussian_rows(1, kDims, rng) + Samples::Constant(1, kDims, 200.0f);
  const Samples t = smooth_targets(three);
  RegressorTrainingParams p;
  p.network.max_iterations = 10;
  RegressorTrainingReport report;
  const NormalRegressor r = train_normal_regressor(three, t, p, &report);
  ASSERT_EQ(report.cluster_sizes.size(), 4u);
  const auto small =
      std::min_element(report.cluster_sizes.begin(), report.cluster_sizes.end()) - report.cluster_sizes.begin();
  EXPECT_EQ(report.cluster_sizes[static_cast<std::size_t>(small)], 5u);
  EXPECT_EQ(report.clusters[static_cast<std::size_t>(small)].train_samples +
                report.clusters[static_cast<std::size_t>(small)].validation_samples,
            static_cast<std::size_t>(three.rows()));
}

TEST(Regression, InvalidArgumentsAreRejected) {
  std::mt19937_64 rng(1);
  const Samples x = gaussian_rows(50, 4, rng);
  const Samples t = unit_rows(gaussian_rows(50, 3, rng));
  RbfTrainingParams p;
  p.max_iterations = 2;
  expect_invalid([&] { train_rbf_network(x, t.topRows(49), p); });
  expect_invalid([&] { train_rbf_network(x.topRows(9), t.topRows(9), p); });
  expect_invalid([&] { train_rbf_network(x, t.leftCols(2), p); });
  EXPECT_NO_THROW(train_rbf_network(x.topRows(10), t.topRows(10), p));

  KMeansParams k;
  expect_invalid([&] { kmeans(x.topRows(3), k); });
  k.clusters = 0;
  expect_invalid([&] { kmeans(x, k); });

  const RbfNetwork net = random_network(5, 4, rng);
  expect_invalid([&] { evaluate(net, gaussian_rows(3, 5, rng)); });
  expect_invalid([&] { rbf_loss(net, x, t.topRows(10), 0.02); });
  expect_invalid([&] { nearest_centroid(Eigen::MatrixXd::Zero(4, 3), x); });

  RegressorTrainingParams rp;
  expect_invalid([&] { train_normal_regressor(x, t.topRows(40), rp); });
  NormalRegressor r;
  r.centroids = Eigen::MatrixXd::Zero(1, 4);
  r.networks.push_back(net);
  expect_invalid([&] { predict(r, gaussian_rows(3, 6, rng)); });
}
