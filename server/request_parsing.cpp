// Request validation on the HTTP thread: cheap checks only (media types, magic numbers, query
// syntax and ranges); decoding and everything heavier happens on a worker.
#include "request_parsing.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <span>

#include "medmesh/error.hpp"
#include "medmesh/parameter_text.hpp"

namespace medmesh::server {
namespace {

struct MediaType {
  const char* type;
  bool volume;
  std::optional<io::MeshFormat> mesh;
  std::optional<volume::VolumeFormat> vol;
};

const MediaType kMediaTypes[] = {
    {"application/x-draco", false, io::MeshFormat::Draco, std::nullopt},
    {"model/x-draco", false, io::MeshFormat::Draco, std::nullopt},
    {"application/x-ply", false, io::MeshFormat::Ply, std::nullopt},
    {"application/ply", false, io::MeshFormat::Ply, std::nullopt},
    {"model/x-ply", false, io::MeshFormat::Ply, std::nullopt},
    {"model/obj", false, io::MeshFormat::Obj, std::nullopt},
    {"application/x-tgif", false, io::MeshFormat::Obj, std::nullopt},
    {"model/stl", false, io::MeshFormat::Stl, std::nullopt},
    {"application/sla", false, io::MeshFormat::Stl, std::nullopt},
    {"model/x.stl-binary", false, io::MeshFormat::Stl, std::nullopt},
    {"model/x.stl-ascii", false, io::MeshFormat::Stl, std::nullopt},
    {"application/x-nifti", true, std::nullopt, volume::VolumeFormat::Nifti},
    {"application/nifti", true, std::nullopt, volume::VolumeFormat::Nifti},
    {"application/gzip", true, std::nullopt, volume::VolumeFormat::NiftiGz},
    {"application/x-gzip", true, std::nullopt, volume::VolumeFormat::NiftiGz},
    {"application/x-nrrd", true, std::nullopt, volume::VolumeFormat::Nrrd},
    {"application/dicom", true, std::nullopt, volume::VolumeFormat::DicomSeg},
};

bool is_sniff_type(const std::string& t) { return t.empty() || t == "application/octet-stream"; }

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

// A multipart part without a useful type: its file name's extension decides.
std::optional<InputType> from_filename(const std::string& filename) {
  if (filename.empty()) return std::nullopt;
  if (const auto v = volume::volume_format_from_path(filename)) return InputType{true, std::nullopt, v};
  if (const auto m = io::mesh_format_from_path(filename)) return InputType{false, m, std::nullopt};
  return std::nullopt;
}

std::string describe(const InputType& t) {
  if (t.volume) {
    switch (*t.volume_format) {
      case volume::VolumeFormat::Nifti: return "NIfTI";
      case volume::VolumeFormat::NiftiGz: return "gzip (NIfTI .nii.gz)";
      case volume::VolumeFormat::Nrrd: return "NRRD";
      case volume::VolumeFormat::DicomSeg: return "DICOM";
    }
  }
  return io::to_string(*t.mesh_format);
}

// .nii and .nii.gz are one family: a gzip media type may carry either.
int family(volume::VolumeFormat f) {
  return f == volume::VolumeFormat::Nrrd ? 1 : f == volume::VolumeFormat::DicomSeg ? 2 : 0;
}

double query_number(const std::string& name, const std::string& text) {
  if (const auto v = parse_number(text)) return *v;
  throw Error(ErrorKind::InvalidArgument, "query parameter " + name + "='" + text + "' is not a number");
}

long long query_integer(const std::string& name, const std::string& text, long long lo, long long hi) {
  const double v = query_number(name, text);
  if (v != std::floor(v) || v < static_cast<double>(lo) || v > static_cast<double>(hi))
    throw Error(ErrorKind::InvalidArgument, "query parameter " + name + "='" + text + "' must be an integer in [" +
                                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<long long>(v);
}

Vec3 parse_slice_direction(const std::string& text) {
  if (const auto v = parse_direction(text)) return *v;
  throw Error(
      ErrorKind::InvalidArgument,
      "slice_direction must be x, y, z, auto or three comma-separated numbers (not all zero), got '" + text + "'");
}

}  // namespace

InputType classify_upload(const Upload& upload) {
  const std::string type = lower(upload.content_type);
  if (type == "application/x-www-form-urlencoded")
    throw Error(ErrorKind::UnsupportedFormat,
                "application/x-www-form-urlencoded bodies are not accepted; send the file with its own "
                "Content-Type or application/octet-stream (curl: -H 'Content-Type: application/octet-stream')");
  std::optional<InputType> declared;
  if (!is_sniff_type(type)) {
    for (const MediaType& m : kMediaTypes)
      if (type == m.type) declared = InputType{m.volume, m.mesh, m.vol};
    if (!declared)
      throw Error(ErrorKind::UnsupportedFormat,
                  "unsupported Content-Type '" + type + "'; see GET /openapi.yaml for the accepted media types");
  } else if (upload.multipart) {
    declared = from_filename(upload.filename);
  }

  const auto* data = reinterpret_cast<const std::uint8_t*>(upload.bytes().data());
  const std::span<const std::uint8_t> bytes(data, upload.bytes().size());
  std::optional<InputType> sniffed;
  // Volumes first: their magic numbers are exact, while the binary-STL size rule can match anything.
  if (const auto v = volume::sniff_volume_format(bytes))
    sniffed = InputType{true, std::nullopt, v};
  else if (const auto m = io::sniff_mesh_format(bytes))
    sniffed = InputType{false, m, std::nullopt};

  if (!sniffed && !declared)
    throw Error(ErrorKind::UnsupportedFormat,
                "the body is not a recognised mesh (Draco, PLY, OBJ, STL) or mask volume (NIfTI, NRRD, DICOM SEG)");
  if (!sniffed) return *declared;  // the decoder decides whether the declared format parses
  if (declared) {
    const bool same = declared->volume == sniffed->volume &&
                      (declared->volume ? family(*declared->volume_format) == family(*sniffed->volume_format)
                                        : declared->mesh_format == sniffed->mesh_format);
    if (!same)
      throw Error(ErrorKind::UnsupportedFormat,
                  "the body is declared as " + describe(*declared) + " but its bytes are " + describe(*sniffed));
  }
  return *sniffed;
}

OptimizeRequest parse_optimize_request(const HttpRequest& request, const ModelRegistry& models) {
  static const std::set<std::string> known{"model",  "pipeline",        "stages",        "label",
                                           "labels", "slice_direction", "format",        "quantization",
                                           "frame",  "decimate",        "decimate_error"};
  for (const auto& [key, value] : request.query) {
    if (!known.count(key)) throw Error(ErrorKind::InvalidArgument, "unknown query parameter '" + key + "'");
    if (request.query.count(key) > 1)
      throw Error(ErrorKind::InvalidArgument, "query parameter '" + key + "' given more than once");
  }
  if (!request.upload || request.upload->bytes().empty())
    throw Error(ErrorKind::InvalidInput, "empty body: send a mesh or a mask volume");

  OptimizeRequest r;
  r.input = classify_upload(*request.upload);

  const std::string model_name = request.query_value("model").value_or(models.default_name());
  const LoadedModel* model = models.find(model_name);
  if (!model) throw Error(ErrorKind::InvalidArgument, "unknown model '" + model_name + "'; see GET /v1/models");
  pipeline::OptimizeJob& job = r.job;
  job.model = &model->model;
  job.model_name = model->name;

  if (const auto s = request.query_value("stages")) {
    const auto total = static_cast<long long>(model->model.stages.size());
    job.params.stages = static_cast<int>(query_integer("stages", *s, 0, total));
  }
  if (const auto p = request.query_value("pipeline")) {
    const auto pipeline = cascade::parse_mask_pipeline(*p);
    if (!pipeline) throw Error(ErrorKind::InvalidArgument, "pipeline must be slice-aware or cascade, got '" + *p + "'");
    job.params.mask_pipeline = *pipeline;
  }
  const auto label = request.query_value("label");
  const auto labels = request.query_value("labels");
  if (label && labels) throw Error(ErrorKind::InvalidArgument, "give either label or labels=all, not both");
  if ((label || labels) && !r.input.volume)
    throw Error(ErrorKind::InvalidArgument, "label and labels apply to mask volumes, not to meshes");
  if (label) job.labels.label = static_cast<std::int32_t>(query_integer("label", *label, 1, 2147483647LL));
  if (labels) {
    if (*labels != "all") throw Error(ErrorKind::InvalidArgument, "labels accepts only 'all'");
    job.labels.all_labels = true;
  }
  if (const auto d = request.query_value("slice_direction"); d && *d != "auto")
    job.params.slice_direction = parse_slice_direction(*d);

  if (const auto f = request.query_value("format")) {
    static const std::pair<const char*, io::MeshFormat> formats[] = {{"drc", io::MeshFormat::Draco},
                                                                     {"draco", io::MeshFormat::Draco},
                                                                     {"ply", io::MeshFormat::Ply},
                                                                     {"obj", io::MeshFormat::Obj},
                                                                     {"stl", io::MeshFormat::Stl}};
    const auto it = std::find_if(std::begin(formats), std::end(formats), [&](const auto& p) { return *f == p.first; });
    if (it == std::end(formats))
      throw Error(ErrorKind::InvalidArgument, "format must be drc, ply, obj or stl, got '" + *f + "'");
    r.output = it->second;
  }
  if (const auto q = request.query_value("quantization")) {
    if (r.output != io::MeshFormat::Draco)
      throw Error(ErrorKind::InvalidArgument, "quantization applies to format=drc");
    r.quantization_bits = static_cast<int>(query_integer("quantization", *q, 8, 30));
  }
  // A SEG's segments are separate surfaces whatever the format (its default); only Draco keeps
  // the labels, other formats hold the surfaces side by side in one file. A label map asked for
  // labels=all wants the labels, which only Draco carries.
  const bool segmentation = r.input.volume_format == volume::VolumeFormat::DicomSeg;
  if (job.labels.all_labels && r.output != io::MeshFormat::Draco && !segmentation)
    throw Error(ErrorKind::InvalidArgument,
                "labels=all returns one Draco mesh with a per-vertex 'label' attribute; use format=drc");
  if (const auto fr = request.query_value("frame")) {
    if (*fr != "ras" && *fr != "lps")
      throw Error(ErrorKind::InvalidArgument, "frame must be ras or lps, got '" + *fr + "'");
    if (!r.input.volume)
      throw Error(ErrorKind::InvalidArgument, "frame needs a mask volume input: mesh files carry no world frame");
    job.frame = *fr == "ras" ? WorldFrame::RAS : WorldFrame::LPS;
  }
  const auto dec = request.query_value("decimate");
  const auto dec_err = request.query_value("decimate_error");
  if (dec_err && !dec) throw Error(ErrorKind::InvalidArgument, "decimate_error needs decimate");
  if (dec) {
    pipeline::DecimateTarget d;
    const double v = query_number("decimate", *dec);
    if (v > 0 && v < 1)
      d.fraction = v;
    else if (v >= 4 && v == std::floor(v) && v <= 1e12)
      d.faces = static_cast<std::size_t>(v);
    else
      throw Error(ErrorKind::InvalidArgument,
                  "decimate must be a fraction in (0, 1) or a face count ≥ 4, got '" + *dec + "'");
    if (dec_err) {
      d.max_error_mm = query_number("decimate_error", *dec_err);
      if (d.max_error_mm <= 0) throw Error(ErrorKind::InvalidArgument, "decimate_error must be positive (mm)");
    }
    job.decimate = d;
  }
  return r;
}

const char* output_media_type(io::MeshFormat format) noexcept {
  switch (format) {
    case io::MeshFormat::Draco: return "application/x-draco";
    case io::MeshFormat::Ply: return "application/x-ply";
    case io::MeshFormat::Obj: return "model/obj";
    case io::MeshFormat::Stl: return "model/stl";
    case io::MeshFormat::Off: return "application/x-off";
  }
  return "application/octet-stream";
}

const char* output_extension(io::MeshFormat format) noexcept {
  switch (format) {
    case io::MeshFormat::Draco: return "drc";
    case io::MeshFormat::Ply: return "ply";
    case io::MeshFormat::Obj: return "obj";
    case io::MeshFormat::Stl: return "stl";
    case io::MeshFormat::Off: return "off";
  }
  return "bin";
}

}  // namespace medmesh::server
