// Offline cascade training end to end on small phantom pairs with known references: training lowers the
// held-out distance, the trained model improves an unseen phantom, and training is reproducible.
#include <gtest/gtest.h>

#include "medmesh/cascade/optimize.hpp"
#include "medmesh/metrics/evaluate.hpp"
#include "medmesh/metrics/flipped_faces.hpp"
#include "medmesh/synth/phantoms.hpp"
#include "medmesh/synth/synth_pair.hpp"
#include "medmesh/training/train_cascade.hpp"

namespace medmesh::training {
namespace {

TrainingCase phantom_case(synth::PhantomKind kind, std::uint64_t seed, int k) {
  synth::PairParams p;
  p.k = k;
  p.hr_spacing = 1.0;  // small grids keep the test fast
  p.ref_spacing = 0.5;
  const auto phantom = synth::make_phantom(kind, seed);
  synth::SynthPair pair = synth::make_phantom_pair(*phantom, p);
  return {std::string(synth::to_string(kind)) + std::to_string(seed), std::move(pair.coarse),
          std::move(pair.reference)};
}

std::vector<TrainingCase> training_cases() {
  std::vector<TrainingCase> cases;
  std::uint64_t seed = 11;
  for (const auto kind : {synth::PhantomKind::Blob, synth::PhantomKind::Torus, synth::PhantomKind::Blob,
                          synth::PhantomKind::Bone, synth::PhantomKind::Vessels})
    cases.push_back(phantom_case(kind, seed++, 3));
  return cases;
}

CascadeTrainingParams small_params() {
  CascadeTrainingParams p;
  p.max_stages = 2;
  p.regressor.network.hidden = 12;
  p.regressor.network.max_iterations = 60;
  p.seed = 5;
  return p;
}

TEST(CascadeTraining, LowersHeldOutDistanceAndImprovesAnUnseenPhantom) {
  CascadeTrainingReport report;
  const cascade::CascadeModel model = train_cascade(training_cases(), small_params(), &report);
  ASSERT_GE(model.stages.size(), 1u);
  ASSERT_EQ(report.validation_cases.size(), 1u);
  EXPECT_LT(report.stages.front().validation_distance_mm, 0.99 * report.input_validation_distance_mm);
  EXPECT_LT(report.stages.front().validation_normal_deg, report.input_validation_normal_deg);
  EXPECT_TRUE(model.provenance.contains("training"));

  const TrainingCase unseen = phantom_case(synth::PhantomKind::Blob, 99, 4);
  Mesh result = unseen.coarse;
  const cascade::OptimizeReport run = cascade::optimize_mesh(result, model);
  metrics::EvalParams eval;
  eval.self_intersections = false;
  const auto before = metrics::evaluate(unseen.coarse, unseen.reference, eval);
  const auto after = metrics::evaluate(result, unseen.reference, eval);
  EXPECT_LT(after.distance.symmetric.mean, 0.9 * before.distance.symmetric.mean);
  EXPECT_LT(after.normals.mean_deg, 0.7 * before.normals.mean_deg);
  EXPECT_NEAR(after.volume.ratio, 1.0, 0.02);
  EXPECT_EQ(metrics::count_flipped_faces(result, unseen.coarse), 0u);
  EXPECT_EQ(run.stages.size(), model.stages.size());
  EXPECT_FALSE(run.slice_direction_estimated);  // the MC mesh carries its volume's axis
}

TEST(CascadeTraining, SameSeedSameModel) {
  std::vector<TrainingCase> cases;
  for (std::uint64_t seed : {21, 22, 23}) cases.push_back(phantom_case(synth::PhantomKind::Blob, seed, 3));
  CascadeTrainingParams p = small_params();
  p.max_stages = 1;
  p.regressor.network.max_iterations = 20;
  cascade::CascadeModel a = train_cascade(cases, p), b = train_cascade(cases, p);
  a.provenance.erase("training");  // holds timings
  b.provenance.erase("training");
  EXPECT_EQ(cascade::serialize_model(a), cascade::serialize_model(b));
}

TEST(CascadeTraining, NeedsTwoCases) {
  std::vector<TrainingCase> one;
  one.push_back(phantom_case(synth::PhantomKind::Sphere, 1, 3));
  EXPECT_THROW(train_cascade(std::move(one), small_params()), Error);
}

}  // namespace
}  // namespace medmesh::training
