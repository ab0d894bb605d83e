// One job's pipeline (README, "Architecture"): bytes → Mesh (or mask label layers → one surface per label,
// per segment for a DICOM SEG) → clean_mesh → cascade::optimize_mesh / optimize_mask →
// decimate_mesh → frame → write_mesh.
#include "optimize_work.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "medmesh/cascade/optimize.hpp"
#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/io/sandboxed_decode.hpp"
#include "medmesh/topology/decimate.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"
#include "medmesh/volume/label_surfaces.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace medmesh::server {
namespace {

class StageClock {
 public:
  explicit StageClock(JobResult& result) : result_(result) {}
  template <class F>
  auto time(const std::string& stage, F&& f) {
    const auto t0 = Clock::now();
    struct Record {
      JobResult& r;
      const std::string& s;
      Clock::time_point t0;
      ~Record() { r.stage_seconds.emplace_back(s, std::chrono::duration<double>(Clock::now() - t0).count()); }
    } record{result_, stage, t0};
    return f();
  }

 private:
  JobResult& result_;
};

std::string vec_text(const Vec3& v) {
  std::ostringstream o;
  o.precision(6);
  o << v.x() << ',' << v.y() << ',' << v.z();
  return o.str();
}

std::string num_text(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

}  // namespace

JobResult run_optimize(const OptimizeRequest& request, const std::string& body, const InputLimits& base_limits,
                       Clock::time_point deadline, const Progress& progress) {
  JobResult result;
  StageClock clock(result);
  const auto started = Clock::now();
  const cascade::CascadeModel& model = request.model->model;
  InputLimits limits = base_limits;
  // A decode cannot report progress, so it gets what is left of the request's deadline.
  limits.decode_timeout_seconds =
      std::max(0.1, std::min(limits.decode_timeout_seconds, std::chrono::duration<double>(deadline - started).count()));
  const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(body.data()), body.size());

  cascade::OptimizeParams params;
  params.stages = request.stages;
  params.mask_pipeline = request.pipeline;
  params.slice_direction = request.slice_direction;

  std::vector<Mesh> surfaces;
  std::vector<std::int32_t> labels;
  std::vector<cascade::OptimizeReport> reports;
  double detection = 0, cascade_s = 0, surface_s = 0;
  bool labelled = false;  // one surface per label, labelled per vertex
  // Decoders of untrusted bytes run in a memory-capped child; under AddressSanitizer (no cap,
  // fork-unsafe allocator) in process.
  DecodeOptions decode;
  decode.sandboxed = sandbox_caps_memory();
  progress.report("decode", 0.0);
  if (request.input.volume) {
    const io::LabelLayers layers = clock.time(
        "decode", [&] { return io::read_volume_layers(bytes, request.input.volume_format, limits, decode); });
    if (layers.layers.front().num_voxels() * layers.layers.size() > limits.max_voxels)
      throw Error(ErrorKind::TooLarge, "mask volume over the voxel limit");
    const std::vector<std::int32_t> present = layers.present_labels();
    if (present.empty()) throw Error(ErrorKind::Unusable, "the mask is empty: no non-zero voxel");
    // A segmentation's segments are separate surfaces by default; a label map's default is the
    // union of its non-zero voxels.
    std::vector<std::optional<std::int32_t>> wanted;
    if (request.label) {
      layers.layer_of(*request.label);  // Unusable (422) naming the present labels when absent
      wanted.push_back(request.label);
    } else if (request.all_labels || layers.per_segment) {
      labelled = true;
      for (std::int32_t l : present) wanted.emplace_back(l);
    } else {
      wanted.emplace_back(std::nullopt);
    }
    for (const auto& label : wanted) {
      cascade::OptimizeReport report;
      cascade::MaskSurfaceParams surface;
      surface.label = label;
      const MaskVolume& volume = label ? layers.layer_of(*label) : layers.layers.front();
      Mesh mesh = cascade::optimize_mask(volume, surface, model, params, &report, progress);
      if (mesh.num_faces() > limits.max_faces)
        throw Error(ErrorKind::TooLarge, "the surface has " + std::to_string(mesh.num_faces()) + " faces, over the limit");
      surfaces.push_back(std::move(mesh));
      labels.push_back(label.value_or(0));
      reports.push_back(report);
    }
  } else {
    Mesh mesh = clock.time("decode", [&] { return io::read_mesh(bytes, request.input.mesh_format, limits, decode); });
    progress.report("clean", 0.0);
    clock.time("clean", [&] { return clean_mesh(mesh); });
    if (mesh.empty()) throw Error(ErrorKind::Unusable, "no faces left after cleaning the mesh");
    reports.push_back(cascade::optimize_mesh(mesh, model, params, progress));
    surfaces.push_back(std::move(mesh));
    labels.push_back(0);
  }
  for (const auto& r : reports) {
    detection += r.detection_seconds;
    surface_s += r.surface_seconds;
    double stages = 0;
    for (const auto& s : r.stages) stages += s.seconds;
    cascade_s += stages;
  }
  if (surface_s > 0) result.stage_seconds.emplace_back("surface", surface_s);
  result.stage_seconds.emplace_back("detect", detection);
  result.stage_seconds.emplace_back("cascade", cascade_s);

