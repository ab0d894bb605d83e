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
#include <functional>
#include <sstream>
#include <type_traits>
#include <utility>

#include "medmesh/error.hpp"

namespace medmesh::cascade {
namespace {

using nlohmann::json;
constexpr const char* kFormatName = "medmesh-cascade";

[[noreturn]] void invalid(const std::string& what) { throw Error(ErrorKind::InvalidInput, "model file: " + what); }

// nlohmann converts a floating-point number to an integer type with a plain cast, undefined
// behaviour out of range (found by model_file_fuzzer: 3.2e32 as a matrix's row count), and
// narrows a large integer silently: integer fields must hold integers within the type's range.
template <class T>
T integer(const json& v, const std::string& what) {
  if (!v.is_number_integer()) invalid(what + " must be an integer");
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (!std::in_range<T>(u)) invalid(what + " is out of range");
    return static_cast<T>(u);
  }
  const auto i = v.get<std::int64_t>();
  if (!std::in_range<T>(i)) invalid(what + " is out of range");
  return static_cast<T>(i);
}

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
  const auto rows = integer<std::int64_t>(j.at("rows"), where + ".rows");
  const auto cols = integer<std::int64_t>(j.at("cols"), where + ".cols");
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

template <class T>
T get(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) invalid(where + "." + key + " is missing");
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    return integer<T>(j.at(key), where + "." + key);
  } else {
    try {
      return j.at(key).get<T>();
    } catch (const json::exception&) {
      invalid(where + "." + key + " has the wrong type");
    }
  }
}

// One setting of the model file, written once: where it lives in "settings" (group, key), and
// how to write it and read it back (numbers, flags, lists, or an enum by its names).
struct SettingField {
  const char* group;  // "" for settings itself
  const char* key;
  std::function<json(const CascadeSettings&)> write;
  std::function<void(CascadeSettings&, const json& group, const std::string& where)> read;
};

template <class T, class Access>
SettingField value_field(const char* group, const char* key, Access access) {
  return {group, key, [access](const CascadeSettings& s) { return json(access(s)); },
          [access, key](CascadeSettings& s, const json& g, const std::string& where) {
            access(s) = get<T>(g, key, where);
          }};
}

template <class Enum, class Access>
SettingField enum_field(const char* group, const char* key, Access access,
                        std::vector<std::pair<const char*, Enum>> names) {
  return {group, key,
          [access, key, names](const CascadeSettings& s) -> json {
            for (const auto& [name, value] : names)
              if (access(s) == value) return name;
            invalid(std::string(key) + ": value without a name");
          },
          [access, key, names](CascadeSettings& s, const json& g, const std::string& where) {
            const auto text = get<std::string>(g, key, where);
            for (const auto& [name, value] : names)
              if (text == name) {
                access(s) = value;
                return;
              }
            invalid(where + "." + key + ": unknown value '" + text + "'");
          }};
}

const std::vector<SettingField>& setting_fields() {
  using staircase::StaircaseFalloff;
#define MEDMESH_SETTING(member) ([](auto& s) -> auto& { return s.member; })
  static const std::vector<SettingField> fields = {
      value_field<double>("detection", "normal_filter_threshold", MEDMESH_SETTING(detection.normal_filter.threshold)),
      value_field<int>("detection", "normal_filter_iterations", MEDMESH_SETTING(detection.normal_filter.iterations)),
      value_field<double>("detection", "density_radius", MEDMESH_SETTING(detection.direction.density_radius)),
      value_field<double>("detection", "orientation_change", MEDMESH_SETTING(detection.decoupling.orientation_change)),
      value_field<int>("laplacian", "iterations", MEDMESH_SETTING(laplacian.iterations)),
      enum_field<StaircaseFalloff>("laplacian", "falloff", MEDMESH_SETTING(laplacian.falloff),
                                   {{"global", StaircaseFalloff::Global}, {"local", StaircaseFalloff::Local}}),
      value_field<double>("laplacian", "local_radius_mm", MEDMESH_SETTING(laplacian.local_radius_mm)),
      value_field<double>("laplacian", "local_floor", MEDMESH_SETTING(laplacian.local_floor)),
      value_field<bool>("laplacian", "restore_volume", MEDMESH_SETTING(laplacian.restore_volume)),
      value_field<bool>("laplacian", "every_stage", MEDMESH_SETTING(laplacian_every_stage)),
      value_field<std::vector<double>>("descriptor", "thresholds", MEDMESH_SETTING(descriptor.thresholds)),
      value_field<int>("descriptor", "iterations", MEDMESH_SETTING(descriptor.iterations)),
      value_field<bool>("descriptor", "include_raw", MEDMESH_SETTING(descriptor.include_raw)),
      enum_field<DescriptorFrame>(
          "descriptor", "frame", MEDMESH_SETTING(descriptor.frame),
          {{"slice-aware", DescriptorFrame::SliceAware}, {"tensor", DescriptorFrame::NeighbourhoodTensor}}),
      value_field<double>("descriptor", "frame_radius_edges", MEDMESH_SETTING(descriptor.frame_radius_edges)),
      value_field<int>("vertex_update", "iterations", MEDMESH_SETTING(vertex_update.iterations)),
      value_field<int>("vertex_update", "max_step_halvings", MEDMESH_SETTING(vertex_update.max_step_halvings)),
      enum_field<MaskStart>(
          "", "mask_start", MEDMESH_SETTING(mask_start),
          {{"marching-cubes", MaskStart::MarchingCubes}, {"shape-interpolation", MaskStart::ShapeInterpolation}}),
      value_field<bool>("", "restore_volume", MEDMESH_SETTING(restore_volume)),
  };
#undef MEDMESH_SETTING
  return fields;
}

