#pragma once
// Binary PLY with per-vertex colours and a `label` property for looking at a staircase detection
// (staircase red, real feature blue, other grey); the io module's writers carry no vertex colours.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "medmesh/mesh.hpp"
#include "medmesh/staircase/detect_staircases.hpp"

namespace medmesh::staircase {

// Little-endian binary PLY: float x y z, uchar red green blue label; faces as uchar/int lists.
std::vector<std::uint8_t> labelled_ply(const Mesh& mesh, const StaircaseDetection& detection);
// Throws Error(Internal) when the file cannot be written.
void write_labelled_ply(const Mesh& mesh, const StaircaseDetection& detection, const std::filesystem::path& path);

}  // namespace medmesh::staircase
