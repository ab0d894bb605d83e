#include "medmesh/cascade/ufnd_descriptor.hpp"

#include <utility>

#include <Eigen/Eigenvalues>

#include "medmesh/error.hpp"
#include "medmesh/filters/filter_progress.hpp"
#include "medmesh/filters/unilateral_normal_filter.hpp"
#include "medmesh/parallel.hpp"

namespace medmesh::cascade {
namespace {

using Mat3 = Eigen::Matrix3d;

// A unit vector perpendicular to e1 from the voted-normal tensor of the face's neighbourhood (GCN-Denoiser's
// element-based voting; docs/algorithms.md, "uFND descriptor"): the eigenvector of the second-largest
// eigenvalue.
Vec3 tensor_second_axis(std::size_t face, const Positions& centroids, const Positions& normals,
                        const Eigen::VectorXd& areas, const MeshTopology& topo, double falloff, const Vec3& e1) {
  const Vec3 ci = centroids.row(face);
  Mat3 tensor = Mat3::Zero();
  double area_max = areas(static_cast<Eigen::Index>(face));
  for (const auto j : topo.face_faces.row(face)) area_max = std::max(area_max, areas(j));
  if (area_max <= 0.0) area_max = 1.0;
  for (const auto j : topo.face_faces.row(face)) {
    const Vec3 d = Vec3(centroids.row(j)) - ci;
    const Vec3 nj = normals.row(j);
    const Vec3 w = (d.cross(nj)).cross(d);
    const double wn = w.norm();
    const Vec3 voted = wn > 0.0 ? Vec3(2.0 * nj.dot(w / wn) * (w / wn) - nj) : nj;
    tensor += (areas(j) / area_max) * std::exp(-d.norm() / falloff) * voted * voted.transpose();
  }
  // Remove e1 so the answer is perpendicular to it even where the tensor is nearly isotropic.
  const Mat3 projector = Mat3::Identity() - e1 * e1.transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(projector * tensor * projector);
  Vec3 e2 = eig.eigenvectors().col(2);  // largest eigenvalue within the plane ⟂ e1
  e2 = projector * e2;
  const double len = e2.norm();
  if (len < 1e-9) {  // no structure at all: any perpendicular
    e2 = std::abs(e1.x()) < 0.9 ? Vec3(e1.cross(Vec3::UnitX())) : Vec3(e1.cross(Vec3::UnitY()));
    return e2.normalized();
  }
  e2 /= len;
  // An eigenvector's sign is arbitrary: point e2 where the neighbours' normals lean (then where they lie).
  double lean = 0.0, offset = 0.0;
  for (const auto j : topo.face_faces.row(face)) {
    lean += areas(j) * e2.dot(Vec3(normals.row(j)));
    offset += areas(j) * e2.dot(Vec3(centroids.row(j)) - ci);
  }
  return (std::abs(lean) > 1e-12 ? lean : offset) < 0.0 ? Vec3(-e2) : e2;
}

}  // namespace

UfndInputs::UfndInputs(const Mesh& mesh, const MeshTopology& topo, const Positions& face_normals,
                       const UfndParams& params, const std::optional<Vec3>& slice_direction, const Progress& progress)
    : topo_(topo), face_normals_(face_normals), params_(params) {
  if (face_normals.rows() != static_cast<Eigen::Index>(mesh.num_faces()))
    throw Error(ErrorKind::InvalidArgument, "uFND: one normal per face is needed");
  if (params.thresholds.empty() && !params.include_raw)
    throw Error(ErrorKind::InvalidArgument, "uFND: no components (no thresholds and no raw normal)");
  if (params.iterations < 1) throw Error(ErrorKind::InvalidArgument, "uFND: iterations must be at least 1");
  if (params.frame == DescriptorFrame::SliceAware) {
    if (!slice_direction || slice_direction->norm() == 0.0)
      throw Error(ErrorKind::InvalidArgument, "uFND: the slice-aware frame needs a slice direction");
    slice_ = slice_direction->normalized();
  }
  bank_ = filters::unilateral_normal_filter_bank(face_normals, topo, params.thresholds, params.iterations,
                                                 filters::sub_progress(progress, 0.0, 0.9), "uFND");
  centroids_ = face_centroids(mesh);
  areas_ = face_areas(mesh);
  falloff_ = std::max(params.frame_radius_edges * mean_edge_length(mesh), 1e-12);
}

const Positions& UfndInputs::component(int k) const {
  if (params_.include_raw) return k == 0 ? face_normals_ : bank_[static_cast<std::size_t>(k - 1)];
  return bank_[static_cast<std::size_t>(k)];
}

void UfndInputs::describe(std::size_t first, std::size_t count, UfndDescriptors& out) const {
  const int components = params_.dims() / 3;
  out.features.resize(static_cast<Eigen::Index>(count), 3 * components);
  out.frames.resize(static_cast<Eigen::Index>(count), 9);
  parallel_for(count, [&](std::size_t i) {
    const std::size_t f = first + i;
    const auto row = static_cast<Eigen::Index>(f);
    const Vec3 ni = face_normals_.row(row);
    Vec3 mean = Vec3::Zero();
    for (int k = 0; k < components; ++k) mean += Vec3(component(k).row(row));
    Vec3 e1 = mean.norm() > 1e-12 ? Vec3(mean.normalized()) : ni;
    if (e1.dot(ni) < 0.0) e1 = -e1;
    Vec3 e2;
    const double along = slice_.dot(e1);
    if (params_.frame == DescriptorFrame::SliceAware && std::abs(along) < 0.99) {
      // d and −d give the same frame: the in-plane axis is taken on the side the facet faces.
      const Vec3 d = along < 0.0 ? Vec3(-slice_) : slice_;
      e2 = (d - d.dot(e1) * e1).normalized();
    } else {
      e2 = tensor_second_axis(f, centroids_, face_normals_, areas_, topo_, falloff_, e1);
    }
    const Vec3 e3 = e1.cross(e2);
    auto frame = out.frames.row(static_cast<Eigen::Index>(i));
    for (int c = 0; c < 3; ++c) {
      frame(c * 3 + 0) = static_cast<float>(e1(c));
      frame(c * 3 + 1) = static_cast<float>(e2(c));
      frame(c * 3 + 2) = static_cast<float>(e3(c));
    }
    auto features = out.features.row(static_cast<Eigen::Index>(i));
    for (int k = 0; k < components; ++k) {
      const Vec3 s = component(k).row(row);
      features(3 * k + 0) = static_cast<float>(e1.dot(s));
      features(3 * k + 1) = static_cast<float>(e2.dot(s));
      features(3 * k + 2) = static_cast<float>(e3.dot(s));
    }
  });
}

UfndDescriptors ufnd_descriptors(const Mesh& mesh, const MeshTopology& topo, const Positions& face_normals,
                                 const UfndParams& params, const std::optional<Vec3>& slice_direction,
                                 const Progress& progress) {
  const UfndInputs inputs(mesh, topo, face_normals, params, slice_direction, progress);
  UfndDescriptors out;
  inputs.describe(0, mesh.num_faces(), out);
  progress.report("uFND", 1.0);
  return out;
}

regression::Samples to_frame(const Frames& frames, const Positions& world_normals) {
  regression::Samples out(world_normals.rows(), 3);
  parallel_for(static_cast<std::size_t>(world_normals.rows()), [&](std::size_t f) {
    const auto row = static_cast<Eigen::Index>(f);
    const Eigen::Matrix<float, 3, 3, Eigen::RowMajor> r(frames.row(row).data());
    out.row(row) = (r.transpose() * world_normals.row(row).transpose().cast<float>()).transpose();
  });
  return out;
}

Positions from_frame(const Frames& frames, const regression::Samples& frame_normals) {
  Positions out(frame_normals.rows(), 3);
  parallel_for(static_cast<std::size_t>(frame_normals.rows()), [&](std::size_t f) {
    const auto row = static_cast<Eigen::Index>(f);
    const Eigen::Matrix<float, 3, 3, Eigen::RowMajor> r(frames.row(row).data());
    out.row(row) = (r * frame_normals.row(row).transpose()).transpose().cast<double>();
  });
  return out;
}

}  // namespace medmesh::cascade
