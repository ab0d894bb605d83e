// The paper's eq. 11–12 with the analytic gradient (chain rule through Λ and the Gaussians):
// z = S̄Wᵀ − b, h = exp(−z²), y = hA, ŷ = y/‖y‖.
// Rows go in blocks of 1024 through float GEMMs in parallel; per-block sums are added in block order.
#include "medmesh/regression/rbf_network.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::regression {
namespace {

// Big enough for efficient GEMMs, small enough that a block's activations stay in L2; fixed so that
// the block sums (and hence results) do not depend on the thread count.
constexpr Eigen::Index kBlockRows = 1024;
constexpr double kMinOutputNorm = 1e-12;

template <class S>
using Matrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S>
using RowMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class S>
using RowVector = Eigen::Matrix<S, 1, Eigen::Dynamic>;

void check_shape(const RbfNetwork& network) {
  require_argument(network.hidden() > 0 && network.dims() > 0, "RBF network: no hidden nodes or no input dimensions");
  require_argument(network.bias.size() == network.hidden(), "RBF network: bias size differs from the hidden count");
  require_argument(network.output.rows() == network.hidden() && network.output.cols() == 3,
                   "RBF network: output layer must be hidden × 3");
}

void check_standardisation(const RbfNetwork& network) {
  require_argument(network.mean.size() == network.dims() && network.scale.size() == network.dims(),
                   "RBF network: mean/scale size differs from the input dimension");
}

void check_rows(const RbfNetwork& network, const Samples& rows, const Samples* targets) {
  require_argument(rows.cols() == network.dims(), "RBF network: descriptor has " + std::to_string(rows.cols()) +
                                                      " dimensions, network expects " + std::to_string(network.dims()));
  if (targets)
    require_argument(targets->rows() == rows.rows() && targets->cols() == 3,
                     "RBF network: targets must be one 3-vector per descriptor row");
}

std::size_t block_count(Eigen::Index rows) { return static_cast<std::size_t>((rows + kBlockRows - 1) / kBlockRows); }

// The network's parameters in the working precision.
template <class S>
struct Layers {
  explicit Layers(const RbfNetwork& network)
      : w(network.weights.cast<S>()), b(network.bias.cast<S>().transpose()), a(network.output.cast<S>()) {}
  RowMatrix<S> w;  // hidden × dims
  RowVector<S> b;  // hidden
  Matrix<S> a;     // hidden × 3
};

// Forward pass of one block of standardised rows x: pre-activations z, activations h, outputs y.
template <class S>
void forward(const Layers<S>& layers, const RowMatrix<S>& x, Matrix<S>& z, Matrix<S>& h, Matrix<S>& y) {
  z.noalias() = x * layers.w.transpose();
  z.rowwise() -= layers.b;
  h = (-z.array().square()).exp().matrix();
  y.noalias() = h * layers.a;
}

template <class S>
RowMatrix<S> block_rows(const Samples& rows, Eigen::Index first, Eigen::Index count) {
  return rows.middleRows(first, count).template cast<S>();
}

template <class S>
double loss_in(const RbfNetwork& network, const Samples& x_all, const Samples& t_all, double lambda,
               Eigen::VectorXd* gradient) {
  const Layers<S> layers(network);
  const Eigen::Index n = x_all.rows(), hidden = network.hidden(), dims = network.dims();
  const Eigen::Index parameters = hidden * dims + hidden + 3 * hidden;
  const std::size_t blocks = block_count(n);
  const S inv_n = S(1) / static_cast<S>(n);
  std::vector<double> block_loss(blocks, 0.0);
  Eigen::MatrixXd partial(gradient ? parameters : 0, gradient ? static_cast<Eigen::Index>(blocks) : 0);

  parallel_for(
      blocks,
      [&](std::size_t k) {
        const Eigen::Index first = static_cast<Eigen::Index>(k) * kBlockRows;
        const Eigen::Index rows = std::min(kBlockRows, n - first);
        const RowMatrix<S> x = block_rows<S>(x_all, first, rows);
        Matrix<S> z, h, y;
        forward(layers, x, z, h, y);
        Matrix<S> dy(rows, 3);
        double loss = 0.0;
        for (Eigen::Index i = 0; i < rows; ++i) {
          const Eigen::Matrix<S, 1, 3> t = t_all.row(first + i).template cast<S>();
          const Eigen::Matrix<S, 1, 3> yi = y.row(i);
          const S norm = yi.norm();
          if (norm < kMinOutputNorm) {  // ŷ := 0 (the caller keeps its normal): constant loss, no gradient
            loss += static_cast<double>(t.squaredNorm());
            dy.row(i).setZero();
            continue;
          }
          const Eigen::Matrix<S, 1, 3> unit = yi / norm;
          const Eigen::Matrix<S, 1, 3> diff = unit - t;
          loss += static_cast<double>(diff.squaredNorm());
          // ∂E/∂y = Jᵀg with g = 2(ŷ − n)/N and J = (I − ŷŷᵀ)/‖y‖ (symmetric).
          const Eigen::Matrix<S, 1, 3> g = (S(2) * inv_n) * diff;
          dy.row(i) = (g - unit * unit.dot(g)) / norm;
        }
        block_loss[k] = loss;
        if (!gradient) return;
        const Matrix<S> da = h.transpose() * dy;  // hidden × 3
        const Matrix<S> dz = (S(-2) * z.array() * h.array() * (dy * layers.a.transpose()).array()).matrix();
        const RowMatrix<S> dw = dz.transpose() * x;  // hidden × dims
        double* out = partial.col(static_cast<Eigen::Index>(k)).data();
        Eigen::Map<RowMatrix<double>>(out, hidden, dims) = dw.template cast<double>();
        Eigen::Map<Eigen::VectorXd>(out + hidden * dims, hidden) =
            -dz.colwise().sum().transpose().template cast<double>();
        Eigen::Map<RowMatrix<double>>(out + hidden * dims + hidden, hidden, 3) = da.template cast<double>();
      },
      1);

  double data = 0.0;
  for (const double l : block_loss) data += l;
  const Eigen::VectorXd theta = pack_parameters(network);
  if (gradient) {
    gradient->setZero(parameters);
    for (std::size_t k = 0; k < blocks; ++k) *gradient += partial.col(static_cast<Eigen::Index>(k));
    *gradient += 2.0 * lambda * theta;
  }
  return data / static_cast<double>(n) + lambda * theta.squaredNorm();
}

}  // namespace