  std::size_t faces_optimised = 0;
  for (const Mesh& m : surfaces) faces_optimised += m.num_faces();
  nlohmann::json decimation = nullptr;
  if (request.decimate) {
    const DecimateRequest& d = *request.decimate;
    clock.time("decimate", [&] {
      std::size_t before = 0, after = 0;
      bool reached = true;
      for (Mesh& m : surfaces) {
        const double share = static_cast<double>(m.num_faces()) / static_cast<double>(faces_optimised);
        DecimateParams p;
        p.max_error_mm = d.max_error_mm;
        p.target_faces = d.fraction ? static_cast<std::size_t>(std::llround(*d.fraction * double(m.num_faces())))
                                    : static_cast<std::size_t>(std::llround(share * double(*d.faces)));
        p.target_faces = std::clamp<std::size_t>(p.target_faces, 4, m.num_faces());
        const DecimateReport r = decimate_mesh(m, p, progress);
        before += r.faces_before;
        after += r.faces_after;
        reached = reached && r.reached_target;
      }
      decimation = {{"faces_before", before}, {"faces_after", after}, {"reached_target", reached},
                    {"max_error_mm", d.max_error_mm}};
      return 0;
    });
  }

  WorldFrame frame = surfaces.front().frame;
  if (request.frame && *request.frame != frame) {
    if (frame == WorldFrame::Unknown)
      throw Error(ErrorKind::InvalidArgument, "the input's world frame is unknown; cannot convert it");
    for (Mesh& m : surfaces) convert_frame(m, *request.frame);
    frame = *request.frame;
  }

  std::vector<std::int32_t> vertex_labels;
  Mesh out = surfaces.size() == 1 ? std::move(surfaces.front()) : merge_label_surfaces(surfaces, labels, vertex_labels);
  if (labelled && surfaces.size() == 1) vertex_labels.assign(out.num_vertices(), labels.front());
  // Other formats hold the surfaces side by side without their labels.
  if (request.output != io::MeshFormat::Draco) vertex_labels.clear();
  progress.report("encode", 0.0);
  io::MeshWriteOptions write;
  write.draco_position_bits = request.quantization_bits;
  write.comment = std::string("medmesh ") + MEDMESH_VERSION + " model " + request.model->name + " frame " + to_string(frame);
  write.vertex_labels = std::move(vertex_labels);
  const std::vector<std::uint8_t> encoded = clock.time("encode", [&] { return io::write_mesh(out, request.output, write); });
  result.body.assign(reinterpret_cast<const char*>(encoded.data()), encoded.size());
  result.content_type = output_media_type(request.output);
  result.filename = std::string("result.") + output_extension(request.output);

  double volume_before = 0, volume_after = 0;
  for (const auto& r : reports) {
    volume_before += r.volume_before;
    volume_after += r.volume_after;
  }
  if (request.decimate) volume_after = signed_volume(out);
  const cascade::OptimizeReport& first = reports.front();
  const double total = std::chrono::duration<double>(Clock::now() - started).count();

  auto& h = result.headers;
  h.emplace("X-Medmesh-Version", MEDMESH_VERSION);
  h.emplace("X-Medmesh-Model", request.model->name);
  h.emplace("X-Medmesh-Model-Checksum", model.checksum);
  h.emplace("X-Medmesh-Pipeline", cascade::to_string(first.pipeline));
  h.emplace("X-Medmesh-Frame", to_string(frame));
  h.emplace("X-Medmesh-Faces", std::to_string(out.num_faces()));
  h.emplace("X-Medmesh-Vertices", std::to_string(out.num_vertices()));
  h.emplace("X-Medmesh-Volume-Before", num_text(volume_before));
  h.emplace("X-Medmesh-Volume-After", num_text(volume_after));
  h.emplace("X-Medmesh-Slice-Direction", vec_text(first.slice_direction));
  h.emplace("X-Medmesh-Slice-Direction-Estimated", first.slice_direction_estimated ? "true" : "false");
  if (request.input.volume && (labelled || request.label)) {
    std::string list;
    for (std::size_t i = 0; i < labels.size(); ++i) {
      if (i) list += ',';
      list += std::to_string(labels[i]);
    }
    h.emplace("X-Medmesh-Labels", list);
  }
  std::string timing;
  for (const auto& [stage, s] : result.stage_seconds) timing += stage + ";dur=" + num_text(s * 1000.0) + ", ";
  timing += "work;dur=" + num_text(total * 1000.0);
  h.emplace("Server-Timing", timing);

  nlohmann::json per_label = nlohmann::json::array();
  for (std::size_t i = 0; i < reports.size(); ++i)
    per_label.push_back({{"label", labels[i]}, {"faces", reports[i].faces}, {"volume_before", reports[i].volume_before},
                         {"volume_after", reports[i].volume_after}});
  result.stats = {{"pipeline", cascade::to_string(first.pipeline)},
                  {"model", request.model->name},
                  {"model_checksum", model.checksum},
                  {"version", MEDMESH_VERSION},
                  {"frame", to_string(frame)},
                  {"faces", out.num_faces()},
                  {"vertices", out.num_vertices()},
                  {"volume_before", volume_before},
                  {"volume_after", volume_after},
                  {"slice_direction", {first.slice_direction.x(), first.slice_direction.y(), first.slice_direction.z()}},
                  {"slice_direction_estimated", first.slice_direction_estimated},
                  {"staircase_vertices", first.staircase_vertices},
                  {"stages", first.stages.size()},
                  {"decimation", decimation},
                  {"surfaces", per_label},
                  {"bytes", result.body.size()},
                  {"seconds", total}};
  nlohmann::json timings = nlohmann::json::object();
  for (const auto& [stage, s] : result.stage_seconds) timings[stage] = s;
  result.stats["stage_seconds"] = timings;
  return result;
}

}  // namespace medmesh::server
