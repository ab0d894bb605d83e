// Training for the paper's eq. 12 (docs/algorithms.md): full-batch L-BFGS (m = 10) on W, b, a jointly with
// λ = 0.02, validation on 20 % of the rows every iteration, patience 5, the best validation iterate restored.
#include "medmesh/regression/train_rbf_network.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

#include <LBFGS.h>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::regression {
namespace {

// Ends the run once ‖g‖ ≤ ε·max(1, ‖θ‖): the loss is evaluated in float, so smaller is noise.
constexpr double kGradientTolerance = 1e-6;

// Per-dimension mean and 1 / max(σ, 1e-8) of the training rows (the S̄ of eq. 11), two passes in double.
void fit_standardisation(const Samples& rows, RbfNetwork& network) {
  const double n = static_cast<double>(rows.rows());
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(rows.cols());
  for (Eigen::Index r = 0; r < rows.rows(); ++r) mean += rows.row(r).transpose().cast<double>();
  mean /= n;
  Eigen::VectorXd var = Eigen::VectorXd::Zero(rows.cols());
  for (Eigen::Index r = 0; r < rows.rows(); ++r) var += (rows.row(r).transpose().cast<double>() - mean).cwiseAbs2();
  network.mean = mean;
  network.scale = (var / n).cwiseSqrt().cwiseMax(1e-8).cwiseInverse();
}

double mean_angle_deg(const Samples& predicted, const Samples& targets) {
  double sum = 0.0;
  for (Eigen::Index r = 0; r < predicted.rows(); ++r) {
    const double c = std::clamp(static_cast<double>(predicted.row(r).dot(targets.row(r))), -1.0, 1.0);
    sum += std::acos(c);
  }
  return predicted.rows() ? sum / static_cast<double>(predicted.rows()) * 180.0 / std::numbers::pi : 0.0;
}

}  // namespace

TrainValidationSplit split_train_validation(std::size_t samples, double validation_fraction, std::uint64_t seed) {
  require_argument(validation_fraction > 0.0 && validation_fraction < 1.0, "validation fraction must lie in (0, 1)");
  require_argument(samples >= 2, "a train/validation split needs at least 2 samples");
  const auto held_out = std::clamp<std::size_t>(
      static_cast<std::size_t>(std::llround(validation_fraction * static_cast<double>(samples))), 1, samples - 1);
  std::vector<std::size_t> order(samples);
  for (std::size_t i = 0; i < samples; ++i) order[i] = i;
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < held_out; ++i)  // partial Fisher–Yates: order[0, held_out) is the draw
    std::swap(order[i], order[std::uniform_int_distribution<std::size_t>(i, samples - 1)(rng)]);
  std::vector<bool> is_validation(samples, false);
  for (std::size_t i = 0; i < held_out; ++i) is_validation[order[i]] = true;
  TrainValidationSplit split;
  split.validation.reserve(held_out);
  split.train.reserve(samples - held_out);
  for (std::size_t i = 0; i < samples; ++i) (is_validation[i] ? split.validation : split.train).push_back(i);
  return split;
}

