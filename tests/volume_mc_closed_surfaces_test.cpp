// Marching Cubes on thin synthetic structures (the sheet phantom, every 4th slice kept), cross-
// checked with inspect_mesh: a closed surface with no duplicate faces and no non-manifold edges.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>

#include "medmesh/synth/phantom_sampling.hpp"
#include "medmesh/synth/phantoms.hpp"
#include "medmesh/synth/slice_subsample.hpp"
#include "medmesh/topology/mesh_cleaning.hpp"
#include "medmesh/volume/marching_cubes.hpp"

namespace {

TEST(MarchingCubesClosedSurfaces, CoarseSheetPhantomMasksAreClosed) {
  // Thin sheets subsampled to every 4th slice leave one-voxel bridges and diagonal contacts, the
  // configurations where fan-triangulated loops put triangles inside shared cube faces.
  for (const std::uint64_t seed : {7u, 11u, 23u}) {
    SCOPED_TRACE(seed);
    const auto phantom = medmesh::synth::make_phantom(medmesh::synth::PhantomKind::Sheet, seed);
    medmesh::MaskVolume hr = medmesh::synth::grid_around(medmesh::synth::tight_bounds(*phantom), 0.5, 2.0);
    const std::vector<float> f = medmesh::synth::sample_phantom(*phantom, hr);
    hr.labels.resize(f.size());
    std::transform(f.begin(), f.end(), hr.labels.begin(), [](float v) { return v < 0 ? 1 : 0; });
    for (const int axis : {0, 1, 2}) {
      SCOPED_TRACE(axis);
      const medmesh::Mesh m = medmesh::volume::marching_cubes(medmesh::synth::keep_every_kth_slice(hr, axis, 4));
      const medmesh::topology::CleaningReport r = medmesh::topology::inspect_mesh(m);
      EXPECT_TRUE(r.closed);
      EXPECT_EQ(r.removed_duplicate_faces, 0u);
      EXPECT_EQ(r.non_manifold_edges, 0u);
      EXPECT_EQ(r.non_manifold_vertices, 0u);
      EXPECT_EQ(r.boundary_edges, 0u);
      EXPECT_EQ(r.merged_vertices, 0u);
      EXPECT_EQ(r.flipped_faces, 0u);
    }
  }
}

}  // namespace
