#include "medmesh/training/train_cascade.hpp"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <numeric>
#include <random>

#include "medmesh/cascade/optimize.hpp"
#include "medmesh/error.hpp"
#include "medmesh/filters/filter_progress.hpp"
#include "medmesh/filters/flip_guard.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"

namespace medmesh::training {
namespace {

using Clock = std::chrono::steady_clock;

// One case through the cascade: its detection (once, on the input) and its current mesh.
struct CaseState {
  std::string name;
  Mesh mesh;
  MeshTopology topo;
  staircase::StaircaseDetection detection;
  ReferenceSurface reference;
  Positions input_normals;                        // the orientation guard of every stage
  staircase::StaircaseLaplacianParams laplacian;  // the model's, on this case's slice direction
};

double angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / 3.14159265358979323846;
}

nlohmann::json to_json(const CascadeTrainingReport& r) {
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& s : r.stages)
    stages.push_back({{"pairs", s.pairs},
                      {"rejected_pairs", s.rejected},
                      {"validation_distance_mm", s.validation_distance_mm},
                      {"validation_normal_deg", s.validation_normal_deg},
                      {"network_validation_angle_deg", s.regressor.validation_angle_deg},
                      {"cluster_sizes", s.regressor.cluster_sizes},
                      {"seconds", s.seconds},
                      {"kept", s.kept}});
  return {{"train_cases", r.train_cases},
          {"validation_cases", r.validation_cases},
          {"input_validation_distance_mm", r.input_validation_distance_mm},
          {"input_validation_normal_deg", r.input_validation_normal_deg},
          {"stages", stages},
          {"seconds", r.seconds}};
}

}  // namespace

TrainingCase load_training_case(const std::filesystem::path& dir) {
  std::ifstream meta_file(dir / "meta.json");
  if (!meta_file) throw Error(ErrorKind::InvalidArgument, dir.string() + ": no meta.json (not a medmesh synth pair)");
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(meta_file);
  } catch (const nlohmann::json::exception& e) {
    throw Error(ErrorKind::InvalidInput, (dir / "meta.json").string() + ": " + e.what());
  }
  TrainingCase c;
  c.name = meta.value("name", dir.filename().string());
  c.coarse = io::read_mesh_file(dir / meta["files"].value("coarse", "coarse.ply"));
  c.reference = io::read_mesh_file(dir / meta["files"].value("reference", "reference.ply"));
  topology::clean_mesh(c.coarse);
  topology::clean_mesh(c.reference);
  if (meta.contains("slice_direction") && meta["slice_direction"].is_array()) {
    const auto d = meta["slice_direction"].get<std::vector<double>>();
    if (d.size() == 3) c.coarse.slice_direction = Vec3(d[0], d[1], d[2]).normalized();
  }
  return c;
}

double mean_normal_error_deg(const Mesh& mesh, const ReferenceSurface& reference, const PairParams& params) {
  const FacetPairs pairs = match_reference_normals(mesh, reference, params);
  const Positions normals = face_normals(mesh);
  double sum = 0.0;
  for (std::size_t i = 0; i < pairs.faces.size(); ++i)
    sum += angle_deg(normals.row(pairs.faces[i]), pairs.normals.row(static_cast<Eigen::Index>(i)));
  return pairs.faces.empty() ? 0.0 : sum / static_cast<double>(pairs.faces.size());
}

