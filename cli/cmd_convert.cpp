// `medmesh convert IN OUT`: mesh format conversion by extension (PLY, OBJ, STL, OFF, Draco .drc),
// decoding IN in the sandbox. Draco defaults: 16 position bits, speed 5 (mesh_io.hpp).
#include <iostream>

#include "commands.hpp"
#include "medmesh/io/mesh_io.hpp"

namespace {

struct ConvertArgs {
  std::string input, output;
  medmesh::io::MeshWriteOptions write;
  int draco_speed = 5;
  bool ascii = false;
};

const medmesh::cli::CommandRegistration convert_command{
    "convert", "Convert a mesh between PLY, OBJ, STL, OFF and Draco (by file extension)", [](CLI::App& app) {
      auto args = std::make_shared<ConvertArgs>();
      app.add_option("IN", args->input, "input mesh (.ply .obj .stl .off .drc; sniffed otherwise)")
          ->required()
          ->check(CLI::ExistingFile);
      app.add_option("OUT", args->output, "output mesh; the extension picks the format")->required();
      app.add_option("--draco-bits", args->write.draco_position_bits,
                     "Draco position quantization bits (16: <= 0.004 mm over 300 mm)")
          ->check(CLI::Range(1, 30));
      app.add_option("--draco-speed", args->draco_speed, "Draco encode and decode speed, 0 = smallest .. 10 = fastest")
          ->check(CLI::Range(0, 10));
      app.add_flag("--ascii", args->ascii, "write ascii PLY/STL instead of binary");
      return [args] {
        const medmesh::Mesh mesh = medmesh::io::read_mesh_file(args->input);
        medmesh::io::MeshWriteOptions write = args->write;
        write.binary = !args->ascii;
        write.draco_encoding_speed = write.draco_decoding_speed = args->draco_speed;
        write.comment =
            "converted by medmesh " MEDMESH_VERSION " from " + std::filesystem::path(args->input).filename().string();
        medmesh::io::write_mesh_file(mesh, args->output, write);
        std::cout << "wrote " << args->output << ": " << mesh.num_vertices() << " vertices, " << mesh.num_faces()
                  << " faces, " << std::filesystem::file_size(args->output) << " bytes\n";
      };
    }};

}  // namespace
