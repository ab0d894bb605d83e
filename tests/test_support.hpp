#pragma once
// Shared helpers for the test suite: analytic meshes with known answers and data locations.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/mask_volume.hpp"
#include "medmesh/mesh.hpp"

namespace medmesh::test {

// The kind of the medmesh::Error that `f` throws; Internal when it throws none.
// `message`, when given, receives the error's text.
ErrorKind thrown_kind(const std::function<void()>& f, std::string* message = nullptr);

// Icosphere of the given radius and subdivision level, centred at `centre`, outward CCW.
Mesh icosphere(double radius, int subdivisions, const Vec3& centre = Vec3::Zero());

// n x n grid of squares of side `cell` in the plane z = origin.z, starting at origin, normal +z;
// vertex (i, j) is origin + cell * (j, i, 0).
Mesh grid_mesh(int n, double cell = 1.0, const Vec3& origin = Vec3::Zero());

// Adds Gaussian noise of sigma (mm) along each vertex normal; seeded, reproducible.
void add_normal_noise(Mesh& mesh, double sigma, unsigned seed);

// Centroid of the solid a closed, outward mesh bounds (signed tetrahedra against the origin).
Vec3 solid_centroid(const Mesh& mesh);

// Ellipsoid (semi-axes in mm) centred in a 0.5 x 0.5 x `slice_mm` grid, voxel centres inside -> 1;
// the kept slices sit 0.37 mm off the centre, so no result is helped by symmetry.
MaskVolume ellipsoid_mask(const Vec3& semi_axes, double slice_mm, const Vec3& centre);

// Mean distance of the vertices to that ellipsoid, by the radial approximation |r - r_surface(dir)|
// (exact for a sphere, within a few per cent of the distance for mild ellipsoids).
double mean_ellipsoid_error(const Mesh& m, const Vec3& semi_axes, const Vec3& centre);

// ../shared/data when present; tests that need it call GTEST_SKIP with a message otherwise.
std::optional<std::filesystem::path> shared_data_dir();

// A fresh temporary directory, removed at process exit.
std::filesystem::path temp_dir();

}  // namespace medmesh::test
