#include "medmesh/staircase/detect_staircases.hpp"

#include <algorithm>

#include "medmesh/error.hpp"
#include "medmesh/filters/filter_progress.hpp"

namespace medmesh::staircase {

std::size_t StaircaseDetection::count(VertexClass c) const {
  return static_cast<std::size_t>(std::count(voting.classes.begin(), voting.classes.end(), c));
}

std::size_t StaircaseDetection::staircase_count() const {
  return static_cast<std::size_t>(std::count(staircase.begin(), staircase.end(), 1));
}

std::size_t StaircaseDetection::crease_count() const {
  return static_cast<std::size_t>(std::count(crease.begin(), crease.end(), 1));
}

VertexLabel StaircaseDetection::label(std::size_t v) const {
  if (staircase[v]) return VertexLabel::Staircase;
  return is_feature(voting.classes[v]) || (v < crease.size() && crease[v]) ? VertexLabel::RealFeature
                                                                           : VertexLabel::Other;
}

StaircaseParams staircase_flags_only(StaircaseParams params) {
  params.creases.enabled = false;
  return params;
}

StaircaseDetection detect_staircases(const Mesh& mesh, const MeshTopology& topo, const StaircaseParams& params,
                                     const Progress& progress) {
  if (mesh.empty()) throw Error(ErrorKind::Unusable, "staircase detection needs a mesh with faces");
  // A plain flag and vector: GCC 12 misreports an optional<Vec3> copy as maybe-uninitialised.
  const bool known = !params.force_estimate && (params.slice_direction || mesh.slice_direction);
  const Vec3 axis = known ? (params.slice_direction ? *params.slice_direction : *mesh.slice_direction) : Vec3::UnitZ();
  if (known && !(axis.norm() > 1e-12))
    throw Error(ErrorKind::InvalidArgument, "slice direction must be a non-zero vector");

  StaircaseDetection out;
  out.filtered_normals =
      filters::unilateral_normal_filter(face_normals(mesh), topo, params.normal_filter,
                                        filters::sub_progress(progress, 0.0, 0.6), "staircase: normal filter");
  progress.report("staircase: tensor voting", 0.6);
  out.voting = normal_tensor_voting(mesh, topo, out.filtered_normals, params.voting);
  progress.report("staircase: slice direction", 0.8);
  if (known) {
    out.slice_direction = axis.normalized();
  } else {
    out.estimated = true;
    out.estimate =
        estimate_slice_direction(out.filtered_normals, feature_faces(topo, out.voting.classes), params.direction);
    out.slice_direction = out.estimate.direction;
    out.confidence = out.estimate.confidence;
  }
  progress.report("staircase: decoupling", 0.9);
  out.staircase =
      decouple_staircases(topo, out.filtered_normals, out.voting.classes, out.slice_direction, params.decoupling);
  progress.report("staircase: creases", 0.95);
  out.crease =
      detect_slice_creases(mesh, topo, out.filtered_normals, out.slice_direction, out.staircase, params.creases);
  progress.report("staircase: creases", 1.0);
  return out;
}

}  // namespace medmesh::staircase
