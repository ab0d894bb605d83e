// libFuzzer target for medmesh::io::read_mesh, in process (sandbox off: the fuzzer is the
// sandbox). The first byte picks the format (or sniffing), the rest is the file. Any exception
// other than medmesh::Error, and any crash or sanitizer report, is a finding. Run e.g.
//   ./read_mesh_fuzzer -rss_limit_mb=2048 -max_len=65536 corpus/
// Draco's decoder reserves what a stream declares (google/draco#1169); medmesh reads the declared
// counts from the header first (draco_codec.cpp), and production decodes still run capped in
// sandboxed_decode.
#include <cstddef>
#include <cstdint>

#include "medmesh/error.hpp"
#include "medmesh/io/mesh_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  using medmesh::io::MeshFormat;
  constexpr MeshFormat formats[] = {MeshFormat::Ply, MeshFormat::Obj, MeshFormat::Stl, MeshFormat::Off,
                                    MeshFormat::Draco};
  const std::uint8_t selector = data[0] % 6;
  const std::optional<MeshFormat> format = selector < 5 ? std::optional<MeshFormat>(formats[selector]) : std::nullopt;
  medmesh::InputLimits limits;
  limits.max_input_bytes = 1 << 20;
  limits.max_vertices = 1'000'000;
  limits.max_faces = 2'000'000;
  try {
    const medmesh::Mesh mesh =
        medmesh::io::read_mesh({data + 1, size - 1}, format, limits, medmesh::io::DecodeOptions{.sandboxed = false});
    // A decoded mesh must be safe to write back.
    (void)medmesh::io::write_mesh(mesh, MeshFormat::Ply);
  } catch (const medmesh::Error&) {}
  return 0;
}
