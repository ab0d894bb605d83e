// Flipped-face count (docs/algorithms.md, "Metrics"): n_f(result)·n_f(input) < 0 for filters that keep
// connectivity (what the vertex update, eq. 14, must avoid after every iteration).
#include "medmesh/metrics/flipped_faces.hpp"

#include "medmesh/error.hpp"

namespace medmesh::metrics {

std::size_t count_flipped_faces(const Mesh& result, const Mesh& input) {
  if (result.faces.rows() != input.faces.rows() || result.faces != input.faces)
    throw Error(ErrorKind::InvalidArgument,
                "flipped faces need a result with the input's connectivity (same face array)");
  const Positions n = face_normals(result);
  const Positions n_input = face_normals(input);
  std::size_t flipped = 0;
  for (Eigen::Index f = 0; f < n.rows(); ++f) flipped += n.row(f).dot(n_input.row(f)) < 0;
  return flipped;
}

}  // namespace medmesh::metrics
