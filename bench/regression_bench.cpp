// RBF network cost at the project's scale: one loss + gradient on 500k × 27 standardised rows with
// 32 hidden nodes (the L-BFGS inner step, run once or a few times per iteration), and evaluation.
#include <benchmark/benchmark.h>

#include <random>

#include "medmesh/regression/kmeans.hpp"
#include "medmesh/regression/rbf_network.hpp"

namespace {

using namespace medmesh::regression;

constexpr int kRows = 500'000, kDims = 27, kHidden = 32;

struct Problem {
  Samples x, targets;
  RbfNetwork network;
};

const Problem& problem() {
  static const Problem p = [] {
    Problem q;
    std::mt19937_64 rng(1);
    std::normal_distribution<float> g(0.0f, 1.0f);
    q.x = Samples::NullaryExpr(kRows, kDims, [&] { return g(rng); });
    q.targets = Samples::NullaryExpr(kRows, 3, [&] { return g(rng); }).rowwise().normalized();
    std::normal_distribution<double> w(0.0, 1.0 / std::sqrt(double(kDims)));
    q.network.mean = Eigen::VectorXd::Zero(kDims);
    q.network.scale = Eigen::VectorXd::Ones(kDims);
    q.network.weights = Eigen::MatrixXd::NullaryExpr(kHidden, kDims, [&] { return w(rng); });
    q.network.bias = Eigen::VectorXd::NullaryExpr(kHidden, [&] { return w(rng); });
    q.network.output = Eigen::MatrixXd::NullaryExpr(kHidden, 3, [&] { return w(rng); });
    return q;
  }();
  return p;
}

void BM_RbfLossGradient(benchmark::State& state) {
  const Problem& p = problem();
  Eigen::VectorXd gradient;
  for (auto _ : state) benchmark::DoNotOptimize(rbf_loss(p.network, p.x, p.targets, 0.02, &gradient));
  state.counters["rows"] = kRows;
}
BENCHMARK(BM_RbfLossGradient)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

void BM_RbfLossGradientDouble(benchmark::State& state) {
  const Problem& p = problem();
  Eigen::VectorXd gradient;
  for (auto _ : state)
    benchmark::DoNotOptimize(rbf_loss(p.network, p.x, p.targets, 0.02, &gradient, LossPrecision::Double));
}
BENCHMARK(BM_RbfLossGradientDouble)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

void BM_RbfEvaluate(benchmark::State& state) {
  const Problem& p = problem();
  for (auto _ : state) benchmark::DoNotOptimize(evaluate(p.network, p.x).data());
}
BENCHMARK(BM_RbfEvaluate)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

}  // namespace