Samples standardise(const RbfNetwork& network, const Samples& descriptors) {
  // Training standardises before W exists, so only mean/scale are checked here.
  require_argument(network.scale.size() == network.mean.size() && descriptors.cols() == network.mean.size(),
                   "RBF network: descriptor dimension differs from the mean/scale size");
  const RowVector<float> mean = network.mean.cast<float>().transpose();
  const RowVector<float> scale = network.scale.cast<float>().transpose();
  Samples out(descriptors.rows(), descriptors.cols());
  parallel_for(static_cast<std::size_t>(descriptors.rows()), [&](std::size_t i) {
    const auto r = static_cast<Eigen::Index>(i);
    out.row(r) = (descriptors.row(r) - mean).cwiseProduct(scale);
  });
  return out;
}

Samples evaluate(const RbfNetwork& network, const Samples& descriptors) {
  check_shape(network);
  check_standardisation(network);
  check_rows(network, descriptors, nullptr);
  const Layers<float> layers(network);
  const RowVector<float> mean = network.mean.cast<float>().transpose();
  const RowVector<float> scale = network.scale.cast<float>().transpose();
  const Eigen::Index n = descriptors.rows();
  Samples result(n, 3);
  parallel_for(
      block_count(n),
      [&](std::size_t k) {
        const Eigen::Index first = static_cast<Eigen::Index>(k) * kBlockRows;
        const Eigen::Index rows = std::min(kBlockRows, n - first);
        const RowMatrix<float> x =
            (descriptors.middleRows(first, rows).rowwise() - mean).array().rowwise() * scale.array();
        Matrix<float> z, h, y;
        forward(layers, x, z, h, y);
        for (Eigen::Index i = 0; i < rows; ++i) {
          const float norm = y.row(i).norm();
          if (norm < kMinOutputNorm)
            result.row(first + i).setZero();
          else
            result.row(first + i) = y.row(i) / norm;
        }
      },
      1);
  return result;
}

