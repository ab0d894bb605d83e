// Every quality metric of docs/algorithms.md ("Metrics") on one result/reference pair, sharing the two
// triangle indexes, and the report's JSON form (distances in mm, angles in degrees).
#include "medmesh/metrics/evaluate.hpp"

#include "medmesh/error.hpp"
#include "medmesh/metrics/flipped_faces.hpp"
#include "medmesh/metrics/mean_curvature.hpp"
#include "medmesh/metrics/triangle_index.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::metrics {

EvalReport evaluate(const Mesh& result, const Mesh& reference, const EvalParams& params, const Mesh* input,
                    const Progress& progress) {
  if (result.empty()) throw Error(ErrorKind::Unusable, "the result mesh has no faces");
  if (reference.empty()) throw Error(ErrorKind::Unusable, "the reference mesh has no faces");
  EvalReport r;
  r.result_vertices = result.num_vertices();
  r.result_faces = result.num_faces();
  r.reference_vertices = reference.num_vertices();
  r.reference_faces = reference.num_faces();

  // The self-intersection test is serial (CGAL's parallel box intersection is slower on few cores):
  // it runs beside everything else, which is parallel and reports the progress.
  parallel_invoke(
      [&] {
        if (params.self_intersections) r.self_intersections = self_intersections(result, params.self_intersection);
      },
      [&] {
        progress.report("evaluate: indexing", 0.0);
        const auto [result_index, reference_index] = triangle_indexes(result, reference);
        const Progress distance_progress([&](std::string_view stage, double fraction) {
          progress.report(stage, 0.05 + 0.6 * fraction);
          return true;
        });
        r.distance =
            surface_distance(result, result_index, reference, reference_index, params.distance, distance_progress);
        r.volume = volume_ratio(result, reference);
        progress.report("evaluate: normals", 0.65);
        r.normals = normal_error(result, reference, reference_index);
        if (params.same_connectivity_normals && result.num_faces() == reference.num_faces())
          r.normals_same_connectivity = normal_error_same_connectivity(result, reference);
        progress.report("evaluate: quality", 0.75);
        r.aspect = aspect_ratio(result);
        parallel_invoke([&] { r.smoothness = smoothness_rms(result); },
                        [&] { r.reference_smoothness = smoothness_rms(reference); });
        if (input) r.flipped_faces = count_flipped_faces(result, *input);
      });
  progress.report("evaluate: done", 1.0);
  return r;
}

namespace {
nlohmann::json stats_json(const DistanceStats& s) {
  return {{"count", s.count}, {"mean", s.mean}, {"rms", s.rms}, {"p95", s.p95}, {"hausdorff", s.max}};
}
nlohmann::json normals_json(const NormalErrorStats& s) {
  return {{"faces", s.faces}, {"mean_deg", s.mean_deg}, {"rms_deg", s.rms_deg}};
}
}  // namespace

nlohmann::json to_json(const EvalReport& r) {
  nlohmann::json j;
  j["result"] = {{"vertices", r.result_vertices}, {"faces", r.result_faces}};
  j["reference"] = {{"vertices", r.reference_vertices}, {"faces", r.reference_faces}};
  const auto& d = r.distance;
  j["distance"] = {
      {"mean", d.symmetric.mean},
      {"rms", d.symmetric.rms},
      {"p95", d.symmetric.p95},
      {"hausdorff", d.symmetric.max},
      {"e_v", d.e_v},
      {"result_to_reference", stats_json(d.result_to_reference)},
      {"reference_to_result", stats_json(d.reference_to_result)},
      {"vertex_histogram", {{"edges_mm", d.vertex_histogram.edges}, {"percent", d.vertex_histogram.percent}}}};
  const auto& v = r.volume;
  j["volume"] = {{"result", v.result},
                 {"reference", v.reference},
                 {"ratio", v.ratio},
                 {"result_signed", v.result_signed},
                 {"reference_signed", v.reference_signed},
                 {"result_outward", v.result_outward},
                 {"reference_outward", v.reference_outward}};
  j["normals"] = normals_json(r.normals);
  if (r.normals_same_connectivity) j["normals"]["same_connectivity"] = normals_json(*r.normals_same_connectivity);
  const auto& a = r.aspect;
  j["aspect"] = {{"mean_q", a.mean_q},
                 {"min_q", a.min_q},
                 {"mean_q_prime", a.mean_q_prime},
                 {"share_below_0_2", a.share_below_0_2},
                 {"histogram_percent", a.histogram_percent}};
  if (r.self_intersections && !r.self_intersections->skipped) {
    j["self_intersections"] = r.self_intersections->pairs;
    j["self_intersections_capped"] = r.self_intersections->capped;
    j["self_intersections_faces_not_tested"] = r.self_intersections->faces_not_tested;
  } else {
    j["self_intersections"] = nullptr;  // not computed: disabled, or the mesh is above the face cap
    j["self_intersections_skipped"] = r.self_intersections ? "faces above max_faces" : "disabled";
  }
  j["smoothness"] = r.smoothness;
  j["smoothness_reference"] = r.reference_smoothness;
  j["flipped_faces"] = r.flipped_faces ? nlohmann::json(*r.flipped_faces) : nlohmann::json(nullptr);
  return j;
}

}  // namespace medmesh::metrics
