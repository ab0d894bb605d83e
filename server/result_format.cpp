#include "result_format.hpp"

#include <sstream>

#include "service.hpp"

namespace medmesh::server {
namespace {

std::string number_text(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

std::string direction_text(const Vec3& v) {
  std::ostringstream o;
  o.precision(6);
  o << v.x() << ',' << v.y() << ',' << v.z();
  return o.str();
}

}  // namespace

// Cache-Control: private, no-store comes with every /v1/ response (http_server.cpp); the ETag lets a
// client tell two results apart without comparing bodies.
void write_result(HttpResponse& response, const JobResult& result) {
  const pipeline::OptimizeSummary& s = result.summary;
  const cascade::OptimizeReport& first = s.first();
  response.status = 200;
  response.body = result.body;
  response.content_type = result.content_type;
  response.set_header("X-Medmesh-Version", MEDMESH_VERSION);
  response.set_header("X-Medmesh-Model", s.model_name);
  response.set_header("X-Medmesh-Model-Checksum", s.model_checksum);
  response.set_header("X-Medmesh-Pipeline", cascade::to_string(s.pipeline));
  if (s.mesh_grid) response.set_header("X-Medmesh-Mesh-Grid", pipeline::to_string(*s.mesh_grid));
  response.set_header("X-Medmesh-Frame", to_string(s.frame));
  response.set_header("X-Medmesh-Faces", std::to_string(s.faces));
  response.set_header("X-Medmesh-Vertices", std::to_string(s.vertices));
  response.set_header("X-Medmesh-Volume-Before", number_text(s.volume_before));
  response.set_header("X-Medmesh-Volume-After", number_text(s.volume_after));
  response.set_header("X-Medmesh-Slice-Direction", direction_text(first.slice_direction));
  response.set_header("X-Medmesh-Slice-Direction-Estimated", first.slice_direction_estimated ? "true" : "false");
  if (s.labels_chosen) {
    std::string list;
    for (const auto& surface : s.surfaces) {
      if (!list.empty()) list += ',';
      list += std::to_string(surface.label);
    }
    response.set_header("X-Medmesh-Labels", list);
  }
  std::string timing;
  for (const auto& [stage, seconds] : result.stage_seconds)
    timing += stage + ";dur=" + number_text(seconds * 1000.0) + ", ";
  response.set_header("Server-Timing", timing + "work;dur=" + number_text(result.seconds * 1000.0));
  response.set_header("Content-Disposition", "attachment; filename=\"" + result.filename + "\"");
  response.set_header("ETag", etag(result.body));
}

nlohmann::json result_stats(const JobResult& result) {
  const pipeline::OptimizeSummary& s = result.summary;
  const cascade::OptimizeReport& first = s.first();
  nlohmann::json surfaces = nlohmann::json::array();
  for (const auto& surface : s.surfaces)
    surfaces.push_back({{"label", surface.label},
                        {"faces", surface.report.faces},
                        {"volume_before", surface.report.volume_before},
                        {"volume_after", surface.report.volume_after}});
  nlohmann::json decimation = nullptr;
  if (s.decimation)
    decimation = {{"faces_before", s.decimation->faces_before},
                  {"faces_after", s.decimation->faces_after},
                  {"reached_target", s.decimation->reached_target},
                  {"max_error_mm", s.decimation->max_error_mm}};
  nlohmann::json timings = nlohmann::json::object();
  for (const auto& [stage, seconds] : result.stage_seconds) timings[stage] = seconds;
  return {{"pipeline", cascade::to_string(s.pipeline)},
          {"model", s.model_name},
          {"model_checksum", s.model_checksum},
          {"version", MEDMESH_VERSION},
          {"frame", to_string(s.frame)},
          {"faces", s.faces},
          {"vertices", s.vertices},
          {"volume_before", s.volume_before},
          {"volume_after", s.volume_after},
          {"slice_direction", {first.slice_direction.x(), first.slice_direction.y(), first.slice_direction.z()}},
          {"slice_direction_estimated", first.slice_direction_estimated},
          {"staircase_vertices", first.staircase_vertices},
          {"stages", first.stages.size()},
          {"decimation", decimation},
          {"mesh_grid", s.mesh_grid ? pipeline::to_json(*s.mesh_grid) : nlohmann::json(nullptr)},
          {"surfaces", surfaces},
          {"bytes", result.body.size()},
          {"seconds", result.seconds},
          {"stage_seconds", timings}};
}

}  // namespace medmesh::server