double rbf_loss(const RbfNetwork& network, const Samples& standardised, const Samples& targets, double lambda,
                Eigen::VectorXd* gradient, LossPrecision precision) {
  check_shape(network);
  check_rows(network, standardised, &targets);
  require_argument(standardised.rows() > 0, "RBF loss: no samples");
  return precision == LossPrecision::Float ? loss_in<float>(network, standardised, targets, lambda, gradient)
                                           : loss_in<double>(network, standardised, targets, lambda, gradient);
}

double rbf_loss(const RbfNetwork& network, const Samples& standardised, const Samples& targets, double lambda,
                Eigen::VectorXd* gradient) {
  return rbf_loss(network, standardised, targets, lambda, gradient, LossPrecision::Float);
}

void fit_output_weights(RbfNetwork& network, const Samples& standardised, const Samples& targets, double ridge) {
  check_shape(network);
  check_rows(network, standardised, &targets);
  require_argument(standardised.rows() > 0, "RBF output fit: no samples");
  require_argument(ridge > 0.0, "RBF output fit: the ridge term must be positive");
  const Layers<float> layers(network);
  const Eigen::Index n = standardised.rows(), hidden = network.hidden();
  const std::size_t blocks = block_count(n);
  // Per block: HᵀH (hidden²) then Hᵀn (hidden × 3), column-major, summed in block order below.
  Eigen::MatrixXd partial(hidden * hidden + hidden * 3, static_cast<Eigen::Index>(blocks));
  parallel_for(
      blocks,
      [&](std::size_t k) {
        const Eigen::Index first = static_cast<Eigen::Index>(k) * kBlockRows;
        const Eigen::Index rows = std::min(kBlockRows, n - first);
        const RowMatrix<float> x = block_rows<float>(standardised, first, rows);
        Matrix<float> z, h, y;
        forward(layers, x, z, h, y);
        const Matrix<float> t = targets.middleRows(first, rows);
        double* out = partial.col(static_cast<Eigen::Index>(k)).data();
        Eigen::Map<Eigen::MatrixXd>(out, hidden, hidden) = (h.transpose() * h).cast<double>();
        Eigen::Map<Eigen::MatrixXd>(out + hidden * hidden, hidden, 3) = (h.transpose() * t).cast<double>();
      },
      1);
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(partial.rows());
  for (std::size_t k = 0; k < blocks; ++k) sum += partial.col(static_cast<Eigen::Index>(k));
  const double inv_n = 1.0 / static_cast<double>(n);
  Eigen::MatrixXd gram = Eigen::Map<const Eigen::MatrixXd>(sum.data(), hidden, hidden) * inv_n;
  gram.diagonal().array() += ridge;
  const Eigen::MatrixXd rhs = Eigen::Map<const Eigen::MatrixXd>(sum.data() + hidden * hidden, hidden, 3) * inv_n;
  network.output = gram.ldlt().solve(rhs);
}

Eigen::VectorXd pack_parameters(const RbfNetwork& network) {
  const Eigen::Index hidden = network.hidden(), dims = network.dims();
  Eigen::VectorXd theta(hidden * dims + hidden + 3 * hidden);
  Eigen::Map<RowMatrix<double>>(theta.data(), hidden, dims) = network.weights;
  theta.segment(hidden * dims, hidden) = network.bias;
  Eigen::Map<RowMatrix<double>>(theta.data() + hidden * dims + hidden, hidden, 3) = network.output;
  return theta;
}

void unpack_parameters(const Eigen::VectorXd& parameters, RbfNetwork& network) {
  const Eigen::Index hidden = network.hidden(), dims = network.dims();
  require_argument(parameters.size() == hidden * dims + hidden + 3 * hidden,
                   "RBF network: parameter vector size differs from hidden·(dims + 4)");
  network.weights = Eigen::Map<const RowMatrix<double>>(parameters.data(), hidden, dims);
  network.bias = parameters.segment(hidden * dims, hidden);
  network.output = Eigen::Map<const RowMatrix<double>>(parameters.data() + hidden * dims + hidden, hidden, 3);
}

}  // namespace medmesh::regression
