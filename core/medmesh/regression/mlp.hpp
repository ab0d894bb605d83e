#pragma once
// A small multilayer perceptron over Eigen for scalar regression (the slice prior of
// docs/algorithms.md, "Learned slice prior"): standardised inputs, tanh hidden layers, linear output.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "medmesh/progress.hpp"
#include "medmesh/regression/kmeans.hpp"

namespace medmesh::regression {

struct Mlp {
  Eigen::VectorXf mean;   // inputs: per-dimension training mean
  Eigen::VectorXf scale;  // inputs: 1 / max(σ, 1e-6)
  // Layer l maps layer l's values to layer l+1's: weights[l] is out × in. Hidden layers apply tanh;
  // the last layer has one output and none.
  std::vector<Eigen::MatrixXf> weights;
  std::vector<Eigen::VectorXf> biases;

  int inputs() const { return static_cast<int>(mean.size()); }
};

// Throws InvalidArgument unless the layers chain from inputs() to one output.
void check_shapes(const Mlp& network);

// One output per raw (unstandardised) row, as dense float matrix products.
Eigen::VectorXf evaluate(const Mlp& network, const Samples& rows);

struct MlpTrainingParams {
  std::vector<int> hidden{16, 16};
  int epochs = 40;
  int batch = 512;
  double learning_rate = 3e-3;  // Adam (Kingma & Ba 2015), β = (0.9, 0.999), halved on a stall
  double weight_decay = 1e-6;   // L2 on the weights, not the biases
  double validation_fraction = 0.2;
  int patience = 6;  // epochs without a new best validation loss that end training
  std::uint64_t seed = 1;
};

struct MlpTrainingReport {
  int epochs = 0;
  int best_epoch = 0;
  double train_rmse = 0.0;            // of gate ∘ f against the targets, at the best epoch
  double validation_rmse = 0.0;       // the same on the validation rows
  double validation_rmse_zero = 0.0;  // predicting 0 on the validation rows: what the network removed
  std::size_t train_samples = 0;
  std::size_t validation_samples = 0;
};

// Fits targets ≈ gate ∘ f(rows) on mean squared error by minibatch Adam, the gate a fixed per-row
// factor (1 for plain regression); keeps the parameters of the best validation epoch.
// Deterministic for a seed. Throws InvalidArgument on mismatched sizes or fewer than 20 rows.
Mlp train_mlp(const Samples& rows, const Eigen::VectorXf& targets, const Eigen::VectorXf& gate,
              const MlpTrainingParams& params = {}, MlpTrainingReport* report = nullptr, const Progress& progress = {});

}  // namespace medmesh::regression