RbfNetwork train_rbf_network(const Samples& descriptors, const Samples& targets, const RbfTrainingParams& params,
                             RbfTrainingReport* report, const Progress& progress) {
  require_argument(descriptors.rows() == targets.rows(), "RBF training: " + std::to_string(descriptors.rows()) +
                                                             " descriptors but " + std::to_string(targets.rows()) +
                                                             " targets");
  require_argument(targets.cols() == 3, "RBF training: targets must be 3-vectors");
  require_argument(descriptors.cols() >= 1, "RBF training: descriptors have no dimensions");
  require_argument(descriptors.rows() >= 10,
                   "RBF training: needs at least 10 samples, got " + std::to_string(descriptors.rows()));
  require_argument(params.hidden >= 1 && params.max_iterations >= 0 && params.patience >= 1 && params.lbfgs_memory >= 1,
                   "RBF training: hidden, patience and L-BFGS memory must be positive");
  require_argument(params.lambda >= 0.0, "RBF training: λ must be non-negative");
  require_argument(descriptors.allFinite() && targets.allFinite(), "RBF training: samples contain NaN or infinity");

  const TrainValidationSplit split =
      split_train_validation(static_cast<std::size_t>(descriptors.rows()), params.validation_fraction, params.seed);
  const Samples train_raw = gather_rows(descriptors, split.train);
  const Samples train_targets = gather_rows(targets, split.train);
  const Samples validation_raw = gather_rows(descriptors, split.validation);
  const Samples validation_targets = gather_rows(targets, split.validation);

  RbfNetwork network;
  fit_standardisation(train_raw, network);
  const Samples train_x = standardise(network, train_raw);
  const Samples validation_x = standardise(network, validation_raw);

  const int hidden = params.hidden;
  const auto dims = static_cast<int>(descriptors.cols());
  std::mt19937_64 rng(params.seed);
  std::normal_distribution<double> weight(0.0, std::sqrt(1.0 / dims));
  std::uniform_real_distribution<double> bias(-1.0, 1.0);
  network.weights.resize(hidden, dims);
  for (int k = 0; k < hidden; ++k)
    for (int j = 0; j < dims; ++j) network.weights(k, j) = weight(rng);
  network.bias.resize(hidden);
  for (int k = 0; k < hidden; ++k) network.bias[k] = bias(rng);
  network.output = Eigen::MatrixXd::Zero(hidden, 3);
  // The same λ as the loss's penalty keeps the least-squares start consistent with the objective.
  fit_output_weights(network, train_x, train_targets, std::max(params.lambda, 1e-8));

  RbfNetwork work = network;
  auto objective = [&](const Eigen::VectorXd& theta, Eigen::VectorXd& gradient) {
    unpack_parameters(theta, work);
    return rbf_loss(work, train_x, train_targets, params.lambda, &gradient);
  };
  auto validation_loss = [&](const Eigen::VectorXd& theta) {
    unpack_parameters(theta, work);
    return rbf_loss(work, validation_x, validation_targets, 0.0);
  };

  // LBFGS++'s LBFGSSolver::minimize has no per-iteration hook, and early stopping must see every
  // accepted iterate without dropping the curvature history. So this loop is LBFGSSolver's own
  // (same line search, same two-loop recursion from LBFGSpp::BFGSMat) with the validation check
  // after each accepted step.
  LBFGSpp::LBFGSParam<double> lbfgs;
  lbfgs.m = params.lbfgs_memory;
  // Wolfe curvature keeps sᵀy > 0, so the BFGS update stays positive definite.
  lbfgs.linesearch = LBFGSpp::LBFGS_LINESEARCH_BACKTRACKING_STRONG_WOLFE;
  lbfgs.check_param();
  LBFGSpp::BFGSMat<double> bfgs;
  Eigen::VectorXd theta = pack_parameters(network), gradient, previous_theta, previous_gradient;
  bfgs.reset(static_cast<int>(theta.size()), lbfgs.m);
  double loss = objective(theta, gradient);

  Eigen::VectorXd best_theta = theta;
  double best_validation = validation_loss(theta);
  int best_iteration = 0, iterations = 0, since_best = 0;
  Eigen::VectorXd direction = -gradient;
  double step = 1.0 / std::max(direction.norm(), 1e-300);
  progress.report("train network", 0.0);
  for (int k = 1; k <= params.max_iterations; ++k) {
    if (gradient.norm() <= kGradientTolerance * std::max(1.0, theta.norm())) break;
    previous_theta = theta;
    previous_gradient = gradient;
    try {
      LBFGSpp::LineSearchBacktracking<double>::LineSearch(objective, loss, theta, gradient, step, direction,
                                                          previous_theta, lbfgs);
    } catch (const Error&) {
      throw;
    } catch (const std::runtime_error&) {
      // No acceptable step along the direction (float-precision floor reached): keep what we have.
      break;
    } catch (const std::logic_error&) {  // rounding made the direction non-descending: same floor
      break;
    }
    iterations = k;
    const double v = validation_loss(theta);
    // Patience counts iterations without a new best, so a slow oscillating rise also stops.
    if (v < best_validation) {
      best_validation = v, best_theta = theta, best_iteration = k, since_best = 0;
    } else if (++since_best >= params.patience) {
      break;
    }
    progress.report("train network", static_cast<double>(k) / params.max_iterations);
    bfgs.add_correction(theta - previous_theta, gradient - previous_gradient);
    bfgs.apply_Hv(gradient, -1.0, direction);
    step = 1.0;
  }

  unpack_parameters(best_theta, network);
  if (report) {
    report->iterations = iterations;
    report->best_iteration = best_iteration;
    report->train_loss = rbf_loss(network, train_x, train_targets, 0.0);
    report->validation_loss = best_validation;
    report->validation_angle_deg = mean_angle_deg(evaluate(network, validation_raw), validation_targets);
    report->train_samples = split.train.size();
    report->validation_samples = split.validation.size();
  }
  progress.report("train network", 1.0);
  return network;
}

}  // namespace medmesh::regression
