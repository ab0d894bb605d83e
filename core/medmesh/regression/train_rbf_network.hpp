#pragma once
// Training of one RBF network (the paper's eq. 12): all of W, b, a jointly by full-batch L-BFGS (LBFGS++,
// m = 10), λ = 0.02, 20 % validation split, early stopping with patience 5, best parameters restored.
#include <cstdint>
#include <vector>

#include "medmesh/progress.hpp"
#include "medmesh/regression/rbf_network.hpp"

namespace medmesh::regression {

struct RbfTrainingParams {
  int hidden = 32;                   // N_r [proposal: 32–64, chosen by validation]
  double lambda = 0.02;              // [paper], with the mean-over-samples data term (docs/algorithms.md)
  double validation_fraction = 0.2;  // [paper]
  int max_iterations = 200;          // L-BFGS iterations
  int patience = 5;                  // consecutive iterations without a new best validation loss that stop training
  int lbfgs_memory = 10;
  std::uint64_t seed = 1;
};

struct RbfTrainingReport {
  int iterations = 0;                 // L-BFGS iterations run
  int best_iteration = 0;             // the restored one
  double train_loss = 0.0;            // data term (mean ‖Λ(y) − n‖²) at the best iteration, training rows
  double validation_loss = 0.0;       // same on the validation rows
  double validation_angle_deg = 0.0;  // mean angle between Λ(y) and n on the validation rows
  std::size_t train_samples = 0;
  std::size_t validation_samples = 0;
};

// The deterministic split train_rbf_network uses: round(fraction · samples) validation rows drawn
// uniformly for the seed; both index lists ascending. Needs 0 < fraction < 1 and 2 or more samples.
struct TrainValidationSplit {
  std::vector<std::size_t> train;
  std::vector<std::size_t> validation;
};
TrainValidationSplit split_train_validation(std::size_t samples, double validation_fraction, std::uint64_t seed);

// descriptors: raw rows (this function fits mean/scale), targets: unit rows, same count.
// Initialisation: w ~ N(0, 1/dims), b ~ U(−1, 1), a by one ridge solve (docs/algorithms.md, "Clustering,
// networks and training"). Progress is reported per L-BFGS iteration. Deterministic for a seed. Throws
// InvalidArgument on mismatched sizes or fewer than 10 samples.
RbfNetwork train_rbf_network(const Samples& descriptors, const Samples& targets, const RbfTrainingParams& params,
                             RbfTrainingReport* report = nullptr, const Progress& progress = {});

}  // namespace medmesh::regression
