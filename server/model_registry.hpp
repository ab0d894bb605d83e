#pragma once
// The models the service runs: loaded and validated once at start, immutable afterwards and
// shared read-only by every worker (docs/architecture.md, "Concurrency").
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "medmesh/cascade/cascade_model.hpp"

namespace medmesh::server {

struct LoadedModel {
  std::string name;
  std::filesystem::path path;
  cascade::CascadeModel model;
  std::string card;  // <stem>.md next to the model file, when present (capped at 64 KiB)
};

class ModelRegistry {
 public:
  // Every *.mmodel.json in `dir`, or the single default model file when dir is unset. Files that
  // fail to load are reported in `problems` and skipped; throws Error(Unusable) when none loads.
  static ModelRegistry load(const std::optional<std::filesystem::path>& dir, std::vector<std::string>& problems);

  const LoadedModel* find(const std::string& name) const;
  const LoadedModel& default_model() const { return *models_.at(default_name_); }
  const std::string& default_name() const { return default_name_; }
  std::size_t size() const { return models_.size(); }
  nlohmann::json describe() const;  // GET /v1/models

 private:
  std::map<std::string, std::shared_ptr<const LoadedModel>> models_;
  std::string default_name_;
};

}  // namespace medmesh::server
