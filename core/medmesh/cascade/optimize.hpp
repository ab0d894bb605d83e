#pragma once
// The runtime pipeline of the paper (Wei et al. 2018, Learning-based mesh optimization for medical data, §4.3):
// staircase detection once, then per cascade stage the staircase-sensitive Laplacian → uFND → nearest cluster → network
// → rotate back → vertex update (eq. 14).
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "medmesh/cascade/cascade_model.hpp"
#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/progress.hpp"

namespace medmesh::cascade {

// One stage's target normals: uFND of the current mesh → nearest cluster → network → rotate back
// → normalise; facets whose network output vanished keep their current normal.
Positions regressed_normals(const Mesh& mesh, const MeshTopology& topo, const regression::NormalRegressor& stage,
                            const UfndParams& descriptor, const Vec3& slice_direction, const Progress& progress = {});

// The second half of a stage: regressed_normals, then the vertex update (eq. 14) towards them,
// never turning a face against `orientation_guard` (the cascade's input normals).
filters::VertexUpdateReport update_to_regressed_normals(Mesh& mesh, const MeshTopology& topo,
                                                        const regression::NormalRegressor& stage,
                                                        const CascadeSettings& settings, const Vec3& slice_direction,
                                                        const Positions& orientation_guard,
                                                        const Progress& progress = {});

// What a mask input goes through. SliceAware (the default) reconstructs between the kept slices
// (reconstruction/slice_aware_surface.hpp) and restores the voxel volume; Cascade is the paper's
// pipeline: the model's starting surface, then its learned stages.
enum class MaskPipeline { SliceAware, Cascade };
const char* to_string(MaskPipeline pipeline) noexcept;
std::optional<MaskPipeline> parse_mask_pipeline(const std::string& name);

struct OptimizeParams {
  MaskPipeline mask_pipeline = MaskPipeline::SliceAware;
  std::optional<int> stages;            // run the first N of the model's stages (default: all)
  std::optional<Vec3> slice_direction;  // overrides Mesh::slice_direction and the estimate
  // Volume (mm³) the final restore aims at (settings.restore_volume); default: the input surface's.
  // optimize_mask sets the mask's own, voxel count × voxel volume: MC at 0.5 loses 5-6 % on thin
  // tubes that the voxels still hold (phantom vessels at 2-3 mm slices).
  std::optional<double> target_volume;
};

struct StageReport {
  double seconds = 0.0;
  double volume_after = 0.0;  // mm³ (0 for open meshes)
  std::size_t flips_prevented = 0;
  std::size_t vertices_reverted = 0;  // corners of faces that ended flipped, moved back
};

struct OptimizeReport {
  std::size_t vertices = 0;
  std::size_t faces = 0;
  double volume_before = 0.0;  // mm³ of the input surface (the MC surface for masks)
  double volume_after = 0.0;
  Vec3 slice_direction = Vec3::UnitZ();
  bool slice_direction_estimated = false;
  std::size_t staircase_vertices = 0;
  double detection_seconds = 0.0;
  double surface_seconds = 0.0;                   // mask inputs: surface extraction
  double volume_offset_mm = 0.0;                  // δ of the final volume restore
  MaskPipeline pipeline = MaskPipeline::Cascade;  // mesh inputs always run the cascade
  bool slice_prior = false;                       // slice-aware: the model's learned slice prior ran
  std::vector<StageReport> stages;
  double seconds = 0.0;
};

// Optimises a mesh in place. The mesh must be cleaned (clean_mesh) and have faces; throws
// Unusable otherwise, InvalidArgument for stages outside [0, model stages], Cancelled via progress.
OptimizeReport optimize_mesh(Mesh& mesh, const CascadeModel& model, const OptimizeParams& params = {},
                             const Progress& progress = {});

struct MaskSurfaceParams {
  std::optional<std::int32_t> label;  // nullopt: every non-zero voxel
};

// Mask input, by params.mask_pipeline: the slice-aware reconstruction, or the model's starting
// surface (settings.mask_start) then optimize_mesh; both restore the mask's voxel volume. The slice direction is the
// volume's largest-spacing axis unless params override it.
Mesh optimize_mask(const MaskVolume& volume, const MaskSurfaceParams& surface, const CascadeModel& model,
                   const OptimizeParams& params = {}, OptimizeReport* report = nullptr, const Progress& progress = {});

}  // namespace medmesh::cascade
