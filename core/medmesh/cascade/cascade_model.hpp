#pragma once
// A trained cascade (the paper's §4.3): every setting needed to run it, one regressor per stage, and its
// provenance. The file format (JSON, versioned, SHA-256 checksummed) is proto/cascade-model.schema.json.
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "medmesh/cascade/ufnd_descriptor.hpp"
#include "medmesh/filters/vertex_update.hpp"
#include "medmesh/regression/normal_regressor.hpp"
#include "medmesh/staircase/detect_staircases.hpp"
#include "medmesh/staircase/staircase_laplacian.hpp"
#include "medmesh/volume/slice_prior.hpp"

namespace medmesh::cascade {

inline constexpr int kModelFormatVersion = 1;

// Surface a mask input starts from before the cascade runs.
enum class MaskStart { MarchingCubes, ShapeInterpolation };

struct CascadeSettings {
  staircase::StaircaseParams detection;
  staircase::StaircaseLaplacianParams laplacian;
  // The paper's §4.3: Laplacian, regression, vertex update in every stage; false: the Laplacian in stage 1 only.
  bool laplacian_every_stage = true;
  UfndParams descriptor;
  filters::VertexUpdateParams vertex_update;  // 10 iterations [paper]
  MaskStart mask_start = MaskStart::MarchingCubes;
  // Not in the paper: after the last stage, a uniform normal offset restores the input's enclosed
  // volume (the vertex update and Laplacian shrink thin tubes by 5-6 % otherwise).
  bool restore_volume = true;
};

struct CascadeModel {
  std::string name;
  std::string description;
  CascadeSettings settings;
  std::vector<regression::NormalRegressor> stages;
  // The slice-aware pipeline's learned correction between kept slices; null: the cubic alone.
  std::shared_ptr<const volume::SlicePrior> slice_prior;
  nlohmann::json provenance = nlohmann::json::object();  // training data, seed, command, metrics
  std::string checksum;  // "sha256:<hex>" of the canonical body; filled by serialize/parse
};

// The settings as the model file writes them (group → key → value, enums by name): also what
// GET /v1/models shows, so the file, the reader and the service agree on every name.
nlohmann::json settings_to_json(const CascadeSettings& settings);

// Canonical JSON text with format_version and checksum.
std::string serialize_model(CascadeModel& model);
// What of a model file to read: all of it to run the model; without the slice prior when the
// caller replaces it (`medmesh train --slice-prior --base`), so a base whose prior was trained on
// another feature set still serves.
enum class SlicePriorReading { Read, Skip };

// Throws InvalidInput (malformed, checksum mismatch, inconsistent shapes) or UnsupportedFormat
// (other format_version) with a message naming the problem.
CascadeModel parse_model(std::string_view text, SlicePriorReading prior = SlicePriorReading::Read);

void save_model_file(CascadeModel& model, const std::filesystem::path& path);
CascadeModel load_model_file(const std::filesystem::path& path, SlicePriorReading prior = SlicePriorReading::Read);

// The model used when none is named: $MEDMESH_MODEL, else models/default.mmodel.json next to the
// build tree or the installed share/medmesh/models, searched relative to the running executable.
std::filesystem::path default_model_path();

}  // namespace medmesh::cascade
