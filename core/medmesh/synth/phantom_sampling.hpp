#pragma once
// Sampling a phantom's implicit function on voxel grids and snapping iso-surface vertices onto its
// zero set (Newton steps along the gradient), so references carry no grid artefacts of their own.
#include <vector>

#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/synth/phantoms.hpp"

namespace medmesh::synth {

// Axis-aligned RAS grid (no labels) with the given spacing covering box grown by margin_mm,
// at least one voxel of margin on every side.
MaskVolume grid_around(const Box& box, double spacing, double margin_mm);

// The phantom's bounds shrunk to its inside region, found by sampling at `step` mm: samples with
// f < 1.5 step (an inside point is within step·√3/2 of a sample and |∇f| ≈ 1), grown by one step.
// Loose bounds (unions of lobe boxes, rotated boxes) otherwise inflate the fine grids several-fold.
Box tight_bounds(const Phantom& phantom, double step = 1.0);

// f at every voxel centre of grid (i fastest), in parallel over slices.
std::vector<float> sample_phantom(const Phantom& phantom, const MaskVolume& grid);

struct ZeroSetProjection {
  int iterations = 3;
  double max_displacement = 0.5;  // mm cap per vertex: only removes interpolation error
};

// Moves each vertex to p - f(p) ∇f / |∇f|² (repeated); returns the largest displacement (mm).
double project_to_zero_set(Mesh& mesh, const Phantom& phantom, const ZeroSetProjection& params = {});

}  // namespace medmesh::synth
