#pragma once
// Offline training of the learned slice prior (docs/algorithms.md, "Learned slice prior"): from
// high-resolution masks and their thick-slice versions (every k-th slice kept), the true in-plane
// signed distance of every dropped slice against the cubic interpolant, regressed by a small MLP.
#include <cstdint>
#include <vector>

#include "medmesh/mask_volume.hpp"
#include "medmesh/progress.hpp"
#include "medmesh/reconstruction/slice_aware_surface.hpp"
#include "medmesh/regression/mlp.hpp"

namespace medmesh::training {

// coarse slice c (along coarse's slice axis) is high_res slice c·k; the other axes are shared.
struct SlicePriorPair {
  MaskVolume coarse;
  MaskVolume high_res;
  int k = 1;
};

struct SlicePriorTrainingParams {
  // The interpolant the prior corrects (its prior is ignored): the slice-aware pipeline's.
  volume::ShapeInterpolationParams interpolation = reconstruction::SliceAwareParams{}.interpolation;
  double band_slices = 1.0;                   // SlicePrior::band_slices
  std::size_t max_samples_per_pair = 40'000;  // uniform subsample of each pair's in-band samples
  // Two tanh layers of 24: on the held-out pairs 1-2 % closer than 16 at twice the (small) cost.
  regression::MlpTrainingParams network = [] {
    regression::MlpTrainingParams p;
    p.hidden = {24, 24};
    return p;
  }();
};

struct SlicePriorSamples {
  regression::Samples features;  // volume::kSlicePriorFeatures columns
  Eigen::VectorXf targets;       // (true − interpolated) / slice spacing, volume::slice_prior_bounded
  Eigen::VectorXf gate;          // volume::slice_prior_gate of each sample
};

// The in-band samples of every dropped slice of one pair, at most max_samples_per_pair (drawn with
// `seed`). Throws InvalidArgument when the pair's grids do not match its k.
SlicePriorSamples slice_prior_samples(const SlicePriorPair& pair, const SlicePriorTrainingParams& params,
                                      std::uint64_t seed);

// Samples of every pair, then train_mlp. Deterministic for params.network.seed.
volume::SlicePrior train_slice_prior(const std::vector<SlicePriorPair>& pairs, const SlicePriorTrainingParams& params,
                                     regression::MlpTrainingReport* report = nullptr, const Progress& progress = {});

}  // namespace medmesh::training
