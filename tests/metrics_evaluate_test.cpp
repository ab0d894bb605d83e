// The one-call evaluation and its JSON keys.
#include <gtest/gtest.h>

#include "medmesh/error.hpp"
#include "medmesh/metrics/evaluate.hpp"
#include "test_support.hpp"

using namespace medmesh;
using namespace medmesh::metrics;

TEST(Evaluate, SphereAgainstItself) {
  const Mesh s = test::icosphere(10.0, 3);
  EvalParams params;
  params.distance.samples = 2000;
  params.same_connectivity_normals = true;
  const auto r = evaluate(s, s, params, &s);
  EXPECT_LT(r.distance.symmetric.max, 1e-9);
  EXPECT_NEAR(r.volume.ratio, 1.0, 1e-12);
  EXPECT_LT(r.normals.mean_deg, 1e-5);
  ASSERT_TRUE(r.normals_same_connectivity);
  EXPECT_LT(r.normals_same_connectivity->mean_deg, 1e-5);
  ASSERT_TRUE(r.self_intersections);
  EXPECT_EQ(r.self_intersections->pairs, 0u);
  EXPECT_EQ(r.flipped_faces, 0u);
  EXPECT_NEAR(r.smoothness, 0.1, 0.003);

  const auto j = to_json(r);
  for (const char* key : {"mean", "hausdorff", "p95", "rms", "e_v"}) EXPECT_TRUE(j["distance"].contains(key)) << key;
  for (const char* key : {"ratio", "result", "reference"}) EXPECT_TRUE(j["volume"].contains(key)) << key;
  EXPECT_NEAR(j["volume"]["ratio"].get<double>(), 1.0, 1e-12);
  EXPECT_TRUE(j["normals"].contains("mean_deg"));
  EXPECT_TRUE(j["aspect"].contains("share_below_0_2"));
  EXPECT_EQ(j["self_intersections"].get<int>(), 0);
  EXPECT_EQ(j["result"]["faces"].get<std::size_t>(), s.num_faces());
  EXPECT_EQ(j["flipped_faces"].get<int>(), 0);
  EXPECT_TRUE(j["smoothness"].is_number());
}

TEST(Evaluate, ScaledSphereReportsGapAndVolume) {
  const Mesh reference = test::icosphere(10.0, 4);
  const Mesh result = test::icosphere(10.5, 4);
  EvalParams params;
  params.distance.samples = 2000;
  params.self_intersections = false;
  const auto j = to_json(evaluate(result, reference, params));
  EXPECT_NEAR(j["distance"]["mean"].get<double>(), 0.5, 0.01);
  EXPECT_NEAR(j["distance"]["hausdorff"].get<double>(), 0.5, 0.01);
  EXPECT_NEAR(j["volume"]["ratio"].get<double>(), 1.05 * 1.05 * 1.05, 1e-9);
  EXPECT_TRUE(j["self_intersections"].is_null());
  EXPECT_TRUE(j["flipped_faces"].is_null());
}

TEST(Evaluate, EmptyMeshIsUnusable) {
  try {
    evaluate(Mesh{}, test::icosphere(1.0, 1));
    FAIL() << "expected Unusable";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Unusable);
  }
}
