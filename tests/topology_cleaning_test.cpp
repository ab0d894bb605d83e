// clean_mesh / inspect_mesh on meshes with known defects: merged duplicates, flipped faces,
// inside-out spheres, several components, non-manifold edges and vertices.
#include <gtest/gtest.h>

#include "medmesh/topology/mesh_cleaning.hpp"
#include "test_support.hpp"

namespace medmesh {
namespace {

// Every face gets its own three vertices, as in an STL soup.
Mesh unweld(const Mesh& mesh) {
  Mesh soup;
  soup.vertices.resize(3 * mesh.faces.rows(), 3);
  soup.faces.resize(mesh.faces.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      soup.vertices.row(3 * f + k) = mesh.vertices.row(mesh.faces(f, k));
      soup.faces(f, k) = static_cast<std::int32_t>(3 * f + k);
    }
  return soup;
}

Mesh concat(const Mesh& a, const Mesh& b) {
  Mesh m;
  m.vertices.resize(a.vertices.rows() + b.vertices.rows(), 3);
  m.vertices << a.vertices, b.vertices;
  Triangles fb = b.faces.array() + static_cast<std::int32_t>(a.vertices.rows());
  m.faces.resize(a.faces.rows() + b.faces.rows(), 3);
  m.faces << a.faces, fb;
  return m;
}

TEST(TopologyCleaning, CleanSphereIsUntouchedAndClosed) {
  Mesh m = test::icosphere(10.0, 3);
  const Mesh before = m;
  const topology::CleaningReport r = topology::clean_mesh(m);
  EXPECT_EQ(r.merged_vertices, 0u);
  EXPECT_EQ(r.flipped_faces, 0u);
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.orientable);
  EXPECT_EQ(r.components, 1u);
  EXPECT_EQ(r.boundary_edges, 0u);
  EXPECT_EQ(r.non_manifold_edges, 0u);
  EXPECT_EQ(r.non_manifold_vertices, 0u);
  EXPECT_EQ(m.vertices, before.vertices);  // stable order
  EXPECT_EQ(m.faces, before.faces);
}

TEST(TopologyCleaning, SoupIsWeldedBackWithinTolerance) {
  const Mesh sphere = test::icosphere(10.0, 2);
  Mesh soup = unweld(sphere);
  // Perturb copies far below the tolerance (1e-9 x diagonal 20 mm = 2e-8 mm).
  for (Eigen::Index i = 0; i < soup.vertices.rows(); i += 2) soup.vertices(i, 0) += 1e-9;
  const topology::CleaningReport r = topology::clean_mesh(soup);
  EXPECT_EQ(soup.num_vertices(), sphere.num_vertices());
  EXPECT_EQ(r.merged_vertices, 3 * sphere.num_faces() - sphere.num_vertices());
  EXPECT_TRUE(r.closed);
  EXPECT_NEAR(signed_volume(soup), signed_volume(sphere), 1e-6);
}

TEST(TopologyCleaning, DegenerateDuplicateAndUnreferencedAreDropped) {
  Mesh m = test::icosphere(5.0, 1);
  const auto nf = m.faces.rows(), nv = m.vertices.rows();
  m.vertices.conservativeResize(nv + 1, 3);
  m.vertices.row(nv) << 100, 100, 100;  // unreferenced
  m.faces.conservativeResize(nf + 3, 3);
  m.faces.row(nf) << 0, 0, 1;                                          // repeated index
  m.faces.row(nf + 1) << m.faces(0, 0), m.faces(0, 2), m.faces(0, 1);  // same vertex set as face 0
  m.faces.row(nf + 2) << m.faces(1, 0), m.faces(1, 1), m.faces(1, 2);  // exact duplicate
  const topology::CleaningReport r = topology::clean_mesh(m);
  EXPECT_EQ(r.removed_degenerate_faces, 1u);
  EXPECT_EQ(r.removed_duplicate_faces, 2u);
  EXPECT_EQ(r.removed_unreferenced_vertices, 1u);
  EXPECT_EQ(m.faces.rows(), nf);
  EXPECT_EQ(m.vertices.rows(), nv);
  EXPECT_TRUE(r.closed);
}

TEST(TopologyCleaning, FlippedFaceIsFixed) {
  const Mesh sphere = test::icosphere(10.0, 2);
  Mesh m = sphere;
  std::swap(m.faces(7, 1), m.faces(7, 2));
  const topology::CleaningReport r = topology::clean_mesh(m);
  EXPECT_EQ(r.flipped_faces, 1u);
  EXPECT_TRUE(r.orientable);
  EXPECT_EQ(m.faces, sphere.faces);
}

TEST(TopologyCleaning, InsideOutSphereIsTurnedOutward) {
  Mesh m = test::icosphere(10.0, 2);
  m.faces.col(1).swap(m.faces.col(2));
  ASSERT_LT(signed_volume(m), 0.0);
  const topology::CleaningReport r = topology::clean_mesh(m);
  EXPECT_EQ(r.flipped_faces, m.num_faces());
  EXPECT_NEAR(signed_volume(m), 4.0 / 3.0 * M_PI * 1000.0, 0.05 * 4.0 / 3.0 * M_PI * 1000.0);

  Mesh kept = test::icosphere(10.0, 2);
  kept.faces.col(1).swap(kept.faces.col(2));
  topology::CleaningParams no_outward;
  no_outward.orient_outward = false;
  EXPECT_EQ(topology::clean_mesh(kept, no_outward).flipped_faces, 0u);
}

TEST(TopologyCleaning, TwoComponentsOneInsideOut) {
  Mesh inner = test::icosphere(3.0, 1, Vec3(50, 0, 0));
  inner.faces.col(1).swap(inner.faces.col(2));
  Mesh m = concat(test::icosphere(10.0, 2), inner);
  const topology::CleaningReport r = topology::clean_mesh(m);
  EXPECT_EQ(r.components, 2u);
  EXPECT_EQ(r.flipped_faces, inner.num_faces());
  EXPECT_GT(signed_volume(m), 0.0);
  EXPECT_TRUE(r.closed);
}

TEST(TopologyCleaning, OpenPatchReportsBoundary) {
  Mesh m = test::icosphere(10.0, 1);
  m.faces.conservativeResize(m.faces.rows() - 1, 3);  // one hole: three boundary edges
  const topology::CleaningReport r = topology::clean_mesh(m);
  EXPECT_EQ(r.boundary_edges, 3u);
  EXPECT_FALSE(r.closed);
}

TEST(TopologyCleaning, NonManifoldEdgeAndVertexAreReported) {
  // Three triangles on edge (0,1): a fin.
  Mesh fin;
  fin.vertices.resize(5, 3);
  fin.vertices << 0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1;
  fin.faces.resize(3, 3);
  fin.faces << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  topology::CleaningReport r = topology::inspect_mesh(fin);
  EXPECT_EQ(r.non_manifold_edges, 1u);
  EXPECT_FALSE(r.closed);
  EXPECT_EQ(r.components, 1u);

  // Two tetrahedra sharing only vertex 0: a bow-tie vertex with two fans.
  Mesh bowtie;
  bowtie.vertices.resize(7, 3);
  bowtie.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, -1, 0, 0, 0, -1, 0, 0, 0, -1;
  bowtie.faces.resize(8, 3);
  bowtie.faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3,  //
      0, 5, 4, 0, 4, 6, 0, 6, 5, 4, 5, 6;
  r = topology::inspect_mesh(bowtie);
  EXPECT_EQ(r.non_manifold_vertices, 1u);
  EXPECT_EQ(r.non_manifold_edges, 0u);
  EXPECT_EQ(r.components, 2u);  // edge-connected components
}

TEST(TopologyCleaning, MobiusStripIsNotOrientable) {
  // Strip of 2n triangles around a ring, ends glued with a half twist.
  const int n = 12;
  Mesh m;
  m.vertices.resize(2 * n, 3);
  for (int i = 0; i < n; ++i) {
    const double t = 2 * M_PI * i / n, w = std::cos(t / 2), h = std::sin(t / 2);
    for (int s = 0; s < 2; ++s) {
      const double r = 10 + (s ? 2 : -2) * w, z = (s ? 2 : -2) * h;
      m.vertices.row(2 * i + s) << r * std::cos(t), r * std::sin(t), z;
    }
  }
  m.faces.resize(2 * n, 3);
  for (int i = 0; i < n; ++i) {
    const int a = 2 * i, b = 2 * i + 1;
    int c = 2 * ((i + 1) % n), d = c + 1;
    if (i == n - 1) std::swap(c, d);  // the twist
    m.faces.row(2 * i) << a, c, b;
    m.faces.row(2 * i + 1) << b, c, d;
  }
  const topology::CleaningReport r = topology::inspect_mesh(m);
  EXPECT_FALSE(r.orientable);
  EXPECT_EQ(r.components, 1u);
}

}  // namespace
}  // namespace medmesh
