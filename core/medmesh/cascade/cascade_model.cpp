#include "medmesh/cascade/cascade_model.hpp"
#include "medmesh/byte_encoding.hpp"
#include "medmesh/resource_path.hpp"

#include <openssl/evp.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "medmesh/error.hpp"

namespace medmesh::cascade {
namespace {

using nlohmann::json;
constexpr const char* kFormatName = "medmesh-cascade";

[[noreturn]] void invalid(const std::string& what) { throw Error(ErrorKind::InvalidInput, "model file: " + what); }

// Matrices travel as base64 of little-endian float32 (exact and compact; schema: "matrix").
json encode_matrix(const Eigen::MatrixXd& m) {
  std::vector<float> values(static_cast<std::size_t>(m.size()));
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      values[static_cast<std::size_t>(r * m.cols() + c)] = static_cast<float>(m(r, c));
  const std::string text = to_base64({reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float)});
  return {{"rows", m.rows()}, {"cols", m.cols()}, {"float32_base64", text}};
}

Eigen::MatrixXd decode_matrix(const json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("rows") || !j.contains("cols") || !j.contains("float32_base64"))
    invalid(where + ": expected {rows, cols, float32_base64}");
  const auto rows = j.at("rows").get<std::int64_t>(), cols = j.at("cols").get<std::int64_t>();
  if (rows < 0 || cols < 0 || rows > 1'000'000 || cols > 10'000) invalid(where + ": absurd shape");
  const auto& text = j.at("float32_base64").get_ref<const std::string&>();
  const auto expected = static_cast<std::size_t>(rows * cols) * sizeof(float);
  if (text.size() != 4 * ((expected + 2) / 3)) invalid(where + ": data length does not match its shape");
  std::vector<unsigned char> bytes(text.size() / 4 * 3 + 3);
  if (EVP_DecodeBlock(bytes.data(), reinterpret_cast<const unsigned char*>(text.data()),
                      static_cast<int>(text.size())) < 0)
    invalid(where + ": data is not base64");
  std::vector<float> values(static_cast<std::size_t>(rows * cols));
  std::memcpy(values.data(), bytes.data(), expected);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r)
    for (Eigen::Index c = 0; c < cols; ++c) {
      const float v = values[static_cast<std::size_t>(r * cols + c)];
      if (!std::isfinite(v)) invalid(where + ": non-finite value");
      m(r, c) = v;
    }
  return m;
}

json encode_vector(const Eigen::VectorXd& v) { return encode_matrix(v.transpose()); }
Eigen::VectorXd decode_vector(const json& j, const std::string& where) {
  const Eigen::MatrixXd m = decode_matrix(j, where);
  if (m.rows() != 1) invalid(where + ": expected one row");
  return m.row(0).transpose();
}

const char* to_string(DescriptorFrame f) { return f == DescriptorFrame::SliceAware ? "slice-aware" : "tensor"; }
const char* to_string(MaskStart s) {
  return s == MaskStart::ShapeInterpolation ? "shape-interpolation" : "marching-cubes";
}
const char* to_string(staircase::StaircaseFalloff f) {
  return f == staircase::StaircaseFalloff::Local ? "local" : "global";
}

json settings_to_json(const CascadeSettings& s) {
  return {
      {"detection",
       {{"normal_filter_threshold", s.detection.normal_filter.threshold},
        {"normal_filter_iterations", s.detection.normal_filter.iterations},
        {"density_radius", s.detection.direction.density_radius},
        {"orientation_change", s.detection.decoupling.orientation_change}}},
      {"laplacian",
       {{"iterations", s.laplacian.iterations},
        {"falloff", to_string(s.laplacian.falloff)},
        {"local_radius_mm", s.laplacian.local_radius_mm},
        {"local_floor", s.laplacian.local_floor},
        {"restore_volume", s.laplacian.restore_volume},
        {"every_stage", s.laplacian_every_stage}}},
      {"descriptor",
       {{"thresholds", s.descriptor.thresholds},
        {"iterations", s.descriptor.iterations},
        {"include_raw", s.descriptor.include_raw},
        {"frame", to_string(s.descriptor.frame)},
        {"frame_radius_edges", s.descriptor.frame_radius_edges}}},
      {"vertex_update",
       {{"iterations", s.vertex_update.iterations}, {"max_step_halvings", s.vertex_update.max_step_halvings}}},
      {"mask_start", to_string(s.mask_start)},
      {"restore_volume", s.restore_volume},
  };
}

template <class T>
T get(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) invalid(where + "." + key + " is missing");
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    invalid(where + "." + key + " has the wrong type");
  }
}

