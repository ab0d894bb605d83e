// Model files (versioned, checksummed, rejected clearly when bad) and the uFND descriptor's invariances.
#include <fstream>
#include <functional>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "medmesh/byte_encoding.hpp"
#include "medmesh/cascade/cascade_model.hpp"
#include "medmesh/cascade/optimize.hpp"
#include "medmesh/error.hpp"
#include "test_support.hpp"

namespace medmesh::cascade {
namespace {

// Standard normal entries, drawn in storage order.
template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> gaussian_matrix(std::mt19937& rng, Eigen::Index rows,
                                                                      Eigen::Index cols) {
  std::normal_distribution<Scalar> gauss(0, 1);
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = gauss(rng);
  return m;
}

regression::NormalRegressor random_regressor(int clusters, int hidden, int dims, unsigned seed) {
  std::mt19937 rng(seed);
  const auto fill = [&](Eigen::Index r, Eigen::Index c) { return gaussian_matrix<double>(rng, r, c); };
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
  return test::thrown_kind([&] { parse_model(text); });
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
  // Fuzzer find (model_file_fuzzer): a format that is not a string threw past the parser (abort).
  EXPECT_EQ(parse_error_kind("{\"format\": 5}"), ErrorKind::InvalidInput);
  EXPECT_EQ(parse_error_kind("{\"format\": [\"medmesh-cascade\"]}"), ErrorKind::InvalidInput);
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

// Fuzzer find (model_file_fuzzer): a matrix's row count of 3.2e32 reached nlohmann's float-to-
// integer cast (undefined behaviour). The documents are re-checksummed so the body's checks run.
TEST(CascadeModel, IntegerFieldsMustHoldIntegersInRange) {
  CascadeModel model = sample_model();
  const nlohmann::json good = nlohmann::json::parse(serialize_model(model));
  const auto with = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json doc = good;
    edit(doc);
    doc.erase("checksum");
    doc["checksum"] = "sha256:" + to_hex(sha256_digest(doc.dump()));
    std::string message;
    const ErrorKind kind = test::thrown_kind([&] { parse_model(doc.dump()); }, &message);
    return std::make_pair(kind, message);
  };
  const auto rows = [](nlohmann::json& d) -> nlohmann::json& { return d["stages"][0]["centroids"]["rows"]; };
  for (const nlohmann::json& bad :
       {nlohmann::json(3.2e32), nlohmann::json(1.5), nlohmann::json(-1e300), nlohmann::json("7")}) {
    const auto [kind, message] = with([&](nlohmann::json& d) { rows(d) = bad; });
    EXPECT_EQ(kind, ErrorKind::InvalidInput) << bad;
    EXPECT_NE(message.find("rows must be an integer"), std::string::npos) << message;
  }
  const auto [kind, message] = with([](nlohmann::json& d) { d["settings"]["laplacian"]["iterations"] = 1e20; });
  EXPECT_EQ(kind, ErrorKind::InvalidInput);
  EXPECT_NE(message.find("iterations must be an integer"), std::string::npos) << message;
  const auto [big_kind, big_message] =
      with([](nlohmann::json& d) { d["settings"]["laplacian"]["iterations"] = std::uint64_t{1} << 40; });
  EXPECT_EQ(big_kind, ErrorKind::InvalidInput);
  EXPECT_NE(big_message.find("out of range"), std::string::npos) << big_message;
}

volume::SlicePrior random_slice_prior(int inputs, unsigned seed) {
  std::mt19937 rng(seed);
  const auto fill = [&](Eigen::Index r, Eigen::Index c) { return gaussian_matrix<float>(rng, r, c); };
  volume::SlicePrior prior;
  prior.band_slices = 0.75;
  prior.network.mean = fill(inputs, 1).col(0);
  prior.network.scale = fill(inputs, 1).col(0).cwiseAbs().array() + 0.5f;
  prior.network.weights = {fill(6, inputs), fill(1, 6)};
  prior.network.biases = {fill(6, 1).col(0), fill(1, 1).col(0)};
  return prior;
}

TEST(CascadeModel, RoundTripKeepsTheSlicePriorRefusesOneForOtherFeaturesAndSkipsItForABase) {
  CascadeModel m = sample_model();
  EXPECT_FALSE(parse_model(serialize_model(m)).slice_prior);
  m.slice_prior = std::make_shared<volume::SlicePrior>(random_slice_prior(volume::kSlicePriorFeatures, 3));
  const CascadeModel back = parse_model(serialize_model(m));
  ASSERT_TRUE(back.slice_prior);
  EXPECT_EQ(back.slice_prior->band_slices, 0.75);
  ASSERT_EQ(back.slice_prior->network.weights.size(), 2u);
  for (std::size_t l = 0; l < 2; ++l) {  // float32 in the file and in memory: exact
    EXPECT_EQ(back.slice_prior->network.weights[l], m.slice_prior->network.weights[l]);
    EXPECT_EQ(back.slice_prior->network.biases[l], m.slice_prior->network.biases[l]);
  }
  EXPECT_EQ(back.slice_prior->network.mean, m.slice_prior->network.mean);
  EXPECT_EQ(back.slice_prior->network.scale, m.slice_prior->network.scale);

  // A prior over ten inputs (another medmesh's features) and one whose layers do not chain: refused
  // with the reason, though their checksums are right.
  m.slice_prior = std::make_shared<volume::SlicePrior>(random_slice_prior(10, 4));
  std::string message;
  EXPECT_EQ(test::thrown_kind([&] { parse_model(serialize_model(m)); }, &message), ErrorKind::InvalidInput);
  EXPECT_NE(message.find("slice_prior"), std::string::npos) << message;
  // As the base of a new prior it still serves: everything but the prior is read.
  const CascadeModel base = parse_model(serialize_model(m), SlicePriorReading::Skip);
  EXPECT_FALSE(base.slice_prior);
  ASSERT_EQ(base.stages.size(), m.stages.size());
  EXPECT_TRUE(base.stages[0].centroids.isApprox(m.stages[0].centroids, 1e-6));  // float32 in the file
  volume::SlicePrior broken = random_slice_prior(volume::kSlicePriorFeatures, 5);
  broken.network.weights[1] = Eigen::MatrixXf::Ones(1, 4);
  m.slice_prior = std::make_shared<volume::SlicePrior>(broken);
  EXPECT_EQ(test::thrown_kind([&] { parse_model(serialize_model(m)); }), ErrorKind::InvalidInput);
  broken = random_slice_prior(volume::kSlicePriorFeatures, 6);
  broken.band_slices = 0;
  m.slice_prior = std::make_shared<volume::SlicePrior>(broken);
  EXPECT_EQ(test::thrown_kind([&] { parse_model(serialize_model(m)); }), ErrorKind::InvalidInput);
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

}  // namespace
}  // namespace medmesh::cascade
