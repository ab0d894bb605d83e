// `medmesh train --data DIR... --out FILE`: offline cascade training (core/medmesh/training/train_cascade.hpp)
// on pair folders written by `medmesh synth`; progress per stage and L-BFGS iteration on stderr.
// `--slice-prior --base MODEL`: trains the learned slice prior (training/train_slice_prior.hpp) on the
// same folders' masks instead and writes MODEL with it.
#include <fstream>
#include <iostream>
#include <optional>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "medmesh/error.hpp"
#include "medmesh/training/train_cascade.hpp"
#include "medmesh/training/train_slice_prior.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace {

struct TrainArgs {
  std::vector<std::string> data;
  std::string out, name = "default", description;
  int stages = 3, hidden = 32, clusters = 4;
  std::uint64_t seed = 1;
  double lambda = 0.02;
  std::size_t max_pairs = 2'500'000;
  std::string frame = "slice-aware";
  std::optional<double> laplacian_floor;
  std::optional<int> laplacian_iterations, vertex_iterations, descriptor_iterations;
  std::vector<double> thresholds;
  bool laplacian_first_stage_only = false;
  bool json = false;
  bool slice_prior = false;
  std::string base;
  medmesh::training::SlicePriorTrainingParams prior;  // --slice-prior's settings (seed: --seed)
};

// Every folder holding a meta.json, the given ones or one level below them (a synth output folder).
std::vector<std::filesystem::path> pair_folders(const std::vector<std::string>& roots) {
  std::vector<std::filesystem::path> out;
  for (const auto& root : roots) {
    if (std::filesystem::exists(std::filesystem::path(root) / "meta.json")) {
      out.emplace_back(root);
      continue;
    }
    if (!std::filesystem::is_directory(root))
      throw medmesh::Error(medmesh::ErrorKind::InvalidArgument, "--data " + root + " is not a folder");
    std::vector<std::filesystem::path> below;
    for (const auto& entry : std::filesystem::directory_iterator(root))
      if (entry.is_directory() && std::filesystem::exists(entry.path() / "meta.json")) below.push_back(entry.path());
    if (below.empty())
      throw medmesh::Error(medmesh::ErrorKind::InvalidArgument, "--data " + root + " holds no synth pair folders");
    std::sort(below.begin(), below.end());
    out.insert(out.end(), below.begin(), below.end());
  }
  return out;
}

medmesh::Progress cli_progress() {
  return medmesh::Progress([](std::string_view stage, double fraction) {
    medmesh::cli::print_progress(stage, fraction);
    return true;
  });
}

void run_slice_prior(const TrainArgs& args, const std::vector<std::filesystem::path>& folders) {
  using namespace medmesh;
  if (args.base.empty()) throw Error(ErrorKind::InvalidArgument, "--slice-prior needs --base MODEL");
  cascade::CascadeModel model = cascade::load_model_file(args.base, cascade::SlicePriorReading::Skip);
  std::vector<training::SlicePriorPair> pairs;
  for (std::size_t i = 0; i < folders.size(); ++i) {
    std::ifstream meta_file(folders[i] / "meta.json");
    const nlohmann::json meta = nlohmann::json::parse(meta_file, nullptr, false);
    if (!meta.is_object() || !meta.contains("k") || !meta["k"].is_number_integer())
      throw Error(ErrorKind::InvalidInput, (folders[i] / "meta.json").string() + " has no integer k");
    pairs.push_back({volume::read_volume_file(folders[i] / "coarse_mask.nii.gz"),
                     volume::read_volume_file(folders[i] / "hr_mask.nii.gz"), meta["k"].get<int>()});
    cli::print_progress("load masks", static_cast<double>(i + 1) / static_cast<double>(folders.size()));
  }
  training::SlicePriorTrainingParams params = args.prior;
  params.network.seed = args.seed;
  regression::MlpTrainingReport report;
  model.slice_prior =
      std::make_shared<volume::SlicePrior>(training::train_slice_prior(pairs, params, &report, cli_progress()));
  std::vector<std::string> data;
  data.reserve(folders.size());
  for (const auto& f : folders) data.push_back(f.filename().string());
  model.provenance["slice_prior"] = {{"data", data},
                                     {"seed", args.seed},
                                     {"hidden", params.network.hidden},
                                     {"band_slices", params.band_slices},
                                     {"epochs_run", report.epochs},
                                     {"best_epoch", report.best_epoch},
                                     {"train_samples", report.train_samples},
                                     {"validation_samples", report.validation_samples},
                                     {"validation_rmse_slices", report.validation_rmse},
                                     {"validation_rmse_without_prior_slices", report.validation_rmse_zero},
                                     {"medmesh_version", MEDMESH_VERSION}};
  if (!args.description.empty()) model.description = args.description;
  cascade::save_model_file(model, args.out);
  const nlohmann::json summary{
      {"out", args.out}, {"checksum", model.checksum}, {"slice_prior", model.provenance["slice_prior"]}};
  (args.json ? std::cout : std::cerr) << summary.dump() << "\n";
}

