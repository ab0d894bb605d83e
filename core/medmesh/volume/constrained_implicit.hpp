#pragma once
// Constrained higher-order implicit (Lempitsky, "Surface extraction from binary volumes with
// higher-order smoothness", CVPR 2010) adapted to missing slices (docs/algorithms.md, "Constrained
// implicit"): on a narrow band around the zero level of the slice interpolant, minimise the sum of
// squared discrete Laplacians in mm (the thin-plate energy once the band's outside is held fixed)
// subject to sign constraints on the kept slices' pixel centres only; inserted slices are free.
// Defaults: a band of 4 pixels, at most 400 accelerated projected-gradient (FISTA) steps.
#include <cstdint>
#include <span>
#include <vector>

#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"
#include "medmesh/volume/shape_interpolation.hpp"

namespace medmesh::volume {

struct ConstrainedImplicitParams {
  double band_pixels = 4.0;     // free where |f| < band_pixels · the in-plane pixel
  int max_iterations = 400;     // FISTA steps with gradient restart
  double tolerance_mm = 1e-3;   // stop when no sample moved more than this in one step
  double margin_pixels = 0.02;  // kept-slice pixel centres: inside f ≥ margin, outside f ≤ −margin
  // Weight of Σ (f − f_start)² over the band, in pixel⁻⁴: 0 is Lempitsky's pure smoothness; a weight
  // w leaves shapes wider than about 2π·w^(−1/4) pixels where the start field put them, so thin
  // parts between the kept slices are not smoothed away.
  double data_weight = 0.0;
  // AVX2 for the solver's steps where the CPU has it; false forces the baseline SSE2 code, which
  // gives the same bits (no FMA, no reassociation): for the test that says so.
  bool vector_units = true;
};

// The kept slices as planes of the fine grid: every `stride` samples along `axis` from `first`,
// `count` of them.
struct KeptPlanes {
  int axis = 2;
  std::int64_t first = 0, stride = 1, count = 0;
};

struct ConstrainedImplicitReport {
  std::size_t free_samples = 0;  // in the band
  std::size_t constrained_samples = 0;
  int iterations = 0;
  // Σ (Δf)² over the band, mm⁻², of the start field clamped to the bounds and of the result (the
  // minimised energy also counts the band's 6-ring and the data term).
  double energy_before = 0, energy_after = 0;
};

// Solves in place. On the kept planes the sign of `field` (> 0 inside) is taken as the mask's, as
// the slice interpolants reproduce each kept slice's signed distance there. When `progress`
// cancels, the field is left mid-solve (its bounds may not hold) and must be discarded.
ConstrainedImplicitReport solve_constrained_implicit(std::span<float> field, const MaskVolume& geometry,
                                                     const KeptPlanes& kept, double pixel_mm,
                                                     const ConstrainedImplicitParams& params = {},
                                                     const Progress& progress = {});

// Marching Cubes at 0 of the solved field, warm-started from `interpolation`'s field (its target
// spacing defaults to the in-plane spacing: a near-isotropic grid). Throws as shape_interpolated_surface.
Mesh constrained_implicit_surface(const MaskVolume& volume, const ShapeInterpolationParams& interpolation,
                                  const ConstrainedImplicitParams& params = {}, const Progress& progress = {});

}  // namespace medmesh::volume