template <class Enum>
Enum get_enum(const json& j, const char* key, const std::string& where,
              std::initializer_list<std::pair<const char*, Enum>> names) {
  const auto text = get<std::string>(j, key, where);
  for (const auto& [name, value] : names)
    if (text == name) return value;
  invalid(where + "." + key + ": unknown value '" + text + "'");
}

CascadeSettings settings_from_json(const json& j) {
  CascadeSettings s;
  const json& det = j.at("detection");
  s.detection.normal_filter.threshold = get<double>(det, "normal_filter_threshold", "settings.detection");
  s.detection.normal_filter.iterations = get<int>(det, "normal_filter_iterations", "settings.detection");
  s.detection.direction.density_radius = get<double>(det, "density_radius", "settings.detection");
  s.detection.decoupling.orientation_change = get<double>(det, "orientation_change", "settings.detection");
  const json& lap = j.at("laplacian");
  s.laplacian.iterations = get<int>(lap, "iterations", "settings.laplacian");
  s.laplacian.falloff = get_enum<staircase::StaircaseFalloff>(
      lap, "falloff", "settings.laplacian",
      {{"global", staircase::StaircaseFalloff::Global}, {"local", staircase::StaircaseFalloff::Local}});
  s.laplacian.local_radius_mm = get<double>(lap, "local_radius_mm", "settings.laplacian");
  s.laplacian.local_floor = get<double>(lap, "local_floor", "settings.laplacian");
  s.laplacian.restore_volume = get<bool>(lap, "restore_volume", "settings.laplacian");
  s.laplacian_every_stage = get<bool>(lap, "every_stage", "settings.laplacian");
  const json& desc = j.at("descriptor");
  s.descriptor.thresholds = get<std::vector<double>>(desc, "thresholds", "settings.descriptor");
  s.descriptor.iterations = get<int>(desc, "iterations", "settings.descriptor");
  s.descriptor.include_raw = get<bool>(desc, "include_raw", "settings.descriptor");
  s.descriptor.frame = get_enum<DescriptorFrame>(
      desc, "frame", "settings.descriptor",
      {{"slice-aware", DescriptorFrame::SliceAware}, {"tensor", DescriptorFrame::NeighbourhoodTensor}});
  s.descriptor.frame_radius_edges = get<double>(desc, "frame_radius_edges", "settings.descriptor");
  const json& vu = j.at("vertex_update");
  s.vertex_update.iterations = get<int>(vu, "iterations", "settings.vertex_update");
  s.vertex_update.max_step_halvings = get<int>(vu, "max_step_halvings", "settings.vertex_update");
  s.mask_start = get_enum<MaskStart>(
      j, "mask_start", "settings",
      {{"marching-cubes", MaskStart::MarchingCubes}, {"shape-interpolation", MaskStart::ShapeInterpolation}});
  s.restore_volume = get<bool>(j, "restore_volume", "settings");
  if (s.laplacian.iterations < 0 || s.laplacian.iterations > 1000 || s.vertex_update.iterations < 0 ||
      s.vertex_update.iterations > 1000 || s.descriptor.iterations < 1 || s.descriptor.iterations > 1000 ||
      s.descriptor.thresholds.size() > 64 || s.detection.normal_filter.iterations < 0 ||
      s.detection.normal_filter.iterations > 1000)
    invalid("settings out of range");
  return s;
}

json regressor_to_json(const regression::NormalRegressor& r) {
  json networks = json::array();
  for (const auto& n : r.networks)
    networks.push_back({{"mean", encode_vector(n.mean)},
                        {"scale", encode_vector(n.scale)},
                        {"weights", encode_matrix(n.weights)},
                        {"bias", encode_vector(n.bias)},
                        {"output", encode_matrix(n.output)}});
  return {{"centroids", encode_matrix(r.centroids)}, {"networks", networks}};
}

regression::NormalRegressor regressor_from_json(const json& j, int dims, const std::string& where) {
  regression::NormalRegressor r;
  r.centroids = decode_matrix(j.at("centroids"), where + ".centroids");
  const json& networks = j.at("networks");
  if (!networks.is_array() || networks.size() != static_cast<std::size_t>(r.centroids.rows()) || networks.empty())
    invalid(where + ": one network per centroid is needed");
  if (r.centroids.cols() != dims) invalid(where + ": centroid width differs from the descriptor's dimension");
  for (std::size_t k = 0; k < networks.size(); ++k) {
    const std::string at = where + ".networks[" + std::to_string(k) + "]";
    const json& n = networks[k];
    regression::RbfNetwork net;
    net.mean = decode_vector(n.at("mean"), at + ".mean");
    net.scale = decode_vector(n.at("scale"), at + ".scale");
    net.weights = decode_matrix(n.at("weights"), at + ".weights");
    net.bias = decode_vector(n.at("bias"), at + ".bias");
    net.output = decode_matrix(n.at("output"), at + ".output");
    if (net.mean.size() != dims || net.scale.size() != dims || net.weights.cols() != dims ||
        net.bias.size() != net.weights.rows() || net.output.rows() != net.weights.rows() || net.output.cols() != 3 ||
        net.weights.rows() < 1)
      invalid(at + ": inconsistent shapes");
    r.networks.push_back(std::move(net));
  }
  return r;
}