cascade::CascadeModel train_cascade(std::vector<TrainingCase> cases, const CascadeTrainingParams& params,
                                    CascadeTrainingReport* report_out, const Progress& progress) {
  const auto start = Clock::now();
  if (cases.size() < 2) throw Error(ErrorKind::InvalidArgument, "training needs at least two cases (one held out)");
  if (params.max_stages < 1) throw Error(ErrorKind::InvalidArgument, "max_stages must be at least 1");
  const cascade::CascadeSettings& settings = params.settings;

  // Split by case: a structure is either trained on or held out, never both.
  std::vector<std::size_t> order(cases.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(params.seed);
  std::shuffle(order.begin(), order.end(), rng);
  const auto held_out = std::clamp<std::size_t>(
      static_cast<std::size_t>(std::lround(params.validation_case_fraction * static_cast<double>(cases.size()))), 1,
      cases.size() - 1);

  CascadeTrainingReport report;
  std::vector<CaseState> train, validation;
  for (std::size_t i = 0; i < order.size(); ++i) {
    TrainingCase& c = cases[order[i]];
    if (c.coarse.empty() || c.reference.empty())
      throw Error(ErrorKind::Unusable, "training case " + c.name + " has an empty mesh");
    MeshTopology topo = MeshTopology::build(c.coarse);
    auto detection = staircase::detect_staircases(c.coarse, topo, staircase::staircase_flags_only(settings.detection));
    Positions input_normals = face_normals(c.coarse);
    staircase::StaircaseLaplacianParams laplacian = settings.laplacian;
    laplacian.slice_direction = detection.slice_direction;
    CaseState state{c.name,
                    std::move(c.coarse),
                    std::move(topo),
                    std::move(detection),
                    ReferenceSurface(std::move(c.reference)),
                    std::move(input_normals),
                    laplacian};
    (i < held_out ? validation : train).push_back(std::move(state));
    (i < held_out ? report.validation_cases : report.train_cases).push_back(cases[order[i]].name);
    progress.report("prepare cases", static_cast<double>(i + 1) / static_cast<double>(order.size()));
  }

  const auto validation_scores = [&](double& distance, double& normal_deg) {
    distance = 0.0;
    normal_deg = 0.0;
    for (const auto& v : validation) {
      distance += mean_vertex_distance(v.mesh, v.reference);
      normal_deg += mean_normal_error_deg(v.mesh, v.reference, params.pairs);
    }
    distance /= static_cast<double>(validation.size());
    normal_deg /= static_cast<double>(validation.size());
  };
  validation_scores(report.input_validation_distance_mm, report.input_validation_normal_deg);

  cascade::CascadeModel model;
  model.settings = settings;
  double best_distance = report.input_validation_distance_mm;
  const int dims = settings.descriptor.dims();
  for (int s = 0; s < params.max_stages; ++s) {
    const auto stage_start = Clock::now();
    const double from = static_cast<double>(s) / params.max_stages, span = 1.0 / params.max_stages;
    StageTrainingReport stage;
    // Descriptors and correspondences on this stage's input (after its staircase Laplacian).
    std::vector<regression::Samples> features, targets;
    std::vector<Positions> train_before;
    for (auto& c : train) {
      train_before.push_back(c.mesh.vertices);
      if (s == 0 || settings.laplacian_every_stage)
        staircase::staircase_laplacian(c.mesh, c.topo, c.laplacian, c.detection.staircase);
      const cascade::UfndDescriptors d = cascade::ufnd_descriptors(c.mesh, c.topo, face_normals(c.mesh),
                                                                   settings.descriptor, c.detection.slice_direction);
      const FacetPairs pairs = match_reference_normals(c.mesh, c.reference, params.pairs);
      stage.rejected += pairs.rejected;
      regression::Samples x(static_cast<Eigen::Index>(pairs.faces.size()), dims);
      cascade::Frames frames(x.rows(), 9);
      for (std::size_t i = 0; i < pairs.faces.size(); ++i) {
        x.row(static_cast<Eigen::Index>(i)) = d.features.row(pairs.faces[i]);
        frames.row(static_cast<Eigen::Index>(i)) = d.frames.row(pairs.faces[i]);
      }
      features.push_back(std::move(x));
      targets.push_back(cascade::to_frame(frames, pairs.normals));
    }
    std::size_t total = 0;
    for (const auto& x : features) total += static_cast<std::size_t>(x.rows());
    // Even stride subsample when over budget, so every case keeps its share.
    const std::size_t stride = std::max<std::size_t>(1, (total + params.max_pairs - 1) / params.max_pairs);
    regression::Samples all_x((total + stride - 1) / stride + features.size(), dims), all_y(all_x.rows(), 3);
    Eigen::Index n = 0;
    for (std::size_t c = 0; c < features.size(); ++c)
      for (Eigen::Index i = 0; i < features[c].rows(); i += static_cast<Eigen::Index>(stride), ++n) {
        all_x.row(n) = features[c].row(i);
        all_y.row(n) = targets[c].row(i);
      }
    all_x.conservativeResize(n, dims);
    all_y.conservativeResize(n, 3);
    features.clear();
    targets.clear();
    stage.pairs = static_cast<std::size_t>(n);
    progress.report("stage " + std::to_string(s + 1) + ": pairs", from + 0.1 * span);

    auto regressor_params = params.regressor;
    regressor_params.clustering.seed = params.seed + 101 * static_cast<std::uint64_t>(s);
    regressor_params.network.seed = params.seed + 211 * static_cast<std::uint64_t>(s);
    regression::NormalRegressor regressor =
        regression::train_normal_regressor(all_x, all_y, regressor_params, &stage.regressor,
                                           filters::sub_progress(progress, from + 0.1 * span, from + 0.8 * span));

    // Apply the stage to the held-out cases and score it.
    std::vector<Mesh> before;
    for (auto& v : validation) {
      before.push_back(v.mesh);
      if (s == 0 || settings.laplacian_every_stage)
        staircase::staircase_laplacian(v.mesh, v.topo, v.laplacian, v.detection.staircase);
      cascade::update_to_regressed_normals(v.mesh, v.topo, regressor, settings, v.detection.slice_direction,
                                           v.input_normals);
      filters::revert_flipped_faces(before.back().vertices, v.mesh.faces, v.input_normals, v.mesh.vertices);
    }
    validation_scores(stage.validation_distance_mm, stage.validation_normal_deg);
    stage.kept = stage.validation_distance_mm < best_distance * (1.0 - params.min_relative_gain);
    stage.seconds = std::chrono::duration<double>(Clock::now() - stage_start).count();
    report.stages.push_back(stage);
    progress.report("stage " + std::to_string(s + 1) + ": validated", from + 0.9 * span);
    if (!stage.kept) {
      for (std::size_t i = 0; i < validation.size(); ++i) validation[i].mesh = std::move(before[i]);
      break;
    }
    best_distance = stage.validation_distance_mm;
    // The next stage trains on this stage's output.
    for (std::size_t i = 0; i < train.size(); ++i) {
      auto& c = train[i];
      cascade::update_to_regressed_normals(c.mesh, c.topo, regressor, settings, c.detection.slice_direction,
                                           c.input_normals);
      filters::revert_flipped_faces(train_before[i], c.mesh.faces, c.input_normals, c.mesh.vertices);
    }
    model.stages.push_back(std::move(regressor));
  }
  report.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  model.provenance["training"] = to_json(report);
  model.provenance["seed"] = params.seed;
  model.provenance["hidden"] = params.regressor.network.hidden;
  model.provenance["lambda"] = params.regressor.network.lambda;
  model.provenance["clusters"] = params.regressor.clustering.clusters;
  if (report_out) *report_out = std::move(report);
  progress.report("done", 1.0);
  return model;
}

}  // namespace medmesh::training
