#pragma once
// One cluster's regressor (the paper's eq. 11): y = Σ_k exp(−(w_kᵀ S̄ − b_k)²) a_k, output Λ(y) = y/‖y‖, S̄
// the descriptor standardised with the cluster's mean and deviation (also eq. 11; docs/algorithms.md,
// "Clustering, networks and training").
#include <Eigen/Core>

#include "medmesh/regression/kmeans.hpp"

namespace medmesh::regression {

struct RbfNetwork {
  Eigen::VectorXd mean;     // dims: per-dimension mean of the cluster's training descriptors
  Eigen::VectorXd scale;    // dims: 1 / max(σ, 1e-8)
  Eigen::MatrixXd weights;  // hidden × dims (w_k as rows)
  Eigen::VectorXd bias;     // hidden (b_k)
  Eigen::MatrixXd output;   // hidden × 3 (a_k as rows)

  int hidden() const { return static_cast<int>(weights.rows()); }
  int dims() const { return static_cast<int>(weights.cols()); }
};

// Unit outputs for raw (unstandardised) descriptor rows, as dense matrix products (float GEMM).
// A row whose ‖y‖ < 1e-12 comes back as zeros: the caller keeps its input normal there.
Samples evaluate(const RbfNetwork& network, const Samples& descriptors);

// Loss of the paper's eq. 12 with the data term as a mean over samples (docs/algorithms.md), on standardised rows:
// E = (1/N) Σ ‖Λ(y_i) − n_i‖² + λ (Σ‖w_k‖² + b_k² + ‖a_k‖²). Fills the gradient in
// parameter order [weights row-major, bias, output row-major] when `gradient` is not null.
double rbf_loss(const RbfNetwork& network, const Samples& standardised, const Samples& targets, double lambda,
                Eigen::VectorXd* gradient = nullptr);

// The loss above computes in float matrix products with double sums; Double is the all-double
// reference (gradient checks, small problems). Same result up to float rounding.
enum class LossPrecision { Float, Double };
double rbf_loss(const RbfNetwork& network, const Samples& standardised, const Samples& targets, double lambda,
                Eigen::VectorXd* gradient, LossPrecision precision);

// (S − mean) ∘ scale per row: the network's input representation.
Samples standardise(const RbfNetwork& network, const Samples& descriptors);

// Sets the output layer a to the ridge least-squares solution of H a ≈ targets on standardised
// rows, minimising (1/N)‖H a − n‖² + ridge ‖a‖² (train_rbf_network's initialisation); W and b stay.
void fit_output_weights(RbfNetwork& network, const Samples& standardised, const Samples& targets, double ridge);

// Parameter vector ↔ network (same order as the gradient); mean/scale untouched.
Eigen::VectorXd pack_parameters(const RbfNetwork& network);
void unpack_parameters(const Eigen::VectorXd& parameters, RbfNetwork& network);

}  // namespace medmesh::regression
