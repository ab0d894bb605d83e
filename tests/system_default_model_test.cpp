// The shipped default model (models/default.mmodel.json): it loads, and on the bundled example (a
// blob phantom at 2.5 mm slices, never trained on) both mask pipelines, the paper's cascade and
// the default slice-aware reconstruction, beat the MC input on distance and normals.
#include <filesystem>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "medmesh/cascade/optimize.hpp"
#include "medmesh/io/mesh_io.hpp"
#include "medmesh/metrics/evaluate.hpp"
#include "medmesh/metrics/flipped_faces.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "medmesh/volume/volume_io.hpp"

namespace medmesh {
namespace {

const std::filesystem::path kExamples = std::filesystem::path(MEDMESH_TEST_FIXTURES_DIR) / ".." / ".." / "examples";

TEST(DefaultModel, LoadsWithItsProvenance) {
  const auto model = cascade::load_model_file(cascade::default_model_path());
  EXPECT_GE(model.stages.size(), 1u);
  EXPECT_EQ(model.checksum.rfind("sha256:", 0), 0u);
  EXPECT_TRUE(model.provenance.contains("training"));
  EXPECT_TRUE(model.provenance.contains("data"));
}

// Every setting and weight written back as it was read: the reader and the writer agree field by
// field on the shipped file.
TEST(DefaultModel, WritesBackToItsOwnFileBytes) {
  std::ifstream in(cascade::default_model_path(), std::ios::binary);
  const std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  cascade::CascadeModel model = cascade::parse_model(file);
  EXPECT_EQ(cascade::serialize_model(model), file);
}

TEST(DefaultModel, ImprovesTheBundledExample) {
  const auto model = cascade::load_model_file(cascade::default_model_path());
  const MaskVolume mask = volume::read_volume_file(kExamples / "blob_coarse_mask.nii.gz");
  const Mesh reference = io::read_mesh_file(kExamples / "blob_reference.drc");
  const Mesh input = volume::marching_cubes(mask);
  cascade::OptimizeReport report;
  cascade::OptimizeParams params;
  params.mask_pipeline = cascade::MaskPipeline::Cascade;
  const Mesh result = cascade::optimize_mask(mask, {}, model, params, &report);
  EXPECT_EQ(report.pipeline, cascade::MaskPipeline::Cascade);
  metrics::EvalParams eval;
  eval.self_intersections = false;
  const auto before = metrics::evaluate(input, reference, eval);
  const auto after = metrics::evaluate(result, reference, eval);
  EXPECT_LT(after.distance.symmetric.mean, 0.9 * before.distance.symmetric.mean);
  EXPECT_LT(after.normals.mean_deg, 0.6 * before.normals.mean_deg);
  EXPECT_NEAR(after.volume.ratio, 1.0, 0.02);
  EXPECT_EQ(metrics::count_flipped_faces(result, input), 0u);
  EXPECT_FALSE(report.slice_direction_estimated);  // from the NIfTI affine
  EXPECT_NEAR(report.slice_direction.z(), 1.0, 1e-9);
}

TEST(DefaultPipeline, SliceAwareImprovesTheBundledExample) {
  const auto model = cascade::load_model_file(cascade::default_model_path());
  const MaskVolume mask = volume::read_volume_file(kExamples / "blob_coarse_mask.nii.gz");
  const Mesh reference = io::read_mesh_file(kExamples / "blob_reference.drc");
  cascade::OptimizeReport report;
  const Mesh result = cascade::optimize_mask(mask, {}, model, {}, &report);
  EXPECT_EQ(report.pipeline, cascade::MaskPipeline::SliceAware);
  metrics::EvalParams eval;
  eval.self_intersections = false;
  const auto before = metrics::evaluate(volume::marching_cubes(mask), reference, eval);
  const auto after = metrics::evaluate(result, reference, eval);
  // Measured: 0.074 mm against 0.230 for MC, 4.2 against 34.5 degrees.
  EXPECT_LT(after.distance.symmetric.mean, 0.5 * before.distance.symmetric.mean);
  EXPECT_LT(after.normals.mean_deg, 0.25 * before.normals.mean_deg);
  EXPECT_NEAR(after.volume.ratio, 1.0, 0.02);
  EXPECT_LE(after.distance.symmetric.max, before.distance.symmetric.max);  // Hausdorff no worse than MC's
  EXPECT_NEAR(report.slice_direction.z(), 1.0, 1e-9);
  const MeshTopology topo = MeshTopology::build(result);
  EXPECT_EQ(std::count(topo.boundary_vertex.begin(), topo.boundary_vertex.end(), 1), 0);

  // The shipped model's learned slice prior ran, and the same path without it lands farther away.
  EXPECT_TRUE(report.slice_prior);
  cascade::CascadeModel without_prior = model;
  without_prior.slice_prior.reset();
  cascade::OptimizeReport plain_report;
  const auto plain =
      metrics::evaluate(cascade::optimize_mask(mask, {}, without_prior, {}, &plain_report), reference, eval);
  EXPECT_FALSE(plain_report.slice_prior);
  // Measured: 0.074 mm and 4.2 degrees with it, 0.093 mm and 5.9 degrees without.
  EXPECT_LT(after.distance.symmetric.mean, 0.9 * plain.distance.symmetric.mean);
  EXPECT_LT(after.normals.mean_deg, 0.9 * plain.normals.mean_deg);
}

}  // namespace
}  // namespace medmesh
