#pragma once
// One mesh from several label surfaces (labels=all, every segment of a DICOM SEG): the parts are
// concatenated and each vertex remembers its part's label (Draco's per-vertex "label" attribute).
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace medmesh {

// parts[i] gets labels[i]; vertex_labels receives one label per output vertex, in order. Frame and
// slice direction are the first part's.
Mesh merge_label_surfaces(const std::vector<Mesh>& parts, const std::vector<std::int32_t>& labels,
                          std::vector<std::int32_t>& vertex_labels);

// The surface a command makes of a mask: `label` set → that label, from the layer holding it;
// else a per-segment input (DICOM SEG) → every segment's own surface, merged, vertex_labels filled;
// else the union of the non-zero voxels. `surface` extracts one (nullopt: every non-zero voxel).
using LayerSurface = std::function<Mesh(const MaskVolume& layer, std::optional<std::int32_t> label)>;
Mesh layered_surface(const io::LabelLayers& layers, std::optional<std::int32_t> label, const LayerSurface& surface,
                     std::vector<std::int32_t>& vertex_labels);

}  // namespace medmesh
