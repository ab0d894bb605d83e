// Quadric decimation (Garland & Heckbert 1997, "Surface simplification using quadric error
// metrics"): OpenMesh's DecimaterT with ModQuadricT as the priority and bound (squared distance,
// summed over each vertex's planes) and ModNormalFlippingT against folded faces.
#include "medmesh/topology/decimate.hpp"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <string>
#include <vector>

#include "medmesh/error.hpp"

namespace medmesh::topology {
namespace {

struct DecimationTraits : OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<DecimationTraits>;

}  // namespace

DecimateReport decimate_mesh(Mesh& mesh, const DecimateParams& params, const Progress& progress) {
  DecimateReport report;
  report.faces_before = mesh.num_faces();
  if (params.target_faces < 4 || params.target_faces > mesh.num_faces())
    throw Error(ErrorKind::InvalidArgument, "decimation target of " + std::to_string(params.target_faces) +
                                                " faces must be in [4, " + std::to_string(mesh.num_faces()) + "]");
  if (!(params.max_error_mm > 0)) throw Error(ErrorKind::InvalidArgument, "decimation error bound must be positive");
  progress.report("decimate", 0.0);

  OMesh om;
  std::vector<OMesh::VertexHandle> handles(mesh.num_vertices());
  for (std::size_t i = 0; i < mesh.num_vertices(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    handles[i] = om.add_vertex(OMesh::Point(mesh.vertices(r, 0), mesh.vertices(r, 1), mesh.vertices(r, 2)));
  }
  std::size_t rejected = 0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const auto fh = om.add_face(handles[mesh.faces(f, 0)], handles[mesh.faces(f, 1)], handles[mesh.faces(f, 2)]);
    if (!fh.is_valid()) ++rejected;
  }
  if (rejected > 0)
    throw Error(ErrorKind::Unusable, "cannot decimate: " + std::to_string(rejected) +
                                         " faces are non-manifold (an edge or vertex shared inconsistently)");

  om.request_vertex_status();
  om.request_edge_status();
  om.request_face_status();
  om.request_face_normals();
  om.update_face_normals();
  OpenMesh::Decimater::DecimaterT<OMesh> decimater(om);
  OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<OMesh>::Handle flipping;
  decimater.add(quadric);
  decimater.add(flipping);
  decimater.module(quadric).set_max_err(params.max_error_mm * params.max_error_mm);
  decimater.module(flipping).set_max_normal_deviation(params.max_normal_deviation_deg);
  if (!decimater.initialize()) throw Error(ErrorKind::Internal, "OpenMesh decimater failed to initialise");
  decimater.decimate_to_faces(0, params.target_faces);
  om.garbage_collection();

  Mesh out;
  out.frame = mesh.frame;
  out.slice_direction = mesh.slice_direction;
  out.vertices.resize(static_cast<Eigen::Index>(om.n_vertices()), 3);
  for (const auto vh : om.vertices()) {
    const auto& p = om.point(vh);
    out.vertices.row(vh.idx()) << p[0], p[1], p[2];
  }
  out.faces.resize(static_cast<Eigen::Index>(om.n_faces()), 3);
  for (const auto fh : om.faces()) {
    int k = 0;
    for (const auto vh : om.fv_range(fh)) out.faces(fh.idx(), k++) = vh.idx();
  }
  mesh = std::move(out);
  report.faces_after = mesh.num_faces();
  report.vertices_after = mesh.num_vertices();
  report.reached_target = report.faces_after <= params.target_faces;
  progress.report("decimate", 1.0);
  return report;
}

}  // namespace medmesh::topology