std::string sha256_hex(const std::string& text) { return "sha256:" + to_hex(sha256_digest(text)); }

json model_body(const CascadeModel& model) {
  json stages = json::array();
  for (const auto& s : model.stages) stages.push_back(regressor_to_json(s));
  return {{"format", kFormatName},
          {"format_version", kModelFormatVersion},
          {"name", model.name},
          {"description", model.description},
          {"settings", settings_to_json(model.settings)},
          {"stages", stages},
          {"provenance", model.provenance}};
}

}  // namespace

std::string serialize_model(CascadeModel& model) {
  json body = model_body(model);
  model.checksum = sha256_hex(body.dump());
  body["checksum"] = model.checksum;
  return body.dump(1);
}

CascadeModel parse_model(std::string_view text) {
  json body;
  try {
    body = json::parse(text);
  } catch (const json::exception& e) {
    invalid(std::string("not JSON (") + e.what() + ")");
  }
  if (!body.is_object() || body.value("format", "") != kFormatName) invalid("not a medmesh cascade model");
  if (!body.contains("format_version") || !body["format_version"].is_number_integer())
    invalid("format_version is missing");
  const int version = body["format_version"].get<int>();
  if (version != kModelFormatVersion)
    throw Error(ErrorKind::UnsupportedFormat, "model file: format_version " + std::to_string(version) +
                                                  " is not supported (this medmesh reads version " +
                                                  std::to_string(kModelFormatVersion) + ")");
  if (!body.contains("checksum") || !body["checksum"].is_string()) invalid("checksum is missing");
  const std::string stated = body["checksum"].get<std::string>();
  body.erase("checksum");
  const std::string actual = sha256_hex(body.dump());
  if (stated != actual) invalid("checksum mismatch (the file is corrupt or was edited)");
  CascadeModel model;
  try {
    model.name = get<std::string>(body, "name", "model");
    model.description = get<std::string>(body, "description", "model");
    model.settings = settings_from_json(body.at("settings"));
    model.provenance = body.value("provenance", json::object());
    const json& stages = body.at("stages");
    if (!stages.is_array()) invalid("stages must be an array");
    for (std::size_t s = 0; s < stages.size(); ++s)
      model.stages.push_back(
          regressor_from_json(stages[s], model.settings.descriptor.dims(), "stages[" + std::to_string(s) + "]"));
  } catch (const json::exception& e) {
    invalid(std::string("malformed (") + e.what() + ")");
  }
  model.checksum = actual;
  return model;
}

void save_model_file(CascadeModel& model, const std::filesystem::path& path) {
  const std::string text = serialize_model(model);
  std::ofstream out(path, std::ios::binary);
  if (!out || !(out << text)) throw Error(ErrorKind::InvalidArgument, "cannot write model file " + path.string());
}

CascadeModel load_model_file(const std::filesystem::path& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(ErrorKind::InvalidArgument, "cannot read model file " + path.string() + ": " + ec.message());
  if (size > 256u << 20) invalid(path.string() + " is larger than 256 MiB");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return parse_model(text.str());
  } catch (const Error& e) {
    throw Error(e.kind(), path.string() + ": " + e.what());
  }
}

std::filesystem::path default_model_path() {
  if (const char* env = std::getenv("MEDMESH_MODEL"); env && *env) return env;
  const auto found = find_resource({"../share/medmesh/models/default.mmodel.json",  // cmake --install
                                    "../models/default.mmodel.json",                // build/cli → source tree
                                    "../../models/default.mmodel.json"},            // build/<dir>/…
                                   {std::filesystem::path(MEDMESH_SOURCE_MODELS_DIR) / "default.mmodel.json"},
                                   [](const std::filesystem::path& p) {
                                     std::error_code ec;
                                     return std::filesystem::exists(p, ec);
                                   });
  if (found) return *found;
  throw Error(ErrorKind::InvalidArgument,
              "no default model found: set MEDMESH_MODEL or pass --model (looked next to the executable and in " +
                  std::string(MEDMESH_SOURCE_MODELS_DIR) + ")");
}

}  // namespace medmesh::cascade
