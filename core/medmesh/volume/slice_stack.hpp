#pragma once
// The kept slices of a mask, ready to be sampled anywhere between them (shape-based interpolation,
// shape_interpolation.hpp; the learned slice prior, slice_prior.hpp): per slice its exact 2-D signed
// distance, its dome or nothing for a constant -clamp, the natural spline's second derivatives and,
// when a prior needs them, window means; built once, then read by any number of threads.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "medmesh/mask_volume.hpp"
#include "medmesh/regression/kmeans.hpp"
#include "medmesh/volume/shape_interpolation.hpp"

namespace medmesh::volume {

// In-band samples of one row with their prior features (slice_prior.hpp's order) and gates.
struct PriorRowSamples {
  std::vector<std::int64_t> pixels;  // in-plane index a of each sample
  regression::Samples features;      // one row per sample
  std::vector<float> gate;
};

class SliceStack {
 public:
  // `derivatives`: also keep the window-mean maps the prior's features read (implied by
  // params.prior; its in-plane derivatives are computed per sample). Throws as shape_interpolated_surface.
  SliceStack(const MaskVolume& volume, const ShapeInterpolationParams& params, bool derivatives = false);
  const MaskVolume& geometry() const { return geometry_; }  // the fine grid (labels empty)
  int slice_axis() const { return axis_; }
  int row_axis() const { return a_; }     // the in-plane axis a row runs along
  int column_axis() const { return b_; }  // the other in-plane axis
  // Source voxel index of the crop's first voxel (the stack's slice 0 is the source's slice origin[axis]).
  const std::array<std::int64_t, 3>& origin() const { return origin_; }
  double slice_spacing() const { return slice_mm_; }
  std::int64_t kept_slices() const { return n_; }
  // Kept slice k is the fine grid's plane (k + 1) · steps_per_slice() along the slice axis.
  std::int64_t steps_per_slice() const { return per_slab_; }
  double clamp() const { return -double(empty_); }

  // The interpolated field (without the prior) at slice coordinate c (kept slice k at c = k, within
  // [-1, n]) on in-plane row v: geometry().dims[row_axis()] values.
  void interpolate_row(double c, std::int64_t v, float* out) const;
  // The samples of that row the prior corrects (|interpolated| < band) and their features.
  void prior_samples(double c, std::int64_t v, const float* interpolated, double band_mm, PriorRowSamples& out) const;
  // Fine sample f along the slice axis of in-plane row v: interpolate_row plus the prior's correction.
  void fine_row(std::int64_t f, std::int64_t v, float* out) const;
  SampleField field() const;  // every fine sample, in the fine grid's voxel order

 private:
  const std::vector<float>* slice_at(std::int64_t k) const;
  struct PlaneDerivatives {
    float gradient = 0, laplacian = 0;
  };
  // At in-plane pixel p of a slice's distances, p off the crop's border.
  PlaneDerivatives derivatives_at(const std::vector<float>& d, std::size_t p) const;

  int axis_ = 2, a_ = 0, b_ = 1;
  std::int64_t n_ = 0, na_ = 0, per_slab_ = 1;
  std::array<std::int64_t, 3> origin_{};
  double step_ = 1.0, slice_mm_ = 1.0, pixel_mm_ = 1.0;
  float pixel_a_ = 1.0f, pixel_b_ = 1.0f, inv_a_ = 1.0f, inv_b_ = 1.0f;  // in-plane spacing along a and b, and 1 / it
  float empty_ = 0.0f;
  bool spline_ = false, cubic_ = false, pchip_ = false;
  std::vector<std::vector<float>> sdf_, domes_, second_, window_offset_;
  std::vector<const std::vector<float>*> slice_;  // at k + 2 for k in [-2, n + 1]; null: -clamp
  std::vector<float> empty_row_;                  // one row of -clamp
  std::shared_ptr<const SlicePrior> prior_;
  MaskVolume geometry_;
};

}  // namespace medmesh::volume
