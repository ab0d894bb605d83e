#pragma once
// Area-uniform random points on a triangle surface (uniform barycentric sqrt trick), the samples
// that complement vertices in surface distances as Metro/MeshLab do (docs/algorithms.md, "Metrics").
#include <cstdint>

#include "medmesh/mesh.hpp"

namespace medmesh::metrics {

// `count` points, each face chosen with probability proportional to its area. The same mesh,
// count and seed give the same points on every machine (std::mt19937_64, own uniform mapping).
Positions sample_surface(const Mesh& mesh, std::size_t count, std::uint64_t seed);

}  // namespace medmesh::metrics