CascadeSettings settings_from_json(const json& j) {
  CascadeSettings s;
  for (const SettingField& f : setting_fields()) {
    const bool top = !*f.group;
    if (!top && !j.contains(f.group)) invalid(std::string("settings.") + f.group + " is missing");
    f.read(s, top ? j : j.at(f.group), top ? std::string("settings") : std::string("settings.") + f.group);
  }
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

// The slice prior (schema: "slice_prior"): band, feature count, the MLP's standardisation and layers.
json slice_prior_to_json(const volume::SlicePrior& prior) {
  json layers = json::array();
  for (std::size_t l = 0; l < prior.network.weights.size(); ++l)
    layers.push_back({{"weights", encode_matrix(prior.network.weights[l].cast<double>())},
                      {"bias", encode_vector(prior.network.biases[l].cast<double>())}});
  return {{"band_slices", prior.band_slices},
          {"features", volume::kSlicePriorFeatures},
          {"mean", encode_vector(prior.network.mean.cast<double>())},
          {"scale", encode_vector(prior.network.scale.cast<double>())},
          {"layers", layers}};
}

std::shared_ptr<const volume::SlicePrior> slice_prior_from_json(const json& j) {
  const std::string where = "slice_prior";
  auto prior = std::make_shared<volume::SlicePrior>();
  prior->band_slices = get<double>(j, "band_slices", where);
  if (!(prior->band_slices > 0 && prior->band_slices <= 4)) invalid(where + ".band_slices must lie in (0, 4]");
  if (get<int>(j, "features", where) != volume::kSlicePriorFeatures)
    invalid(where + ": trained on other features than this medmesh computes");
  prior->network.mean = decode_vector(j.at("mean"), where + ".mean").cast<float>();
  prior->network.scale = decode_vector(j.at("scale"), where + ".scale").cast<float>();
  const json& layers = j.at("layers");
  if (!layers.is_array()) invalid(where + ".layers must be an array");
  for (std::size_t l = 0; l < layers.size(); ++l) {
    const std::string at = where + ".layers[" + std::to_string(l) + "]";
    prior->network.weights.push_back(decode_matrix(layers[l].at("weights"), at + ".weights").cast<float>());
    prior->network.biases.push_back(decode_vector(layers[l].at("bias"), at + ".bias").cast<float>());
  }
  try {
    regression::check_shapes(prior->network);
  } catch (const Error& e) {
    invalid(where + ": " + e.what());
  }
  if (prior->network.inputs() != volume::kSlicePriorFeatures) invalid(where + ": input size differs from the features");
  return prior;
}

std::string sha256_hex(const std::string& text) { return "sha256:" + to_hex(sha256_digest(text)); }

json model_body(const CascadeModel& model) {
  json stages = json::array();
  for (const auto& s : model.stages) stages.push_back(regressor_to_json(s));
  json body = {{"format", kFormatName},
               {"format_version", kModelFormatVersion},
               {"name", model.name},
               {"description", model.description},
               {"settings", settings_to_json(model.settings)},
               {"stages", stages},
               {"provenance", model.provenance}};
  if (model.slice_prior) body["slice_prior"] = slice_prior_to_json(*model.slice_prior);
  return body;
}

}  // namespace

json settings_to_json(const CascadeSettings& s) {
  json out = json::object();
  for (const SettingField& f : setting_fields()) (*f.group ? out[f.group] : out)[f.key] = f.write(s);
  return out;
}

std::string serialize_model(CascadeModel& model) {
  json body = model_body(model);
  model.checksum = sha256_hex(body.dump());
  body["checksum"] = model.checksum;
  return body.dump(1);
}

CascadeModel parse_model(std::string_view text, SlicePriorReading prior) {
  json body;
  try {
    body = json::parse(text);
  } catch (const json::exception& e) {
    invalid(std::string("not JSON (") + e.what() + ")");
  }
  // Checked by type before reading: json::value() throws on a "format" that is not a string.
  if (!body.is_object() || !body.contains("format") || !body["format"].is_string() ||
      body["format"].get<std::string>() != kFormatName)
    invalid("not a medmesh cascade model");
  if (!body.contains("format_version") || !body["format_version"].is_number_integer())
    invalid("format_version is missing");
  const int version = integer<int>(body["format_version"], "format_version");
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
    if (prior == SlicePriorReading::Read && body.contains("slice_prior"))
      model.slice_prior = slice_prior_from_json(body["slice_prior"]);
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

CascadeModel load_model_file(const std::filesystem::path& path, SlicePriorReading prior) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw Error(ErrorKind::InvalidArgument, "cannot read model file " + path.string() + ": " + ec.message());
  if (size > 256u << 20) invalid(path.string() + " is larger than 256 MiB");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return parse_model(text.str(), prior);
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
