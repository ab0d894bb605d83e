// Model loading at start: cascade::load_model_file validates format version, checksum and shapes;
// a model is addressed by its name (the file stem when the file names none). "default" is the
// default when present, else the first name in order.
#include "model_registry.hpp"

#include <algorithm>
#include <fstream>

#include "medmesh/error.hpp"

namespace medmesh::server {
namespace {

constexpr std::size_t kMaxCardBytes = 64 * 1024;

std::string read_card(const std::filesystem::path& model_path) {
  std::string stem = model_path.filename().string();
  stem = stem.substr(0, stem.find(".mmodel.json"));
  const auto card = model_path.parent_path() / (stem + ".md");
  std::ifstream in(card, std::ios::binary);
  if (!in) return {};
  std::string text(kMaxCardBytes, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  return text;
}

bool is_model_file(const std::filesystem::path& p) {
  const std::string name = p.filename().string();
  const std::string suffix = ".mmodel.json";
  return name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

ModelRegistry ModelRegistry::load(const std::optional<std::filesystem::path>& dir, std::vector<std::string>& problems) {
  std::vector<std::filesystem::path> files;
  std::string where;
  if (dir) {
    where = dir->string();
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(*dir, ec))
      if (entry.is_regular_file() && is_model_file(entry.path())) files.push_back(entry.path());
    if (ec) throw Error(ErrorKind::Unusable, "cannot read the models folder '" + where + "': " + ec.message());
    std::sort(files.begin(), files.end());
  } else {
    files.push_back(cascade::default_model_path());
    where = files.front().string();
  }
  ModelRegistry registry;
  for (const auto& path : files) {
    try {
      auto loaded = std::make_shared<LoadedModel>();
      loaded->model = cascade::load_model_file(path);
      loaded->path = path;
      std::string stem = path.filename().string();
      loaded->name = loaded->model.name.empty() ? stem.substr(0, stem.find(".mmodel.json")) : loaded->model.name;
      loaded->card = read_card(path);
      if (registry.models_.count(loaded->name)) {
        problems.push_back(path.string() + ": a model named '" + loaded->name + "' is already loaded; skipped");
        continue;
      }
      registry.models_[loaded->name] = std::move(loaded);
    } catch (const std::exception& e) {
      const std::string what = e.what();  // load_model_file names the file itself
      problems.push_back(what.find(path.string()) == std::string::npos ? path.string() + ": " + what : what);
    }
  }
  if (registry.models_.empty())
    throw Error(ErrorKind::Unusable, "no valid model in '" + where + "'" +
                                         (files.empty() ? " (no *.mmodel.json files)" : "") +
                                         "; train one with `medmesh train` or pass --models DIR");
  registry.default_name_ = registry.models_.count("default") ? "default" : registry.models_.begin()->first;
  return registry;
}

const LoadedModel* ModelRegistry::find(const std::string& name) const {
  const auto it = models_.find(name);
  return it == models_.end() ? nullptr : it->second.get();
}

nlohmann::json ModelRegistry::describe() const {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& [name, m] : models_) {
    nlohmann::json j;
    j["name"] = name;
    j["default"] = name == default_name_;
    j["description"] = m->model.description;
    j["checksum"] = m->model.checksum;
    j["stages"] = m->model.stages.size();
    j["settings"] = cascade::settings_to_json(m->model.settings);
    j["mask_start"] = j["settings"]["mask_start"];
    j["slice_prior"] = nullptr;
    if (const auto& prior = m->model.slice_prior) {
      std::vector<Eigen::Index> widths;
      for (const auto& w : prior->network.weights) widths.push_back(w.rows());
      widths.pop_back();  // the output layer
      j["slice_prior"] = {{"band_slices", prior->band_slices}, {"hidden", widths}};
    }
    j["provenance"] = m->model.provenance;
    j["card"] = m->card.empty() ? nlohmann::json(nullptr) : nlohmann::json(m->card);
    list.push_back(std::move(j));
  }
  return list;
}

}  // namespace medmesh::server
