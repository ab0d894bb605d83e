// Self-intersection count (docs/algorithms.md, "Metrics") via CGAL PMP::self_intersections (box
// intersection plus exact triangle-triangle predicates, Epick kernel); capped by SelfIntersectionParams.
#include "medmesh/metrics/self_intersections.hpp"

#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <boost/function_output_iterator.hpp>

#include "medmesh/error.hpp"

namespace medmesh::metrics {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
}  // namespace

SelfIntersectionReport self_intersections(const Mesh& mesh, const SelfIntersectionParams& params) {
  SelfIntersectionReport report;
  if (mesh.num_faces() > params.max_faces) {
    report.skipped = true;
    return report;
  }
  SurfaceMesh sm;
  sm.reserve(static_cast<SurfaceMesh::size_type>(mesh.num_vertices()),
             static_cast<SurfaceMesh::size_type>(3 * mesh.num_faces() / 2),
             static_cast<SurfaceMesh::size_type>(mesh.num_faces()));
  std::vector<SurfaceMesh::Vertex_index> vertex(mesh.num_vertices());
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    vertex[v] = sm.add_vertex(Kernel::Point_3(mesh.vertices(v, 0), mesh.vertices(v, 1), mesh.vertices(v, 2)));
  const auto nv = mesh.vertices.rows();
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const auto a = mesh.faces(f, 0), b = mesh.faces(f, 1), c = mesh.faces(f, 2);
    if (a < 0 || b < 0 || c < 0 || a >= nv || b >= nv || c >= nv)
      throw Error(ErrorKind::InvalidInput, "face " + std::to_string(f) + " refers to a missing vertex");
    // add_face refuses faces that would make an edge or vertex non-manifold (or repeat a corner).
    if (sm.add_face(vertex[a], vertex[b], vertex[c]) == SurfaceMesh::null_face()) ++report.faces_not_tested;
  }
  if (params.max_pairs == 0) {
    report.capped = true;
    return report;
  }
  std::size_t pairs = 0;
  auto count = boost::make_function_output_iterator(
      [&pairs](const std::pair<SurfaceMesh::Face_index, SurfaceMesh::Face_index>&) { ++pairs; });
  CGAL::Polygon_mesh_processing::self_intersections(sm, count,
                                                    CGAL::parameters::maximum_number(static_cast<unsigned int>(
                                                        std::min<std::size_t>(params.max_pairs, 0xffffffffu))));
  report.pairs = pairs;
  report.capped = pairs >= params.max_pairs;
  return report;
}

}  // namespace medmesh::metrics
