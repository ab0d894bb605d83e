// The optimisation use case on masks with known geometry: which surfaces a label choice yields,
// per-vertex labels only where surfaces were split (and only for Draco), decimation shared by the
// surfaces, frame conversion, limits, and the errors a caller must map (Unusable, InvalidArgument,
// TooLarge).
#include <gtest/gtest.h>

#include "medmesh/cascade/cascade_model.hpp"
#include "medmesh/error.hpp"
#include "medmesh/metrics/evaluate.hpp"
#include "medmesh/pipeline/optimize_input.hpp"
#include "medmesh/volume/marching_cubes.hpp"
#include "test_support.hpp"

namespace medmesh::test {
namespace {

const Vec3 kCentre1(7, 12, 12), kCentre2(17, 12, 12);
constexpr double kRadius = 4.5;

// Two balls (labels 1 and 2) in a 24 × 24 × 12 label map with 1 × 1 × 2 mm voxels, RAS.
volume::LabelLayers two_balls(bool per_segment = false) {
  MaskVolume v;
  v.dims = {24, 24, 12};
  v.voxel_to_world.diagonal() << 1, 1, 2, 1;
  v.frame = WorldFrame::RAS;
  v.labels.assign(v.num_voxels(), 0);
  for (std::int64_t k = 0; k < v.dims[2]; ++k)
    for (std::int64_t j = 0; j < v.dims[1]; ++j)
      for (std::int64_t i = 0; i < v.dims[0]; ++i) {
        const Vec3 p(double(i), double(j), 2.0 * double(k));
        if ((p - kCentre1).norm() <= kRadius) v.labels[v.index(i, j, k)] = 1;
        if ((p - kCentre2).norm() <= kRadius) v.labels[v.index(i, j, k)] = 2;
      }
  volume::LabelLayers layers;
  layers.layers.push_back(std::move(v));
  layers.per_segment = per_segment;
  return layers;
}

const cascade::CascadeModel& model() {
  static const cascade::CascadeModel m = cascade::load_model_file(cascade::default_model_path());
  return m;
}

pipeline::OptimizeJob job() {
  pipeline::OptimizeJob j;
  j.model = &model();
  return j;
}

double max_distance_to(const Mesh& mesh, const Vec3& centre, const std::vector<std::int32_t>& labels,
                       std::int32_t only) {
  double worst = 0;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    if (labels.empty() || labels[static_cast<std::size_t>(v)] == only)
      worst = std::max(worst, std::abs((mesh.vertices.row(v).transpose() - centre).norm() - kRadius));
  return worst;
}

TEST(PipelineOptimizeInput, ALabelMapIsOneSurfaceByDefault) {
  const auto out = pipeline::optimize_input(two_balls(), job(), {});
  EXPECT_FALSE(out.summary.labels_chosen);
  EXPECT_TRUE(out.vertex_labels.empty());
  ASSERT_EQ(out.summary.surfaces.size(), 1u);
  EXPECT_EQ(out.summary.surfaces.front().label, 0);
  EXPECT_EQ(out.summary.pipeline, cascade::MaskPipeline::SliceAware);
  EXPECT_EQ(out.summary.frame, WorldFrame::RAS);
  EXPECT_EQ(out.summary.faces, out.mesh.num_faces());
  const double ball = 4.0 / 3.0 * M_PI * kRadius * kRadius * kRadius;
  EXPECT_NEAR(signed_volume(out.mesh), 2 * ball, 0.15 * 2 * ball);
  EXPECT_TRUE(pipeline::write_options(out, io::MeshFormat::Draco).vertex_labels.empty());
}

TEST(PipelineOptimizeInput, AllLabelsSplitsTheSurfacesAndLabelsTheirVerticesForDracoOnly) {
  pipeline::OptimizeJob j = job();
  j.labels.all_labels = true;
  const auto out = pipeline::optimize_input(two_balls(), j, {});
  ASSERT_EQ(out.summary.surfaces.size(), 2u);
  EXPECT_TRUE(out.summary.labels_chosen);
  EXPECT_EQ(out.summary.surfaces[0].label, 1);
  EXPECT_EQ(out.summary.surfaces[1].label, 2);
  ASSERT_EQ(out.vertex_labels.size(), out.mesh.num_vertices());
  // Each label's vertices lie on its own ball (within about a voxel).
  EXPECT_LT(max_distance_to(out.mesh, kCentre1, out.vertex_labels, 1), 1.2);
  EXPECT_LT(max_distance_to(out.mesh, kCentre2, out.vertex_labels, 2), 1.2);
  EXPECT_NEAR(out.summary.volume_before,
              out.summary.surfaces[0].report.volume_before + out.summary.surfaces[1].report.volume_before, 1e-9);
  EXPECT_EQ(pipeline::write_options(out, io::MeshFormat::Draco).vertex_labels, out.vertex_labels);
  EXPECT_TRUE(pipeline::write_options(out, io::MeshFormat::Ply).vertex_labels.empty());
  const std::string comment = pipeline::write_options(out, io::MeshFormat::Ply).comment;
  EXPECT_NE(comment.find(model().checksum), std::string::npos) << comment;
  EXPECT_NE(comment.find("frame RAS"), std::string::npos) << comment;

  // A segmentation splits by default.
  const auto seg = pipeline::optimize_input(two_balls(true), job(), {});
  EXPECT_EQ(seg.summary.surfaces.size(), 2u);
  EXPECT_EQ(seg.vertex_labels.size(), seg.mesh.num_vertices());
}

TEST(PipelineOptimizeInput, OneLabelIsItsSurfaceOnly) {
  pipeline::OptimizeJob j = job();
  j.labels.label = 2;
  const auto out = pipeline::optimize_input(two_balls(), j, {});
  ASSERT_EQ(out.summary.surfaces.size(), 1u);
  EXPECT_EQ(out.summary.surfaces.front().label, 2);
  EXPECT_TRUE(out.summary.labels_chosen);
  EXPECT_TRUE(out.vertex_labels.empty());
  EXPECT_LT(max_distance_to(out.mesh, kCentre2, {}, 0), 1.2);

  j.labels.label = 7;
  try {
    pipeline::optimize_input(two_balls(), j, {});
    FAIL() << "label 7 is absent";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Unusable);
    EXPECT_NE(std::string(e.what()).find("present labels: 1,2"), std::string::npos) << e.what();
  }
}

TEST(PipelineOptimizeInput, DecimationIsSharedByTheSurfacesAndFramesConvert) {
  pipeline::OptimizeJob j = job();
  j.labels.all_labels = true;
  const auto full = pipeline::optimize_input(two_balls(), j, {});
  j.decimate = pipeline::DecimateTarget{.faces = full.summary.faces / 2, .fraction = std::nullopt, .max_error_mm = 0.5};
  j.frame = WorldFrame::LPS;
  const auto out = pipeline::optimize_input(two_balls(), j, {});
  ASSERT_TRUE(out.summary.decimation);
  EXPECT_EQ(out.summary.decimation->faces_before, full.summary.faces);
  EXPECT_EQ(out.summary.decimation->faces_after, out.summary.faces);
  EXPECT_LE(out.summary.faces, full.summary.faces / 2 + 8);
  EXPECT_EQ(out.summary.frame, WorldFrame::LPS);
  EXPECT_NEAR(signed_volume(out.mesh), out.summary.volume_after, 1e-6 * std::abs(out.summary.volume_after));
  // LPS negates x and y: label 1's ball is now around (-7, -12, 12).
  EXPECT_LT(max_distance_to(out.mesh, Vec3(-kCentre1.x(), -kCentre1.y(), kCentre1.z()), out.vertex_labels, 1), 1.5);
  bool has_decimate = false;
  for (const auto& [stage, s] : out.summary.stage_seconds) has_decimate |= stage == "decimate";
  EXPECT_TRUE(has_decimate);
}

TEST(PipelineOptimizeInput, BadInputsAreTypedErrors) {
  volume::LabelLayers empty = two_balls();
  std::fill(empty.layers.front().labels.begin(), empty.layers.front().labels.end(), 0);
  EXPECT_EQ(test::thrown_kind([&] { pipeline::optimize_input(empty, job(), {}); }), ErrorKind::Unusable);
  InputLimits tight;
  tight.max_voxels = 1000;
  EXPECT_EQ(test::thrown_kind([&] { pipeline::optimize_input(two_balls(), job(), tight); }), ErrorKind::TooLarge);
  tight = {};
  tight.max_faces = 100;
  EXPECT_EQ(test::thrown_kind([&] { pipeline::optimize_input(two_balls(), job(), tight); }), ErrorKind::TooLarge);
  pipeline::OptimizeJob labelled = job();
  labelled.labels.label = 1;
  EXPECT_EQ(test::thrown_kind([&] { pipeline::optimize_input(icosphere(5, 2), labelled, {}); }),
            ErrorKind::InvalidArgument);
  pipeline::OptimizeJob framed = job();
  framed.frame = WorldFrame::RAS;
  EXPECT_EQ(test::thrown_kind([&] { pipeline::optimize_input(icosphere(5, 2), framed, {}); }),
            ErrorKind::InvalidArgument);
  EXPECT_EQ(test::thrown_kind([&] { pipeline::optimize_input(Mesh{}, job(), {}); }), ErrorKind::Unusable);
}

// A Marching Cubes mesh of a mask is a mask upload in disguise: its grid comes back, it takes the
// slice-aware path, and the result is the mask's own within a small fraction of a voxel. A mesh that
// is not MC of a mask keeps the paper's cascade.
TEST(PipelineOptimizeInput, MarchingCubesMeshesTakeTheMasksPath) {
  const volume::LabelLayers mask = two_balls();
  const auto from_mask = pipeline::optimize_input(mask, job(), {});
  const auto from_mesh = pipeline::optimize_input(volume::marching_cubes(mask.layers.front()), job(), {});
  ASSERT_TRUE(from_mesh.summary.mesh_grid);
  EXPECT_TRUE(from_mesh.summary.mesh_grid->recovered) << from_mesh.summary.mesh_grid->reason;
  EXPECT_EQ(from_mesh.summary.pipeline, cascade::MaskPipeline::SliceAware);
  EXPECT_NEAR(from_mesh.summary.mesh_grid->spacing.maxCoeff(), 2.0, 1e-6);
  EXPECT_NEAR(signed_volume(from_mesh.mesh), signed_volume(from_mask.mesh), 1e-3 * signed_volume(from_mask.mesh));
  const metrics::EvalReport apart = metrics::evaluate(from_mesh.mesh, from_mask.mesh);
  EXPECT_LT(apart.distance.symmetric.mean, 0.01);  // mm, on 1 mm pixels

  pipeline::OptimizeJob cascade_job = job();
  cascade_job.params.mask_pipeline = cascade::MaskPipeline::Cascade;
  const auto forced = pipeline::optimize_input(volume::marching_cubes(mask.layers.front()), cascade_job, {});
  EXPECT_FALSE(forced.summary.mesh_grid);
  EXPECT_EQ(forced.summary.pipeline, cascade::MaskPipeline::Cascade);

  const auto sphere = pipeline::optimize_input(icosphere(6.0, 3), job(), {});
  ASSERT_TRUE(sphere.summary.mesh_grid);
  EXPECT_FALSE(sphere.summary.mesh_grid->recovered);
  EXPECT_EQ(sphere.summary.pipeline, cascade::MaskPipeline::Cascade);
}

}  // namespace
}  // namespace medmesh::test
