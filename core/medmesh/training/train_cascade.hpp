#pragma once
// Offline cascade training (the paper's §4.2.2–4.3; training pairs in docs/algorithms.md, "Training pairs"):
// per stage, the staircase Laplacian, uFND and reference pairs are recomputed on the output of the stages
// before; stages are added while they lower the held-out validation distance by ≥ 1 % (at most 3).
#include <filesystem>
#include <string>
#include <vector>

#include "medmesh/cascade/cascade_model.hpp"
#include "medmesh/progress.hpp"
#include "medmesh/training/training_pairs.hpp"

namespace medmesh::training {

struct TrainingCase {
  std::string name;
  Mesh coarse;     // the MC mesh, slice_direction set when known
  Mesh reference;  // the high-resolution surface, same world frame
};

// A pair folder as `medmesh synth` writes it: coarse.ply, reference.ply, meta.json (slice_direction, name).
TrainingCase load_training_case(const std::filesystem::path& dir);

struct CascadeTrainingParams {
  cascade::CascadeSettings settings;
  regression::RegressorTrainingParams regressor;
  PairParams pairs;
  int max_stages = 3;
  double min_relative_gain = 0.01;        // a stage must cut the validation distance by this share
  double validation_case_fraction = 0.2;  // whole cases held out (split by structure, not by facet)
  std::size_t max_pairs = 2'500'000;      // per stage; more are subsampled evenly across cases
  std::uint64_t seed = 1;
};

struct StageTrainingReport {
  std::size_t pairs = 0;
  std::size_t rejected = 0;
  regression::RegressorTrainingReport regressor;
  double validation_distance_mm = 0.0;  // mean vertex → reference distance after the stage
  double validation_normal_deg = 0.0;   // mean facet normal angle to the reference after the stage
  double seconds = 0.0;
  bool kept = false;
};

struct CascadeTrainingReport {
  std::vector<std::string> train_cases;
  std::vector<std::string> validation_cases;
  double input_validation_distance_mm = 0.0;
  double input_validation_normal_deg = 0.0;
  std::vector<StageTrainingReport> stages;  // every stage trained, kept or not
  double seconds = 0.0;
};

// Throws InvalidArgument with fewer than two cases. The model's provenance records the report.
cascade::CascadeModel train_cascade(std::vector<TrainingCase> cases, const CascadeTrainingParams& params,
                                    CascadeTrainingReport* report = nullptr, const Progress& progress = {});

// Mean angle (degrees) between the mesh's facet normals and their paired reference normals.
double mean_normal_error_deg(const Mesh& mesh, const ReferenceSurface& reference, const PairParams& params = {});

}  // namespace medmesh::training
