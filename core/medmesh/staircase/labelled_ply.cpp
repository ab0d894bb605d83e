#include "medmesh/staircase/labelled_ply.hpp"

#include <array>
#include <bit>
#include <cstring>
#include <fstream>
#include <string>

#include "medmesh/error.hpp"

namespace medmesh::staircase {

namespace {

static_assert(std::endian::native == std::endian::little, "the PLY writer stores native little-endian values");

template <class T>
void put(std::vector<std::uint8_t>& out, T value) {
  std::array<std::uint8_t, sizeof(T)> bytes;
  std::memcpy(bytes.data(), &value, sizeof(T));
  out.insert(out.end(), bytes.begin(), bytes.end());
}

constexpr std::array<std::array<std::uint8_t, 3>, 3> kColours{{
    {200, 200, 200},  // other
    {230, 40, 30},    // staircase
    {30, 90, 230},    // real feature
}};

}  // namespace

std::vector<std::uint8_t> labelled_ply(const Mesh& mesh, const StaircaseDetection& detection) {
  if (detection.staircase.size() != mesh.num_vertices())
    throw Error(ErrorKind::InvalidArgument, "detection does not belong to this mesh");
  const std::string header =
      "ply\nformat binary_little_endian 1.0\ncomment medmesh staircase labels: 0 other, "
      "1 staircase, 2 real feature\nelement vertex " +
      std::to_string(mesh.num_vertices()) +
      "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
      "property uchar green\nproperty uchar blue\nproperty uchar label\nelement face " +
      std::to_string(mesh.num_faces()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  std::vector<std::uint8_t> out(header.begin(), header.end());
  out.reserve(out.size() + mesh.num_vertices() * 16 + mesh.num_faces() * 13);
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    for (int c = 0; c < 3; ++c) put(out, static_cast<float>(mesh.vertices(static_cast<Eigen::Index>(v), c)));
    const auto label = static_cast<std::uint8_t>(detection.label(v));
    for (const std::uint8_t channel : kColours[label]) put(out, channel);
    put(out, label);
  }
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    put(out, std::uint8_t{3});
    for (int c = 0; c < 3; ++c) put(out, mesh.faces(static_cast<Eigen::Index>(f), c));
  }
  return out;
}

void write_labelled_ply(const Mesh& mesh, const StaircaseDetection& detection, const std::filesystem::path& path) {
  const std::vector<std::uint8_t> bytes = labelled_ply(mesh, detection);
  std::ofstream file(path, std::ios::binary);
  file.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!file) throw Error(ErrorKind::Internal, "cannot write " + path.string());
}

}  // namespace medmesh::staircase
