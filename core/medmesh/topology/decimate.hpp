#pragma once
// Quadric-error edge-collapse decimation (Garland & Heckbert 1997) through OpenMesh's decimater,
// with an error bound and a normal-flip guard. Defaults: 0.1 mm error bound, 45° max normal change.
#include <cstddef>

#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::topology {

struct DecimateParams {
  std::size_t target_faces = 0;            // collapse until this many faces remain (or the bound stops it)
  double max_error_mm = 0.1;               // no collapse whose quadric error exceeds max_error_mm²
  double max_normal_deviation_deg = 45.0;  // no collapse that turns a face normal more than this
};

struct DecimateReport {
  std::size_t faces_before = 0;
  std::size_t faces_after = 0;
  std::size_t vertices_after = 0;
  bool reached_target = false;  // false: the error bound stopped it first
};

// Decimates in place; frame and slice direction are kept. Throws InvalidArgument for a target
// above the face count or below 4, Unusable for a mesh OpenMesh cannot hold (non-manifold).
DecimateReport decimate_mesh(Mesh& mesh, const DecimateParams& params, const Progress& progress = {});

}  // namespace medmesh::topology
