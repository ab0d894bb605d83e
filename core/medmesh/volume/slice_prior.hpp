#pragma once
// The learned slice prior (docs/algorithms.md, "Learned slice prior"): a small network that
// predicts, between two kept slices, how far the true in-plane signed distance lies from the cubic
// interpolant, from the four nearest kept slices' distances, their in-plane derivatives, the height t
// and the slice ratio. Trained offline on high-resolution masks (training/train_slice_prior.hpp).
#include "medmesh/regression/mlp.hpp"

namespace medmesh::volume {

// Features of one sample, in this order (distances over the slice spacing h, so one network serves
// every slice thickness): t, pixel / h, d₋₁ / h, d₀ / h, d₁ / h, d₂ / h, cubic / h, |∇d₀|, |∇d₁|,
// pixel · Δd₀, pixel · Δd₁, cos∠(∇d₀, ∇d₁), (w₀ − d₀) / h, (w₁ − d₁) / h (d_k: the kept slice k's value
// at the sample's pixel; Δ the 5-point Laplacian; the cosine 1 where a gradient vanishes; w_k the mean
// of slice k's values over a square window about one slice spacing wide, the contour's shape at the
// scale of the slab).
inline constexpr int kSlicePriorFeatures = 14;

struct SlicePrior {
  regression::Mlp network;  // kSlicePriorFeatures inputs → the correction over h
  // Only samples with |cubic| < band_slices · h are corrected, fully below half of it, tapering to 0
  // at the band's edge so the field stays continuous; far from the surface a correction moves nothing.
  double band_slices = 1.0;
};

// The factor the network's output is scaled by: 0 on the kept slices (t = 0, 1) so they are
// reproduced exactly, 1 at mid-slab inside half the band, 0 at and beyond the band.
inline float slice_prior_gate(float t, float value_mm, float band_mm) {
  const float taper = 2.0f - 2.0f * (value_mm < 0 ? -value_mm : value_mm) / band_mm;
  return 4.0f * t * (1.0f - t) * (taper < 0.0f ? 0.0f : taper > 1.0f ? 1.0f : taper);
}

// The correction the field receives, in slice spacings: the network's output within ±band_slices / 2.
// The gate falls by 2 / band per unit of field across its taper, so a bounded gate · correction never
// outruns the field there: the corrected field stays monotone across the band and crosses zero
// only near where the interpolant does (no spurious sheets at the band's edge).
inline float slice_prior_bounded(float output_slices, float band_slices) {
  const float bound = 0.5f * band_slices;
  return output_slices < -bound ? -bound : output_slices > bound ? bound : output_slices;
}

}  // namespace medmesh::volume