void run(const TrainArgs& args) {
  using namespace medmesh;
  std::vector<training::TrainingCase> cases;
  const auto folders = pair_folders(args.data);
  if (args.slice_prior) return run_slice_prior(args, folders);
  for (std::size_t i = 0; i < folders.size(); ++i) {
    cases.push_back(training::load_training_case(folders[i]));
    cli::print_progress("load pairs", static_cast<double>(i + 1) / static_cast<double>(folders.size()));
  }
  training::CascadeTrainingParams params;
  params.max_stages = args.stages;
  params.seed = args.seed;
  params.max_pairs = args.max_pairs;
  params.regressor.network.hidden = args.hidden;
  params.regressor.network.lambda = args.lambda;
  params.regressor.clustering.clusters = args.clusters;
  auto& settings = params.settings;
  settings.descriptor.frame =
      args.frame == "tensor" ? cascade::DescriptorFrame::NeighbourhoodTensor : cascade::DescriptorFrame::SliceAware;
  if (!args.thresholds.empty()) settings.descriptor.thresholds = args.thresholds;
  if (args.descriptor_iterations) settings.descriptor.iterations = *args.descriptor_iterations;
  if (args.laplacian_floor) {  // the Laplacian's local falloff (docs/algorithms.md, "Cascade guards"): every vertex
                               // smoothed at least this much
    settings.laplacian.falloff = staircase::StaircaseFalloff::Local;
    settings.laplacian.local_floor = *args.laplacian_floor;
  }
  if (args.laplacian_iterations) settings.laplacian.iterations = *args.laplacian_iterations;
  settings.laplacian_every_stage = !args.laplacian_first_stage_only;
  if (args.vertex_iterations) settings.vertex_update.iterations = *args.vertex_iterations;
  training::CascadeTrainingReport report;
  cascade::CascadeModel model = training::train_cascade(std::move(cases), params, &report, cli_progress());
  model.name = args.name;
  model.description = args.description;
  std::vector<std::string> data;
  data.reserve(folders.size());
  for (const auto& f : folders) data.push_back(f.filename().string());
  model.provenance["data"] = data;
  model.provenance["medmesh_version"] = MEDMESH_VERSION;
  cascade::save_model_file(model, args.out);
  if (args.json) {
    std::cout << nlohmann::json{{"out", args.out},
                                {"checksum", model.checksum},
                                {"stages", model.stages.size()},
                                {"training", model.provenance["training"]}}
                     .dump()
              << "\n";
    return;
  }
  std::cerr << args.out << ": " << model.stages.size() << " stages, validation distance "
            << report.input_validation_distance_mm << " mm →";
  for (const auto& s : report.stages) std::cerr << " " << s.validation_distance_mm << (s.kept ? "" : " (dropped)");
  std::cerr << " mm, " << report.seconds << " s\n";
}

const medmesh::cli::CommandRegistration train_command{
    "train", "Train a cascade model on `medmesh synth` pair folders", [](CLI::App& app) {
      auto args = std::make_shared<TrainArgs>();
      app.add_option("--data", args->data, "pair folder or a folder of pair folders; repeatable")->required();
      app.add_option("--out", args->out, "model file to write (*.mmodel.json)")->required();
      app.add_option("--stages", args->stages, "most cascade stages (kept while validation improves)")
          ->capture_default_str();
      app.add_option("--hidden", args->hidden, "RBF hidden nodes per cluster")->capture_default_str();
      app.add_option("--clusters", args->clusters, "k-means clusters per stage")->capture_default_str();
      app.add_option("--lambda", args->lambda, "L2 regularisation")->capture_default_str();
      app.add_option("--seed", args->seed, "seed: same data and seed, same model")->capture_default_str();
      app.add_option("--max-pairs", args->max_pairs, "facet pairs per stage (evenly subsampled beyond)")
          ->capture_default_str();
      app.add_option("--frame", args->frame, "uFND frame: slice-aware | tensor")
          ->check(CLI::IsMember({"slice-aware", "tensor"}))
          ->capture_default_str();
      app.add_option("--thresholds", args->thresholds, "uFND thresholds T_j (default 0.2 … 0.9)")->delimiter(',');
      app.add_option("--descriptor-iterations", args->descriptor_iterations, "unilateral iterations per T_j")
          ->check(CLI::Range(1, 100));
      app.add_option("--laplacian-floor", args->laplacian_floor,
                     "staircase Laplacian local falloff with this floor b (default: the paper's global falloff)")
          ->check(CLI::Range(0.0, 1.0));
      app.add_option("--laplacian-iterations", args->laplacian_iterations)->check(CLI::Range(0, 100));
      app.add_flag("--laplacian-first-stage-only", args->laplacian_first_stage_only,
                   "run the staircase Laplacian in stage 1 only (the paper runs it in every stage)");
      app.add_option("--vertex-iterations", args->vertex_iterations, "vertex update iterations (the paper: 10)")
          ->check(CLI::Range(1, 200));
      app.add_option("--name", args->name, "model name")->capture_default_str();
      app.add_option("--description", args->description, "model description");
      app.add_flag("--json", args->json, "print one JSON object on stdout");
      app.add_flag("--slice-prior", args->slice_prior,
                   "train the learned slice prior on the folders' masks and add it to --base's model");
      app.add_option("--base", args->base, "--slice-prior: the model file the prior is added to");
      app.add_option("--prior-hidden", args->prior.network.hidden, "--slice-prior: hidden layer widths")
          ->delimiter(',')
          ->check(CLI::Range(1, 256));
      app.add_option("--prior-epochs", args->prior.network.epochs, "--slice-prior: most training epochs")
          ->check(CLI::Range(1, 1000))
          ->capture_default_str();
      app.add_option("--band", args->prior.band_slices, "--slice-prior: band, in slice spacings, the prior corrects")
          ->check(CLI::Range(0.05, 4.0))
          ->capture_default_str();
      return [args] { run(*args); };
    }};

}  // namespace
