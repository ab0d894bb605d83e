#pragma once
// The mesh that flows through every pipeline stage: positions and triangles in compact Eigen
// arrays (world millimetres), plus the frame and slice direction that travel with it.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace medmesh {

using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Triangles = Eigen::Matrix<std::int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Vec3 = Eigen::Vector3d;

// World frame of the coordinates. NIfTI is RAS+, NRRD and DICOM are LPS+; meshes read from
// plain mesh files carry whatever frame their producer used (Unknown unless told).
enum class WorldFrame { Unknown, RAS, LPS };
const char* to_string(WorldFrame frame) noexcept;
std::optional<WorldFrame> parse_world_frame(const std::string& text);

struct Mesh {
  Positions vertices;  // n x 3, mm
  Triangles faces;     // m x 3, counter-clockwise seen from outside
  WorldFrame frame = WorldFrame::Unknown;
  // Slice (scan) axis as a world unit vector when known from a volume header or the user.
  std::optional<Vec3> slice_direction;

  std::size_t num_vertices() const { return static_cast<std::size_t>(vertices.rows()); }
  std::size_t num_faces() const { return static_cast<std::size_t>(faces.rows()); }
  bool empty() const { return faces.rows() == 0; }
};

// Converts coordinates between RAS and LPS (negates x and y; orientation is preserved).
void convert_frame(Mesh& mesh, WorldFrame target);

// Compressed sparse rows: row r is indices[offsets[r] .. offsets[r+1]).
struct Csr {
  std::vector<std::int32_t> offsets;
  std::vector<std::int32_t> indices;
  std::size_t rows() const { return offsets.empty() ? 0 : offsets.size() - 1; }
  std::span<const std::int32_t> row(std::size_t r) const {
    return {indices.data() + offsets[r], static_cast<std::size_t>(offsets[r + 1] - offsets[r])};
  }
};

// Adjacency of one topology, built once per request (topology never changes in the pipeline).
struct MeshTopology {
  Csr vertex_faces;                           // faces incident to each vertex
  Csr vertex_vertices;                        // 1-ring neighbours of each vertex (sorted)
  Csr face_faces;                             // N_V(f): faces sharing at least one vertex with f, f itself excluded
  Csr face_edge_faces;                        // N_E(f): faces sharing an edge with f
  std::vector<std::uint8_t> boundary_vertex;  // 1 where the vertex lies on an open edge

  static MeshTopology build(const Mesh& mesh);
  // vertex_faces, vertex_vertices and boundary_vertex only (face_faces and face_edge_faces stay
  // empty): for the vertex-ring filters and guards (windowed sinc, the volume restore), at a
  // fraction of the cost on million-face surfaces.
  static MeshTopology build_vertex_rings(const Mesh& mesh);
};

// Per-face geometry (conventions: docs/algorithms.md, "Mesh conventions").
Positions face_normals(const Mesh& mesh);  // unit; zero rows for degenerate faces
Eigen::VectorXd face_areas(const Mesh& mesh);
Positions face_centroids(const Mesh& mesh);
Positions vertex_normals(const Mesh& mesh);  // area-weighted, unit
double mean_edge_length(const Mesh& mesh);
double signed_volume(const Mesh& mesh);  // (1/6) Σ x_a·(x_b × x_c); > 0 when outward
double surface_area(const Mesh& mesh);

}  // namespace medmesh
