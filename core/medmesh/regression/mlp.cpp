// The slice prior's regressor (docs/algorithms.md, "Learned slice prior"). Written over Eigen rather
// than taken from a library: Debian has no C++ neural-network package that is small, CPU-only and
// deterministic, and a two-layer tanh network with Adam is a page of matrix products.
#include "medmesh/regression/mlp.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/regression/train_rbf_network.hpp"

namespace medmesh::regression {
namespace {

using Activations = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Activations of every layer for standardised rows: values[0] = the rows, values.back() = outputs.
std::vector<Activations> mlp_forward(const Mlp& network, const Activations& standardised) {
  std::vector<Activations> values{standardised};
  const std::size_t layers = network.weights.size();
  for (std::size_t l = 0; l < layers; ++l) {
    Activations next = values.back() * network.weights[l].transpose();
    next.rowwise() += network.biases[l].transpose();
    if (l + 1 < layers) next = next.array().tanh().matrix();
    values.push_back(std::move(next));
  }
  return values;
}

Activations mlp_standardise(const Mlp& network, const Samples& rows) {
  return ((rows.rowwise() - network.mean.transpose()).array().rowwise() * network.scale.transpose().array()).matrix();
}

// Root mean square of gate ∘ f − targets over the rows.
double gated_rmse(const Mlp& network, const Samples& rows, const Eigen::VectorXf& targets,
                  const Eigen::VectorXf& gate) {
  if (rows.rows() == 0) return 0.0;
  const Eigen::VectorXf out = evaluate(network, rows);
  return std::sqrt((out.cwiseProduct(gate) - targets).cast<double>().squaredNorm() / double(rows.rows()));
}

struct AdamState {
  std::vector<Eigen::MatrixXf> mw, vw;
  std::vector<Eigen::VectorXf> mb, vb;
  int step = 0;
};

}  // namespace

void check_shapes(const Mlp& network) {
  require_argument(network.inputs() > 0 && network.scale.size() == network.mean.size(),
                   "MLP: input standardisation is empty or inconsistent");
  require_argument(!network.weights.empty() && network.weights.size() == network.biases.size(),
                   "MLP: needs one bias per weight layer");
  Eigen::Index width = network.inputs();
  for (std::size_t l = 0; l < network.weights.size(); ++l) {
    require_argument(network.weights[l].cols() == width && network.biases[l].size() == network.weights[l].rows() &&
                         network.weights[l].rows() > 0,
                     "MLP: layer " + std::to_string(l) + " does not chain with the one before");
    width = network.weights[l].rows();
  }
  require_argument(width == 1, "MLP: the last layer must have one output");
}

Eigen::VectorXf evaluate(const Mlp& network, const Samples& rows) {
  if (rows.rows() == 0) return {};
  return mlp_forward(network, mlp_standardise(network, rows)).back().col(0);
}

Mlp train_mlp(const Samples& rows, const Eigen::VectorXf& targets, const Eigen::VectorXf& gate,
              const MlpTrainingParams& params, MlpTrainingReport* report, const Progress& progress) {
  require_argument(rows.rows() == targets.size() && rows.rows() == gate.size(),
                   "MLP training: rows, targets and gates differ in count");
  require_argument(rows.rows() >= 20 && rows.cols() >= 1, "MLP training: needs 20 or more rows");
  require_argument(params.epochs >= 1 && params.batch >= 1 && params.learning_rate > 0 && params.weight_decay >= 0,
                   "MLP training: epochs, batch and learning rate must be positive");
  for (const int h : params.hidden) require_argument(h >= 1, "MLP training: hidden layers need a width");

  const TrainValidationSplit split =
      split_train_validation(static_cast<std::size_t>(rows.rows()), params.validation_fraction, params.seed);
  const Samples train_rows = gather_rows(rows, split.train);
  const Samples validation_rows = gather_rows(rows, split.validation);
  const Eigen::VectorXf train_targets = targets(split.train), train_gate = gate(split.train);
  const Eigen::VectorXf validation_targets = targets(split.validation), validation_gate = gate(split.validation);

  Mlp net;
  const Eigen::VectorXd mean = train_rows.cast<double>().colwise().mean().transpose();
  const Eigen::VectorXd sd =
      ((train_rows.cast<double>().rowwise() - mean.transpose()).colwise().squaredNorm().transpose() /
       double(train_rows.rows()))
          .cwiseSqrt();
  net.mean = mean.cast<float>();
  net.scale = sd.cwiseMax(1e-6).cwiseInverse().cast<float>();
  std::mt19937_64 rng(params.seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<int> widths{static_cast<int>(rows.cols())};
  widths.insert(widths.end(), params.hidden.begin(), params.hidden.end());
  widths.push_back(1);
  AdamState adam;
  for (std::size_t l = 0; l + 1 < widths.size(); ++l) {
    const float sigma = 1.0f / std::sqrt(float(widths[l]));  // Xavier-like for tanh
    Eigen::MatrixXf w(widths[l + 1], widths[l]);
    for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = sigma * normal(rng);
    net.weights.push_back(w);
    net.biases.push_back(Eigen::VectorXf::Zero(widths[l + 1]));
    adam.mw.push_back(Eigen::MatrixXf::Zero(w.rows(), w.cols()));
    adam.vw.push_back(adam.mw.back());
    adam.mb.push_back(Eigen::VectorXf::Zero(w.rows()));
    adam.vb.push_back(adam.mb.back());
  }

  const Activations train_standardised = mlp_standardise(net, train_rows);
  const std::size_t n = split.train.size();
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  MlpTrainingReport r;
  r.train_samples = n;
  r.validation_samples = split.validation.size();
  r.validation_rmse_zero = std::sqrt(validation_targets.cast<double>().squaredNorm() /
                                     std::max<double>(1.0, double(validation_targets.size())));
  double best = gated_rmse(net, validation_rows, validation_targets, validation_gate);
  Mlp best_net = net;
  int stall = 0;
  float rate = static_cast<float>(params.learning_rate);
  const float b1 = 0.9f, b2 = 0.999f, eps = 1e-8f;
  const std::size_t layers = net.weights.size();
  for (int epoch = 1; epoch <= params.epochs; ++epoch) {
    for (std::size_t i = n; i > 1; --i)  // Fisher–Yates with the seeded engine: same order everywhere
      std::swap(order[i - 1], order[std::uniform_int_distribution<std::size_t>(0, i - 1)(rng)]);
    for (std::size_t start = 0; start < n; start += static_cast<std::size_t>(params.batch)) {
      const std::size_t count = std::min<std::size_t>(static_cast<std::size_t>(params.batch), n - start);
      Activations x(static_cast<Eigen::Index>(count), train_standardised.cols());
      Eigen::VectorXf y(static_cast<Eigen::Index>(count)), g(static_cast<Eigen::Index>(count));
      for (std::size_t i = 0; i < count; ++i) {
        const auto row = static_cast<Eigen::Index>(order[start + i]);
        x.row(static_cast<Eigen::Index>(i)) = train_standardised.row(row);
        y[static_cast<Eigen::Index>(i)] = train_targets[row];
        g[static_cast<Eigen::Index>(i)] = train_gate[row];
      }
      const std::vector<Activations> values = mlp_forward(net, x);
      // d(mean squared error)/d(output) = 2 (g f − y) g / count.
      Activations delta = (2.0f / float(count)) * ((values.back().col(0).cwiseProduct(g) - y).cwiseProduct(g)).eval();
      ++adam.step;
      const float c1 = 1.0f - std::pow(b1, float(adam.step)), c2 = 1.0f - std::pow(b2, float(adam.step));
      for (std::size_t l = layers; l-- > 0;) {
        Eigen::MatrixXf grad_w = delta.transpose() * values[l];
        grad_w += float(2 * params.weight_decay) * net.weights[l];
        const Eigen::VectorXf grad_b = delta.colwise().sum().transpose();
        if (l > 0) {
          delta = ((delta * net.weights[l]).array() * (1.0f - values[l].array().square())).matrix();
        }
        adam.mw[l] = b1 * adam.mw[l] + (1 - b1) * grad_w;
        adam.vw[l] = b2 * adam.vw[l] + (1 - b2) * grad_w.cwiseAbs2();
        adam.mb[l] = b1 * adam.mb[l] + (1 - b1) * grad_b;
        adam.vb[l] = b2 * adam.vb[l] + (1 - b2) * grad_b.cwiseAbs2();
        net.weights[l].array() -= rate * (adam.mw[l].array() / c1) / ((adam.vw[l].array() / c2).sqrt() + eps);
        net.biases[l].array() -= rate * (adam.mb[l].array() / c1) / ((adam.vb[l].array() / c2).sqrt() + eps);
      }
    }
    const double loss = gated_rmse(net, validation_rows, validation_targets, validation_gate);
    r.epochs = epoch;
    if (loss < best) {
      best = loss;
      best_net = net;
      r.best_epoch = epoch;
      stall = 0;
    } else if (++stall >= params.patience) {
      break;
    } else if (stall % 2 == 0) {
      rate *= 0.5f;
    }
    progress.report("MLP training", double(epoch) / params.epochs);
  }
  r.validation_rmse = best;
  r.train_rmse = gated_rmse(best_net, train_rows, train_targets, train_gate);
  if (report) *report = r;
  return best_net;
}

}  // namespace medmesh::regression
