// The slice prior's small MLP: fits a known smooth function far below predicting zero, learns the
// gated function when its targets carry a per-row gate, is deterministic per seed, and rejects
// layers that do not chain.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "medmesh/error.hpp"
#include "medmesh/regression/mlp.hpp"
#include "medmesh/regression/train_rbf_network.hpp"
#include "test_support.hpp"

namespace medmesh::regression {
namespace {

struct Problem {
  Samples rows;
  Eigen::VectorXf truth;  // f(rows)
  Eigen::VectorXf gate;
};

// f(x) = sin(x₀) + 0.5 x₁ x₂ + 3 on standard normal rows (the offset tests the output bias), with
// inputs shifted and scaled per column (tests the standardisation).
Problem smooth_problem(Eigen::Index n, std::uint64_t seed, bool gated) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  std::uniform_real_distribution<float> unit(0.2f, 1.0f);
  Problem p{Samples(n, 3), Eigen::VectorXf(n), Eigen::VectorXf::Ones(n)};
  for (Eigen::Index i = 0; i < n; ++i) {
    const float x0 = gauss(rng), x1 = gauss(rng), x2 = gauss(rng);
    p.rows.row(i) << 10.0f + 4.0f * x0, -3.0f + 0.1f * x1, x2;
    p.truth[i] = std::sin(x0) + 0.5f * x1 * x2 + 3.0f;
    if (gated) p.gate[i] = unit(rng);
  }
  return p;
}

double rmse(const Eigen::VectorXf& a, const Eigen::VectorXf& b) {
  return std::sqrt((a - b).squaredNorm() / double(a.size()));
}

TEST(Mlp, LearnsASmoothFunctionFarBelowPredictingZero) {
  const Problem p = smooth_problem(8000, 5, false);
  MlpTrainingParams params;
  params.epochs = 200;
  MlpTrainingReport report;
  const Mlp net = train_mlp(p.rows, p.truth, p.gate, params, &report);
  EXPECT_EQ(report.train_samples + report.validation_samples, 8000u);
  EXPECT_GT(report.validation_rmse_zero, 3.0);  // the offset alone
  const auto split = split_train_validation(8000, params.validation_fraction, params.seed);
  Samples validation(static_cast<Eigen::Index>(split.validation.size()), 3);
  Eigen::VectorXf validation_truth(validation.rows());
  for (Eigen::Index i = 0; i < validation.rows(); ++i) {
    validation.row(i) = p.rows.row(split.validation[static_cast<std::size_t>(i)]);
    validation_truth[i] = p.truth[split.validation[static_cast<std::size_t>(i)]];
  }
  const double fitted = rmse(evaluate(net, validation), validation_truth);
  EXPECT_NEAR(fitted, report.validation_rmse, 1e-3);
  // Measured: 0.080 against 3.2 for predicting zero (the spread of f alone is 0.82).
  EXPECT_LT(fitted, 0.12);
}

TEST(Mlp, GatedTargetsTeachTheUngatedFunctionAndSameSeedSameWeights) {
  Problem p = smooth_problem(6000, 6, true);
  const Eigen::VectorXf targets = p.gate.cwiseProduct(p.truth);
  MlpTrainingParams params;
  params.epochs = 200;
  const Mlp a = train_mlp(p.rows, targets, p.gate, params);
  const Mlp b = train_mlp(p.rows, targets, p.gate, params);
  ASSERT_EQ(a.weights.size(), 3u);  // two hidden layers and the output
  for (std::size_t l = 0; l < a.weights.size(); ++l) {
    EXPECT_EQ(a.weights[l], b.weights[l]);
    EXPECT_EQ(a.biases[l], b.biases[l]);
  }
  EXPECT_LT(rmse(evaluate(a, p.rows), p.truth), 0.12);  // f itself, not gate · f (measured 0.077)
  params.seed = 2;
  EXPECT_NE(train_mlp(p.rows, targets, p.gate, params).weights[0], a.weights[0]);
}

TEST(Mlp, RejectsLayersThatDoNotChainAndTooFewRows) {
  const Problem p = smooth_problem(200, 7, false);
  MlpTrainingParams params;
  params.epochs = 2;
  Mlp net = train_mlp(p.rows, p.truth, p.gate, params);
  EXPECT_NO_THROW(check_shapes(net));
  Mlp wide_output = net;
  wide_output.weights.back() = Eigen::MatrixXf::Zero(2, wide_output.weights.back().cols());
  wide_output.biases.back() = Eigen::VectorXf::Zero(2);
  EXPECT_EQ(test::thrown_kind([&] { check_shapes(wide_output); }), ErrorKind::InvalidArgument);
  Mlp broken_chain = net;
  broken_chain.weights[1] = Eigen::MatrixXf::Zero(16, 5);
  EXPECT_EQ(test::thrown_kind([&] { check_shapes(broken_chain); }), ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([&] { train_mlp(p.rows.topRows(10), p.truth.head(10), p.gate.head(10), params); }),
            ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([&] { train_mlp(p.rows, p.truth.head(50), p.gate, params); }),
            ErrorKind::InvalidArgument);
}

}  // namespace
}  // namespace medmesh::regression
