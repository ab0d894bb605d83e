#include <gtest/gtest.h>

#include "medmesh/mesh.hpp"
#include "test_support.hpp"

using namespace medmesh;

TEST(Mesh, IcosphereVolumeAndAreaApproachAnalytic) {
  const Mesh m = test::icosphere(10.0, 5, Vec3(100, -50, 300));
  const double pi = 3.14159265358979323846;
  EXPECT_NEAR(signed_volume(m), 4.0 / 3.0 * pi * 1000.0, 0.005 * 4.0 / 3.0 * pi * 1000.0);
  EXPECT_NEAR(surface_area(m), 4.0 * pi * 100.0, 0.005 * 4.0 * pi * 100.0);
}

TEST(Mesh, TopologyOfClosedSphere) {
  const Mesh m = test::icosphere(1.0, 2);
  const auto topo = MeshTopology::build(m);
  ASSERT_EQ(topo.vertex_faces.rows(), m.num_vertices());
  for (std::size_t f = 0; f < m.num_faces(); ++f) EXPECT_EQ(topo.face_edge_faces.row(f).size(), 3u);
  for (auto b : topo.boundary_vertex) EXPECT_EQ(b, 0);
  // Icosahedron vertices have valence 5, all others 6.
  int valence5 = 0;
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    const auto deg = topo.vertex_vertices.row(v).size();
    EXPECT_TRUE(deg == 5 || deg == 6);
    valence5 += deg == 5;
    EXPECT_EQ(topo.vertex_faces.row(v).size(), deg);
  }
  EXPECT_EQ(valence5, 12);
}

TEST(Mesh, OpenMeshHasBoundary) {
  Mesh m;
  m.vertices.resize(4, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 0, 2, 3;
  const auto topo = MeshTopology::build(m);
  for (auto b : topo.boundary_vertex) EXPECT_EQ(b, 1);
  EXPECT_EQ(topo.face_edge_faces.row(0).size(), 1u);
  EXPECT_EQ(topo.face_faces.row(0).size(), 1u);
}

TEST(Mesh, FrameConversionIsAnInvolution) {
  Mesh m = test::icosphere(2.0, 1, Vec3(10, 20, 30));
  m.frame = WorldFrame::RAS;
  m.slice_direction = Vec3(0, 0, 1);
  const Positions before = m.vertices;
  const double vol = signed_volume(m);
  convert_frame(m, WorldFrame::LPS);
  EXPECT_DOUBLE_EQ(m.vertices(0, 0), -before(0, 0));
  EXPECT_NEAR(signed_volume(m), vol, 1e-9);  // still outward
  convert_frame(m, WorldFrame::RAS);
  EXPECT_EQ((m.vertices - before).norm(), 0.0);
}
