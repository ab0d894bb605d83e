#pragma once
// One mesh from several label surfaces (labels=all, every segment of a DICOM SEG): the parts are
// concatenated and each vertex remembers its part's label (Draco's per-vertex "label" attribute).
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace medmesh::volume {

// parts[i] gets labels[i]; vertex_labels receives one label per output vertex, in order. Frame and
// slice direction are the first part's.
Mesh merge_label_surfaces(const std::vector<Mesh>& parts, const std::vector<std::int32_t>& labels,
                          std::vector<std::int32_t>& vertex_labels);

// The one rule for which surfaces a mask yields: `label` set → that label (Unusable naming the
// present labels when absent); else `all_labels` or a per-segment input (DICOM SEG) → every present
// label's own surface; else one surface of every non-zero voxel (nullopt). An empty mask is
// Unusable in every case but the first. The result lists nullopt only in the last case.
std::vector<std::optional<std::int32_t>> surface_labels(const LabelLayers& layers, std::optional<std::int32_t> label,
                                                        bool all_labels = false);

// The layer a surface of `label` is extracted from (nullopt: the first, the union's).
const MaskVolume& surface_layer(const LabelLayers& layers, std::optional<std::int32_t> label);

// The surfaces of surface_labels(layers, label), each made by `surface`, merged; vertex_labels is
// filled when they were split by label.
using LayerSurface = std::function<Mesh(const MaskVolume& layer, std::optional<std::int32_t> label)>;
Mesh layered_surface(const LabelLayers& layers, std::optional<std::int32_t> label, const LayerSurface& surface,
                     std::vector<std::int32_t>& vertex_labels);

}  // namespace medmesh::volume
