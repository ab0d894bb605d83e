#pragma once
// Mesh decoding and encoding: PLY (ascii/binary), OBJ, STL (ascii/binary), OFF through OpenMesh,
// Draco through libdraco. Untrusted bytes are decoded under InputLimits (checked before
// allocating); every failure is a medmesh::Error, never a crash.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "medmesh/limits.hpp"
#include "medmesh/mesh.hpp"
#include "medmesh/sandbox.hpp"

namespace medmesh::io {

enum class MeshFormat { Ply, Obj, Stl, Off, Draco };

const char* to_string(MeshFormat format) noexcept;
// "ply", ".PLY", "drc", "draco" ... -> format; nullopt when unknown.
std::optional<MeshFormat> mesh_format_from_name(const std::string& name_or_extension);
std::optional<MeshFormat> mesh_format_from_path(const std::filesystem::path& path);
// Recognises the format from the bytes themselves (magic numbers, STL size rule, keywords).
std::optional<MeshFormat> sniff_mesh_format(std::span<const std::uint8_t> bytes);

struct MeshWriteOptions {
  bool binary = true;            // PLY and STL
  int draco_position_bits = 16;  // ≤ 0.004 mm round-trip error on a 300 mm object
  int draco_encoding_speed = 5;  // 0 = smallest, 10 = fastest
  int draco_decoding_speed = 5;
  std::string comment;  // written where the format has comments (frame, provenance)
  // Draco only, optional: one value per vertex, stored as a generic int32 attribute whose
  // attribute metadata has name = "label" (several label surfaces in one mesh).
  std::vector<std::int32_t> vertex_labels;
};

using medmesh::DecodeOptions;  // medmesh/sandbox.hpp

// Decodes bytes; `format` nullopt means sniff. Throws Error (InvalidInput, TooLarge,
// UnsupportedFormat, Unusable for a mesh with no faces).
Mesh read_mesh(std::span<const std::uint8_t> bytes, std::optional<MeshFormat> format, const InputLimits& limits = {});
Mesh read_mesh(std::span<const std::uint8_t> bytes, std::optional<MeshFormat> format, const InputLimits& limits,
               const DecodeOptions& options);
// Format from the extension, else sniffed.
Mesh read_mesh_file(const std::filesystem::path& path, const InputLimits& limits = {},
                    const DecodeOptions& options = {});

std::vector<std::uint8_t> write_mesh(const Mesh& mesh, MeshFormat format, const MeshWriteOptions& options = {});
void write_mesh_file(const Mesh& mesh, const std::filesystem::path& path, const MeshWriteOptions& options = {});

// Whole file into memory, refusing files above max_bytes before reading.
std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path, std::uint64_t max_bytes);

}  // namespace medmesh::io
