// Concatenation of per-label surfaces with per-vertex labels, and the default surface of a
// segmentation (see label_surfaces.hpp).
#include "medmesh/volume/label_surfaces.hpp"

#include "medmesh/error.hpp"

namespace medmesh::volume {

Mesh merge_label_surfaces(const std::vector<Mesh>& parts, const std::vector<std::int32_t>& labels,
                          std::vector<std::int32_t>& vertex_labels) {
  Mesh out;
  Eigen::Index nv = 0, nf = 0;
  for (const Mesh& m : parts) {
    nv += m.vertices.rows();
    nf += m.faces.rows();
  }
  out.vertices.resize(nv, 3);
  out.faces.resize(nf, 3);
  vertex_labels.clear();
  vertex_labels.reserve(static_cast<std::size_t>(nv));
  Eigen::Index v0 = 0, f0 = 0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Mesh& m = parts[i];
    out.vertices.middleRows(v0, m.vertices.rows()) = m.vertices;
    out.faces.middleRows(f0, m.faces.rows()) = m.faces.array() + static_cast<std::int32_t>(v0);
    vertex_labels.insert(vertex_labels.end(), static_cast<std::size_t>(m.vertices.rows()), labels[i]);
    v0 += m.vertices.rows();
    f0 += m.faces.rows();
  }
  if (!parts.empty()) {
    out.frame = parts.front().frame;
    out.slice_direction = parts.front().slice_direction;
  }
  return out;
}

}  // namespace medmesh::volume

namespace medmesh::volume {

std::vector<std::optional<std::int32_t>> surface_labels(const LabelLayers& layers, std::optional<std::int32_t> label,
                                                        bool all_labels) {
  if (label) {
    layers.layer_of(*label);  // throws Unusable naming the present labels
    return {label};
  }
  const std::vector<std::int32_t> present = layers.present_labels();
  if (present.empty()) throw Error(ErrorKind::Unusable, "the mask is empty: no non-zero voxel");
  if (!all_labels && !layers.per_segment) return {std::nullopt};
  return {present.begin(), present.end()};
}

const MaskVolume& surface_layer(const LabelLayers& layers, std::optional<std::int32_t> label) {
  return label ? layers.layer_of(*label) : layers.layers.front();
}

Mesh layered_surface(const LabelLayers& layers, std::optional<std::int32_t> label, const LayerSurface& surface,
                     std::vector<std::int32_t>& vertex_labels) {
  vertex_labels.clear();
  const auto wanted = surface_labels(layers, label);
  if (!wanted.front() || label) return surface(surface_layer(layers, wanted.front()), wanted.front());
  std::vector<Mesh> parts;
  std::vector<std::int32_t> labels;
  for (const auto& l : wanted) {
    parts.push_back(surface(layers.layer_of(*l), l));
    labels.push_back(*l);
  }
  return merge_label_surfaces(parts, labels, vertex_labels);
}

}  // namespace medmesh::volume
