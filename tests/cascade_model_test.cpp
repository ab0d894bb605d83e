// Model files (versioned, checksummed, rejected clearly when bad) and the uFND descriptor's invariances.
#include <fstream>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "medmesh/cascade/cascade_model.hpp"
#include "medmesh/cascade/optimize.hpp"
#include "medmesh/cascade/ufnd_descriptor.hpp"
#include "medmesh/error.hpp"
#include "test_support.hpp"

namespace medmesh::cascade {
namespace {

regression::NormalRegressor random_regressor(int clusters, int hidden, int dims, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const auto fill = [&](Eigen::Index r, Eigen::Index c) {
    Eigen::MatrixXd m(r, c);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = gauss(rng);
    return m;
  };
  regression::NormalRegressor out;
  out.centroids = fill(clusters, dims);
  for (int k = 0; k < clusters; ++k) {
    regression::RbfNetwork n;
    n.mean = fill(dims, 1).col(0);
    n.scale = fill(dims, 1).col(0).cwiseAbs().array() + 0.5;
    n.weights = fill(hidden, dims) * 0.2;
    n.bias = fill(hidden, 1).col(0);
    n.output = fill(hidden, 3);
    out.networks.push_back(std::move(n));
  }
  return out;
}

CascadeModel sample_model() {
  CascadeModel m;
  m.name = "test";
  m.description = "random weights";
  m.settings.descriptor.thresholds = {0.3, 0.6, 0.9};
  m.settings.laplacian.iterations = 4;
  m.settings.mask_start = MaskStart::ShapeInterpolation;
  m.stages.push_back(random_regressor(4, 8, m.settings.descriptor.dims(), 1));
  m.stages.push_back(random_regressor(4, 8, m.settings.descriptor.dims(), 2));
  m.provenance = {{"seed", 7}};
  return m;
}

ErrorKind parse_error_kind(const std::string& text) {
  try {
    parse_model(text);
  } catch (const Error& e) {
    return e.kind();
  }
  return ErrorKind::Internal;  // parsed: never what these tests expect
}

TEST(CascadeModel, RoundTripKeepsEverySettingAndWeight) {
  CascadeModel m = sample_model();
  const std::string text = serialize_model(m);
  ASSERT_EQ(m.checksum.rfind("sha256:", 0), 0u);
  const CascadeModel back = parse_model(text);
  EXPECT_EQ(back.name, "test");
  EXPECT_EQ(back.checksum, m.checksum);
  EXPECT_EQ(back.settings.descriptor.thresholds, m.settings.descriptor.thresholds);
  EXPECT_EQ(back.settings.laplacian.iterations, 4);
  EXPECT_EQ(back.settings.mask_start, MaskStart::ShapeInterpolation);
  ASSERT_EQ(back.stages.size(), 2u);
  for (std::size_t s = 0; s < 2; ++s)
    for (std::size_t k = 0; k < 4; ++k) {
      const auto& a = m.stages[s].networks[k];
      const auto& b = back.stages[s].networks[k];
      // float32 storage: within float rounding of the trained doubles.
      EXPECT_LT((a.weights - b.weights).cwiseAbs().maxCoeff(), 1e-6 * (1 + a.weights.cwiseAbs().maxCoeff()));
      EXPECT_LT((a.output - b.output).cwiseAbs().maxCoeff(), 1e-6 * (1 + a.output.cwiseAbs().maxCoeff()));
      EXPECT_LT((a.scale - b.scale).cwiseAbs().maxCoeff(), 1e-6 * (1 + a.scale.cwiseAbs().maxCoeff()));
    }
  EXPECT_EQ(back.provenance["seed"], 7);
  CascadeModel again = back;
  EXPECT_EQ(serialize_model(again), text);  // canonical: same bytes again
}

TEST(CascadeModel, RejectsCorruptTruncatedAndForeignFiles) {
  CascadeModel m = sample_model();
  std::string text = serialize_model(m);
  // One changed weight byte: the checksum no longer matches.
  std::string edited = text;
  const auto at = edited.find("float32_base64\": \"") + 20;
  edited[at] = edited[at] == 'A' ? 'B' : 'A';
  EXPECT_EQ(parse_error_kind(edited), ErrorKind::InvalidInput);
  EXPECT_EQ(parse_error_kind(text.substr(0, text.size() / 2)), ErrorKind::InvalidInput);
  EXPECT_EQ(parse_error_kind("{\"format\": \"something-else\"}"), ErrorKind::InvalidInput);
  EXPECT_EQ(parse_error_kind(""), ErrorKind::InvalidInput);
  std::string future = text;
  const auto v = future.find("\"format_version\": 1");
  ASSERT_NE(v, std::string::npos);
  future.replace(v, 19, "\"format_version\": 2");
  EXPECT_EQ(parse_error_kind(future), ErrorKind::UnsupportedFormat);
  try {
    parse_model(edited);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
}

TEST(CascadeModel, LoadsFromFileAndNamesTheMissingOne) {
  CascadeModel m = sample_model();
  const auto path = test::temp_dir() / "model.mmodel.json";
  save_model_file(m, path);
  EXPECT_EQ(load_model_file(path).checksum, m.checksum);
  try {
    load_model_file(test::temp_dir() / "absent.mmodel.json");
    FAIL() << "loaded a missing file";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("absent.mmodel.json"), std::string::npos);
  }
}

TEST(CascadeModel, OptimizeChecksStageCountAndEmptyMeshes) {
  CascadeModel m = sample_model();
  Mesh sphere = test::icosphere(10.0, 3);
  OptimizeParams too_many;
  too_many.stages = 3;
  EXPECT_THROW(optimize_mesh(sphere, m, too_many), Error);
  Mesh empty;
  EXPECT_THROW(optimize_mesh(empty, m), Error);
  // Zero stages: detection only, the mesh does not move.
  const Positions before = sphere.vertices;
  OptimizeParams none;
  none.stages = 0;
  const auto report = optimize_mesh(sphere, m, none);
  EXPECT_EQ((sphere.vertices - before).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(report.faces, sphere.num_faces());
}

// A rigid rotation of the mesh and its slice direction leaves the descriptor unchanged (both frames).
TEST(Ufnd, DescriptorIsRotationInvariant) {
  Mesh mesh = test::icosphere(10.0, 3);
  test::add_normal_noise(mesh, 0.3, 5);
  const Eigen::Matrix3d rotation =
      (Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()) * Eigen::AngleAxisd(1.9, Vec3::UnitX())).toRotationMatrix();
  Mesh turned = mesh;
  turned.vertices = (mesh.vertices * rotation.transpose()).eval();
  const MeshTopology topo = MeshTopology::build(mesh);
  const Vec3 slice = Vec3(0.2, 0.1, 1.0).normalized();
  for (const auto frame : {DescriptorFrame::SliceAware, DescriptorFrame::NeighbourhoodTensor}) {
    UfndParams params;
    params.frame = frame;
    const auto a = ufnd_descriptors(mesh, topo, face_normals(mesh), params, slice);
    const auto b = ufnd_descriptors(turned, topo, face_normals(turned), params, Vec3(rotation * slice));
    ASSERT_EQ(a.features.cols(), params.dims());
    EXPECT_LT((a.features - b.features).cwiseAbs().maxCoeff(), 2e-4);
    // The opposite slice direction gives the same frame.
    const auto c = ufnd_descriptors(mesh, topo, face_normals(mesh), params, Vec3(-slice));
    EXPECT_LT((a.features - c.features).cwiseAbs().maxCoeff(), 2e-4);
  }
}

TEST(Ufnd, FramesAreProperRotationsAndRoundTripNormals) {
  Mesh mesh = test::icosphere(5.0, 2);
  test::add_normal_noise(mesh, 0.2, 9);
  const MeshTopology topo = MeshTopology::build(mesh);
  const Positions normals = face_normals(mesh);
  const auto d = ufnd_descriptors(mesh, topo, normals, {}, Vec3::UnitZ());
  for (Eigen::Index f = 0; f < d.frames.rows(); ++f) {
    const Eigen::Matrix<float, 3, 3, Eigen::RowMajor> r(d.frames.row(f).data());
    EXPECT_NEAR(r.determinant(), 1.0f, 1e-4f);
    EXPECT_LT((r.transpose() * r - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff(), 1e-4f);
    EXPECT_GT(r.col(0).cast<double>().dot(Vec3(normals.row(f))), 0.0);  // e1 on the facet's side
  }
  const Positions back = from_frame(d.frames, to_frame(d.frames, normals));
  EXPECT_LT((back - normals).cwiseAbs().maxCoeff(), 1e-5);
  // The raw component in its own frame is close to e1 = (1, 0, 0).
  EXPECT_GT(d.features.col(0).minCoeff(), 0.9f);
}

TEST(Ufnd, RejectsMissingSliceDirectionAndBadParameters) {
  const Mesh mesh = test::icosphere(5.0, 1);
  const MeshTopology topo = MeshTopology::build(mesh);
  EXPECT_THROW(ufnd_descriptors(mesh, topo, face_normals(mesh), {}, std::nullopt), Error);
  UfndParams none;
  none.thresholds.clear();
  none.include_raw = false;
  EXPECT_THROW(ufnd_descriptors(mesh, topo, face_normals(mesh), none, Vec3::UnitZ()), Error);
}

}  // namespace
}  // namespace medmesh::cascade
