// Training pairs for the slice prior: the coarse mask's SliceStack (the same features the run time
// sees) sampled on every dropped high-resolution slice, whose exact 2-D signed distance, clamped
// like the kept slices', is the truth.
#include "medmesh/training/train_slice_prior.hpp"

#include <algorithm>
#include <random>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"
#include "medmesh/volume/distance_transform.hpp"
#include "medmesh/volume/slice_stack.hpp"

namespace medmesh::training {

SlicePriorSamples slice_prior_samples(const SlicePriorPair& pair, const SlicePriorTrainingParams& params,
                                      std::uint64_t seed) {
  const MaskVolume& coarse = pair.coarse;
  const MaskVolume& hr = pair.high_res;
  const int axis = coarse.slice_axis();
  require_argument(pair.k >= 2, "slice prior: k must be 2 or more");
  for (int d = 0; d < 3; ++d)
    if (d != axis) require_argument(coarse.dims[d] == hr.dims[d], "slice prior: the masks' in-plane grids differ");
  require_argument(hr.labels.size() == hr.num_voxels(), "slice prior: high-resolution labels do not match the dims");
  volume::ShapeInterpolationParams interpolation = params.interpolation;
  interpolation.prior.reset();
  const volume::SliceStack stack(coarse, interpolation, true);
  const int a = stack.row_axis(), b = stack.column_axis();
  const MaskVolume& grid = stack.geometry();
  const std::int64_t na = grid.dims[a], nb = grid.dims[b];
  const std::array<std::int64_t, 3>& origin = stack.origin();
  const double h = stack.slice_spacing(), band = params.band_slices * h;
  const Eigen::Vector3d hr_spacing = hr.spacing();
  const auto selected = [&](std::int32_t v) { return interpolation.label ? v == *interpolation.label : v != 0; };

  // Every dropped slice of the high-resolution grid that lies between two of the stack's slices.
  std::vector<std::int64_t> dropped;
  for (std::int64_t s = 0; s < hr.dims[axis]; ++s)
    if (s % pair.k != 0) dropped.push_back(s);
  std::vector<SlicePriorSamples> per_slice(dropped.size());
  parallel_for(
      dropped.size(),
      [&](std::size_t i) {
        const std::int64_t s = dropped[i];
        std::vector<std::uint8_t> inside(static_cast<std::size_t>(na * nb), 0);
        std::array<std::int64_t, 3> idx{};
        idx[axis] = s;
        for (std::int64_t v = 0; v < nb; ++v)
          for (std::int64_t u = 0; u < na; ++u) {
            idx[a] = u + origin[a];
            idx[b] = v + origin[b];
            if (idx[a] >= 0 && idx[a] < hr.dims[a] && idx[b] >= 0 && idx[b] < hr.dims[b])
              inside[static_cast<std::size_t>(u + na * v)] = selected(hr.at(idx[0], idx[1], idx[2])) ? 1 : 0;
          }
        const std::vector<float> truth =
            volume::signed_distance_2d(inside, na, nb, hr_spacing[a], hr_spacing[b], stack.clamp());
        const double c = double(s) / pair.k - double(origin[axis]);
        std::vector<float> row(static_cast<std::size_t>(na));
        volume::PriorRowSamples samples;
        std::vector<float> features, targets, gates;
        for (std::int64_t v = 0; v < nb; ++v) {
          stack.interpolate_row(c, v, row.data());
          stack.prior_samples(c, v, row.data(), band, samples);
          for (std::size_t j = 0; j < samples.pixels.size(); ++j) {
            const std::int64_t u = samples.pixels[j];
            const auto r = samples.features.row(static_cast<Eigen::Index>(j));
            features.insert(features.end(), r.data(), r.data() + r.size());
            const double residual =
                (truth[static_cast<std::size_t>(u + na * v)] - row[static_cast<std::size_t>(u)]) / h;
            targets.push_back(volume::slice_prior_bounded(float(residual), float(params.band_slices)));
            gates.push_back(samples.gate[j]);
          }
        }
        SlicePriorSamples& out = per_slice[i];
        out.features = Eigen::Map<regression::Samples>(features.data(), static_cast<Eigen::Index>(targets.size()),
                                                       volume::kSlicePriorFeatures);
        out.targets = Eigen::Map<Eigen::VectorXf>(targets.data(), static_cast<Eigen::Index>(targets.size()));
        out.gate = Eigen::Map<Eigen::VectorXf>(gates.data(), static_cast<Eigen::Index>(gates.size()));
      },
      1);

  std::size_t total = 0;
  for (const auto& p : per_slice) total += static_cast<std::size_t>(p.targets.size());
  std::vector<std::pair<std::size_t, Eigen::Index>> where;  // (slice, row) of every sample
  where.reserve(total);
  for (std::size_t i = 0; i < per_slice.size(); ++i)
    for (Eigen::Index r = 0; r < per_slice[i].targets.size(); ++r) where.emplace_back(i, r);
  std::mt19937_64 rng(seed);
  const std::size_t keep = std::min(total, params.max_samples_per_pair);
  for (std::size_t i = 0; i < keep; ++i)  // partial Fisher–Yates: where[0, keep) is the draw
    std::swap(where[i], where[std::uniform_int_distribution<std::size_t>(i, total - 1)(rng)]);
  SlicePriorSamples out;
  out.features.resize(static_cast<Eigen::Index>(keep), volume::kSlicePriorFeatures);
  out.targets.resize(static_cast<Eigen::Index>(keep));
  out.gate.resize(static_cast<Eigen::Index>(keep));
  for (std::size_t i = 0; i < keep; ++i) {
    const auto [slice, r] = where[i];
    const auto row = static_cast<Eigen::Index>(i);
    out.features.row(row) = per_slice[slice].features.row(r);
    out.targets[row] = per_slice[slice].targets[r];
    out.gate[row] = per_slice[slice].gate[r];
  }
  return out;
}

volume::SlicePrior train_slice_prior(const std::vector<SlicePriorPair>& pairs, const SlicePriorTrainingParams& params,
                                     regression::MlpTrainingReport* report, const Progress& progress) {
  require_argument(!pairs.empty(), "slice prior: no training pairs");
  std::vector<SlicePriorSamples> parts;
  Eigen::Index rows = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    parts.push_back(slice_prior_samples(pairs[i], params, params.network.seed + 7919 * (i + 1)));
    rows += parts.back().targets.size();
    progress.report("slice prior: samples", 0.3 * double(i + 1) / double(pairs.size()));
  }
  SlicePriorSamples all;
  all.features.resize(rows, volume::kSlicePriorFeatures);
  all.targets.resize(rows);
  all.gate.resize(rows);
  Eigen::Index at = 0;
  for (const auto& p : parts) {
    const Eigen::Index n = p.targets.size();
    all.features.middleRows(at, n) = p.features;
    all.targets.segment(at, n) = p.targets;
    all.gate.segment(at, n) = p.gate;
    at += n;
  }
  volume::SlicePrior prior;
  prior.band_slices = params.band_slices;
  prior.network = regression::train_mlp(all.features, all.targets, all.gate, params.network, report,
                                        Progress([&progress](std::string_view stage, double f) {
                                          progress.report(stage, 0.3 + 0.7 * f);
                                          return true;
                                        }));
  return prior;
}

}  // namespace medmesh::training
