// Phantom shapes from exact or near-exact signed distance primitives (ellipsoid bound after
// Quilez, round cone, torus, planes) joined by polynomial smooth-min (k in mm per kind below).
#include "medmesh/synth/phantoms.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "medmesh/error.hpp"
#include "medmesh/synth/random.hpp"

namespace medmesh::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;

nlohmann::json mat_json(const Eigen::Matrix3d& m) {
  return {vec_json(m.row(0).transpose()), vec_json(m.row(1).transpose()), vec_json(m.row(2).transpose())};
}

// Polynomial smooth minimum: equals min(a, b) once |a - b| >= k, and lies at most k/4 below it.
double smooth_min(double a, double b, double k) {
  if (k <= 0.0) return std::min(a, b);
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

void grow(Box& box, const Vec3& lo, const Vec3& hi) {
  box.min = box.min.cwiseMin(lo);
  box.max = box.max.cwiseMax(hi);
}

Box empty_box() {
  const double inf = std::numeric_limits<double>::infinity();
  return {Vec3::Constant(inf), Vec3::Constant(-inf)};
}

// Low-frequency function on the unit sphere with |g| <= 1: a few random plane waves of the
// direction. Frequencies stay low (1-3 cycles per radian) so that A * g barely tilts the gradient.
struct SphericalWaves {
  std::vector<Vec3> directions;
  std::vector<double> frequencies, phases, weights;

  static SphericalWaves random(Rng& rng, int count, double min_frequency, double max_frequency) {
    SphericalWaves w;
    double total = 0.0;
    for (int i = 0; i < count; ++i) {
      w.directions.push_back(rng.unit_vector());
      w.frequencies.push_back(rng.uniform(min_frequency, max_frequency));
      w.phases.push_back(rng.uniform(0.0, 2.0 * kPi));
      w.weights.push_back(rng.uniform(0.5, 1.0));
      total += w.weights.back();
    }
    for (double& weight : w.weights) weight /= total;
    return w;
  }
  double operator()(const Vec3& unit) const {
    double g = 0.0;
    for (std::size_t i = 0; i < weights.size(); ++i)
      g += weights[i] * std::cos(frequencies[i] * directions[i].dot(unit) + phases[i]);
    return g;
  }
  nlohmann::json to_json() const {
    nlohmann::json j = nlohmann::json::array();
    for (std::size_t i = 0; i < weights.size(); ++i)
      j.push_back({{"direction", vec_json(directions[i])},
                   {"frequency", frequencies[i]},
                   {"phase", phases[i]},
                   {"weight", weights[i]}});
    return j;
  }
};

struct Ellipsoid {
  Vec3 centre;
  Eigen::Matrix3d rotation;  // columns: the semi-axis directions
  Vec3 radii;

  // Quilez's bound k0 (k0 - 1) / k1: exact on the surface, distance-like near it, right sign.
  double eval(const Vec3& p) const {
    const Vec3 q = rotation.transpose() * (p - centre);
    const double k0 = q.cwiseQuotient(radii).norm();
    const double k1 = q.cwiseQuotient(radii.cwiseProduct(radii)).norm();
    if (k1 < 1e-12) return -radii.minCoeff();
    return k0 * (k0 - 1.0) / k1;
  }
  Vec3 half_extent() const {  // of the axis-aligned box around the rotated ellipsoid
    Vec3 e;
    for (int i = 0; i < 3; ++i) e[i] = rotation.row(i).transpose().cwiseProduct(radii).norm();
    return e;
  }
  nlohmann::json to_json() const {
    return {{"centre", vec_json(centre)}, {"rotation", mat_json(rotation)}, {"radii", vec_json(radii)}};
  }
};

// ---- Organ-like blob -------------------------------------------------------------------------

class BlobPhantom final : public Phantom {
 public:
  explicit BlobPhantom(std::uint64_t seed) {
    Rng rng(seed);
    const Vec3 offset(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
    const Vec3 main_radii(rng.uniform(18.0, 30.0), rng.uniform(15.0, 26.0), rng.uniform(12.0, 22.0));
    lobes_.push_back({offset, rng.rotation(), main_radii});
    const int extra = rng.uniform_int(1, 3);
    for (int i = 0; i < extra; ++i) {
      const Vec3 centre = offset + rng.unit_vector() * rng.uniform(0.4, 0.75) * main_radii.maxCoeff();
      lobes_.push_back(
          {centre, rng.rotation(), Vec3(rng.uniform(9.0, 18.0), rng.uniform(8.0, 16.0), rng.uniform(7.0, 14.0))});
    }
    centre_ = offset;
    blend_ = rng.uniform(5.0, 8.0);
    amplitude_ = rng.uniform(1.0, 2.5);
    waves_ = SphericalWaves::random(rng, 4, 1.0, 3.0);
  }
  PhantomKind kind() const override { return PhantomKind::Blob; }
  double eval(const Vec3& p) const override {
    double f = lobes_[0].eval(p);
    for (std::size_t i = 1; i < lobes_.size(); ++i) f = smooth_min(f, lobes_[i].eval(p), blend_);
    const Vec3 d = p - centre_;
    const double r = d.norm();
    return r > 1e-9 ? f - amplitude_ * waves_(d / r) : f;
  }
  Box bounds() const override {
    Box box = empty_box();
    const double slack = amplitude_ + blend_ * 0.25 + 1.0;
    for (const auto& e : lobes_) {
      const Vec3 h = e.half_extent() + Vec3::Constant(slack);
      grow(box, e.centre - h, e.centre + h);
    }
    return box;
  }
  Vec3 interior_point() const override { return lobes_[0].centre; }
  nlohmann::json parameters() const override {
    nlohmann::json lobes = nlohmann::json::array();
    for (const auto& e : lobes_) lobes.push_back(e.to_json());
    return {{"lobes", lobes},
            {"blend_mm", blend_},
            {"perturbation_centre", vec_json(centre_)},
            {"perturbation_amplitude_mm", amplitude_},
            {"perturbation_waves", waves_.to_json()}};
  }

 private:
  std::vector<Ellipsoid> lobes_;
  Vec3 centre_;
  double blend_ = 0.0, amplitude_ = 0.0;
  SphericalWaves waves_;
};

// ---- Vessel tree -------------------------------------------------------------------------------

// Cone with spherical caps of radii r1 at a and r2 at b (exact distance).
struct RoundCone {
  Vec3 a, b;
  double r1, r2;
  int branch;

  double eval(const Vec3& p) const {
    const Vec3 ba = b - a;
    const double l2 = ba.squaredNorm();
    const double rr = r1 - r2;
    const double a2 = l2 - rr * rr;
    const Vec3 pa = p - a;
    const double y = pa.dot(ba);
    const double z = y - l2;
    const double x2 = (pa * l2 - ba * y).squaredNorm();
    const double y2 = y * y * l2;
    const double z2 = z * z * l2;
    const double k = (rr > 0 ? 1.0 : rr < 0 ? -1.0 : 0.0) * rr * rr * x2;
    // Which of the caps or the cone side is closest, decided without a square root.
    if ((z > 0 ? 1.0 : z < 0 ? -1.0 : 0.0) * a2 * z2 > k) return std::sqrt(x2 + z2) / l2 - r2;
    if ((y > 0 ? 1.0 : y < 0 ? -1.0 : 0.0) * a2 * y2 < k) return std::sqrt(x2 + y2) / l2 - r1;
    return (std::sqrt(x2 * a2 / l2) + y * rr) / l2 - r1;
  }
};

class VesselPhantom final : public Phantom {
 public:
  static constexpr double kMinRadius = 1.0;  // mm, tips of the terminal branches
  static constexpr double kBand = 2.0;       // mm beyond which f is clamped (cells without pieces)
  static constexpr double kCell = 4.0;       // mm, side of the culling grid cells
  static constexpr int kMaxBranches = 48;

  explicit VesselPhantom(std::uint64_t seed) {
    Rng rng(seed);
    const Vec3 start(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
    root_radius_ = rng.uniform(3.0, 4.5);
    blend_ = 0.8;
    grow_branch(rng, start, rng.unit_vector(), root_radius_, 0);
    build_cells();
  }
  PhantomKind kind() const override { return PhantomKind::Vessels; }

  double eval(const Vec3& p) const override {
    const Eigen::Vector3d rel = (p - origin_) / kCell;
    std::array<std::int64_t, 3> c{};
    for (int i = 0; i < 3; ++i) {
      c[i] = static_cast<std::int64_t>(std::floor(rel[i]));
      if (c[i] < 0 || c[i] >= cell_dims_[i]) return kBand;
    }
    const std::size_t cell = static_cast<std::size_t>(c[0] + cell_dims_[0] * (c[1] + cell_dims_[1] * c[2]));
    // Pieces of one branch join exactly (same radius at shared ends): plain min inside a branch,
    // smooth min across branches (in ascending branch order, so results do not depend on culling).
    double total = kBand, branch_min = kBand;
    int current = -1;
    for (std::int32_t i = cell_offsets_[cell]; i < cell_offsets_[cell + 1]; ++i) {
      const RoundCone& piece = pieces_[static_cast<std::size_t>(cell_pieces_[static_cast<std::size_t>(i)])];
      if (piece.branch != current) {
        if (current >= 0) total = smooth_min(total, branch_min, blend_);
        branch_min = kBand;
        current = piece.branch;
      }
      branch_min = std::min(branch_min, piece.eval(p));
    }
    if (current >= 0) total = smooth_min(total, branch_min, blend_);
    return std::min(total, kBand);
  }
  Box bounds() const override { return bounds_; }
  Vec3 interior_point() const override { return pieces_.front().a; }
  nlohmann::json parameters() const override {
    nlohmann::json pieces = nlohmann::json::array();
    double min_radius = root_radius_;
    for (const auto& piece : pieces_) {
      pieces.push_back({{"a", vec_json(piece.a)},
                        {"b", vec_json(piece.b)},
                        {"r1", piece.r1},
                        {"r2", piece.r2},
                        {"branch", piece.branch}});
      min_radius = std::min({min_radius, piece.r1, piece.r2});
    }
    return {{"root_radius_mm", root_radius_}, {"min_radius_mm", min_radius}, {"blend_mm", blend_},
            {"branches", branches_},          {"clamp_band_mm", kBand},      {"pieces", pieces}};
  }

 private:
  // One branch: a polyline of three slightly bent pieces tapering linearly; it forks in two
  // (radii 0.6-0.9 of its end, around Murray's 2^(-1/3)) until the tips would fall below kMinRadius.
  void grow_branch(Rng& rng, Vec3 point, Vec3 direction, double radius, int depth) {
    const int branch = branches_++;
    const double length = std::clamp(radius * rng.uniform(5.0, 8.0), 8.0, 24.0);
    const bool terminal = radius < 1.4 || depth >= 7 || branches_ + 2 > kMaxBranches;
    const double end_radius = terminal ? kMinRadius : radius * rng.uniform(0.9, 0.97);
    constexpr int kPieces = 3;
    for (int s = 0; s < kPieces; ++s) {
      const Vec3 bend = rng.unit_vector() * 0.18;
      direction = (direction + bend - direction.dot(bend) * direction).normalized();
      const Vec3 next = point + direction * (length / kPieces);
      const double r_next = radius + (end_radius - radius) * (s + 1.0) / kPieces;
      const double r_here = radius + (end_radius - radius) * s / kPieces;
      pieces_.push_back({point, next, r_here, r_next, branch});
      point = next;
    }
    if (terminal) return;
    Vec3 side = direction.cross(rng.unit_vector());
    if (side.norm() < 1e-6) side = direction.unitOrthogonal();
    side.normalize();
    const double angle1 = rng.uniform(20.0, 45.0) * kPi / 180.0;
    const double angle2 = rng.uniform(30.0, 60.0) * kPi / 180.0;
    const Vec3 d1 = (std::cos(angle1) * direction + std::sin(angle1) * side).normalized();
    const Vec3 d2 = (std::cos(angle2) * direction - std::sin(angle2) * side).normalized();
    const double r1 = std::max(kMinRadius, end_radius * rng.uniform(0.78, 0.9));
    const double r2 = std::max(kMinRadius, end_radius * rng.uniform(0.6, 0.8));
    grow_branch(rng, point, d1, r1, depth + 1);
    grow_branch(rng, point, d2, r2, depth + 1);
  }

  // Cell lists of the pieces whose bounding box, grown by the clamp band and the blend, meets
  // the cell: elsewhere f >= kBand, so clamping there changes nothing near the surface.
  void build_cells() {
    bounds_ = empty_box();
    std::vector<Box> piece_boxes;
    for (const auto& piece : pieces_) {
      const double r = std::max(piece.r1, piece.r2);
      const Vec3 lo = piece.a.cwiseMin(piece.b) - Vec3::Constant(r);
      const Vec3 hi = piece.a.cwiseMax(piece.b) + Vec3::Constant(r);
      grow(bounds_, lo - Vec3::Constant(blend_ * 0.25), hi + Vec3::Constant(blend_ * 0.25));
      piece_boxes.push_back({lo - Vec3::Constant(kBand + blend_), hi + Vec3::Constant(kBand + blend_)});
    }
    origin_ = bounds_.min - Vec3::Constant(kBand + blend_ + kCell);
    for (int i = 0; i < 3; ++i)
      cell_dims_[i] =
          static_cast<std::int64_t>(std::ceil((bounds_.max[i] - origin_[i] + kBand + blend_ + kCell) / kCell));
    const std::size_t num_cells = static_cast<std::size_t>(cell_dims_[0] * cell_dims_[1] * cell_dims_[2]);
    std::vector<std::vector<std::int32_t>> lists(num_cells);
    for (std::size_t p = 0; p < pieces_.size(); ++p) {
      std::array<std::int64_t, 3> lo{}, hi{};
      for (int i = 0; i < 3; ++i) {
        lo[i] = static_cast<std::int64_t>(std::floor((piece_boxes[p].min[i] - origin_[i]) / kCell));
        hi[i] = static_cast<std::int64_t>(std::floor((piece_boxes[p].max[i] - origin_[i]) / kCell));
      }
      for (std::int64_t z = lo[2]; z <= hi[2]; ++z)
        for (std::int64_t y = lo[1]; y <= hi[1]; ++y)
          for (std::int64_t x = lo[0]; x <= hi[0]; ++x)
            lists[static_cast<std::size_t>(x + cell_dims_[0] * (y + cell_dims_[1] * z))].push_back(
                static_cast<std::int32_t>(p));
    }
    cell_offsets_.assign(num_cells + 1, 0);
    for (std::size_t c = 0; c < num_cells; ++c)
      cell_offsets_[c + 1] = cell_offsets_[c] + static_cast<std::int32_t>(lists[c].size());
    for (const auto& list : lists) cell_pieces_.insert(cell_pieces_.end(), list.begin(), list.end());
  }

  std::vector<RoundCone> pieces_;  // ascending branch id (depth-first order)
  int branches_ = 0;
  double root_radius_ = 0.0, blend_ = 0.0;
  Box bounds_;
  Vec3 origin_ = Vec3::Zero();
  std::array<std::int64_t, 3> cell_dims_{0, 0, 0};
  std::vector<std::int32_t> cell_offsets_, cell_pieces_;
};

// ---- Bone --------------------------------------------------------------------------------------

// Shaft along local z: a cylinder intersected with two half-spaces whose planes meet in a real
// longitudinal ridge (interior angle 100-120 deg) and cut by an oblique end plane (sharp rim);
// the other end joins an ellipsoidal epiphysis smoothly. Intersections are max(): exact creases.
class BonePhantom final : public Phantom {
 public:
  explicit BonePhantom(std::uint64_t seed) {
    Rng rng(seed);
    centre_ = Vec3(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
    radius_ = rng.uniform(7.0, 11.0);
    length_ = rng.uniform(40.0, 60.0);
    const double azimuth = rng.uniform(0.0, 2.0 * kPi);
    half_angle_ = rng.uniform(30.0, 40.0) * kPi / 180.0;
    const double offset = rng.uniform(0.6, 0.8) * radius_ * std::cos(half_angle_);
    for (double sign : {1.0, -1.0}) {
      const double a = azimuth + sign * half_angle_;
      planes_.push_back({Vec3(std::cos(a), std::sin(a), 0.0), offset});
    }
    const double tilt = rng.uniform(10.0, 25.0) * kPi / 180.0;
    const double tilt_azimuth = rng.uniform(0.0, 2.0 * kPi);
    const Vec3 end_normal =
        Vec3(std::sin(tilt) * std::cos(tilt_azimuth), std::sin(tilt) * std::sin(tilt_azimuth), -std::cos(tilt));
    planes_.push_back({end_normal, end_normal.dot(Vec3(0, 0, -0.5 * length_))});
    tilt_ = tilt;
    epiphysis_ = {
        Vec3(0, 0, 0.5 * length_), Eigen::AngleAxisd(rng.uniform(0.0, 2.0 * kPi), Vec3::UnitZ()).toRotationMatrix(),
        Vec3(rng.uniform(1.4, 1.7) * radius_, rng.uniform(1.2, 1.4) * radius_, rng.uniform(1.0, 1.2) * radius_)};
    blend_ = 4.0;
  }
  PhantomKind kind() const override { return PhantomKind::Bone; }
  double eval(const Vec3& world) const override {
    const Vec3 p = world - centre_;
    double shaft = std::max(std::hypot(p.x(), p.y()) - radius_, p.z() - 0.5 * length_);
    for (const auto& plane : planes_) shaft = std::max(shaft, plane.normal.dot(p) - plane.offset);
    return smooth_min(shaft, epiphysis_.eval(p), blend_);
  }
  Box bounds() const override {
    const Vec3 h = epiphysis_.half_extent();
    const double lateral = std::max({radius_, h.x(), h.y()}) + blend_ * 0.25 + 1.0;
    const double bottom = 0.5 * length_ + radius_ * std::tan(tilt_) + 1.0;
    const double top = 0.5 * length_ + h.z() + blend_ * 0.25 + 1.0;
    return {centre_ + Vec3(-lateral, -lateral, -bottom), centre_ + Vec3(lateral, lateral, top)};
  }
  Vec3 interior_point() const override { return centre_; }
  nlohmann::json parameters() const override {
    nlohmann::json planes = nlohmann::json::array();
    for (const auto& plane : planes_) planes.push_back({{"normal", vec_json(plane.normal)}, {"offset", plane.offset}});
    return {{"centre", vec_json(centre_)},
            {"shaft_radius_mm", radius_},
            {"shaft_length_mm", length_},
            {"ridge_interior_angle_deg", 180.0 - 2.0 * half_angle_ * 180.0 / kPi},
            {"end_tilt_deg", tilt_ * 180.0 / kPi},
            {"planes_local", planes},
            {"epiphysis_local", epiphysis_.to_json()},
            {"blend_mm", blend_}};
  }

 private:
  struct Plane {
    Vec3 normal;  // outward, unit
    double offset;
  };
  Vec3 centre_;
  double radius_ = 0.0, length_ = 0.0, half_angle_ = 0.0, tilt_ = 0.0, blend_ = 0.0;
  std::vector<Plane> planes_;
  Ellipsoid epiphysis_;
};

// ---- Thin sheet --------------------------------------------------------------------------------

// Shell of thickness t around a spherical cap (half-angle alpha about +z) whose radius varies
// slowly with direction: f = distance to the cap surface (rim circle beyond alpha) - t/2.
class SheetPhantom final : public Phantom {
 public:
  explicit SheetPhantom(std::uint64_t seed) {
    Rng rng(seed);
    const Vec3 offset(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
    sphere_radius_ = rng.uniform(25.0, 40.0);
    centre_ = offset - Vec3(0, 0, sphere_radius_);
    half_angle_ = rng.uniform(35.0, 60.0) * kPi / 180.0;
    thickness_ = rng.uniform(1.5, 3.0);
    amplitude_ = rng.uniform(1.0, 2.5);
    waves_ = SphericalWaves::random(rng, 3, 1.5, 3.0);
  }
  PhantomKind kind() const override { return PhantomKind::Sheet; }
  double eval(const Vec3& p) const override {
    const Vec3 d = p - centre_;
    const double rho = d.norm();
    if (rho < 1e-9) return radius_at(Vec3::UnitZ()) - 0.5 * thickness_;
    const Vec3 u = d / rho;
    if (u.z() >= std::cos(half_angle_)) return std::abs(rho - radius_at(u)) - 0.5 * thickness_;
    Vec3 across(d.x(), d.y(), 0.0);
    across = across.norm() > 1e-9 ? across.normalized() : Vec3::UnitX();
    const Vec3 rim_dir = std::cos(half_angle_) * Vec3::UnitZ() + std::sin(half_angle_) * across;
    return (p - (centre_ + radius_at(rim_dir) * rim_dir)).norm() - 0.5 * thickness_;
  }
  Box bounds() const override {
    const double outer = sphere_radius_ + amplitude_ + thickness_;
    const double inner = sphere_radius_ - amplitude_ - thickness_;
    const double lateral = outer * std::sin(half_angle_) + thickness_;
    return {centre_ + Vec3(-lateral, -lateral, inner * std::cos(half_angle_) - thickness_),
            centre_ + Vec3(lateral, lateral, outer)};
  }
  Vec3 interior_point() const override { return centre_ + radius_at(Vec3::UnitZ()) * Vec3::UnitZ(); }
  nlohmann::json parameters() const override {
    return {{"sphere_centre", vec_json(centre_)},
            {"sphere_radius_mm", sphere_radius_},
            {"cap_half_angle_deg", half_angle_ * 180.0 / kPi},
            {"thickness_mm", thickness_},
            {"radius_perturbation_mm", amplitude_},
            {"perturbation_waves", waves_.to_json()}};
  }

 private:
  double radius_at(const Vec3& unit) const { return sphere_radius_ + amplitude_ * waves_(unit); }
  Vec3 centre_;
  double sphere_radius_ = 0.0, half_angle_ = 0.0, thickness_ = 0.0, amplitude_ = 0.0;
  SphericalWaves waves_;
};

// ---- Torus and sphere (exact distances and volumes) ----------------------------------------------

class TorusPhantom final : public Phantom {
 public:
  explicit TorusPhantom(std::uint64_t seed) {
    Rng rng(seed);
    centre_ = Vec3(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
    major_ = rng.uniform(14.0, 24.0);
    minor_ = rng.uniform(4.0, std::min(8.0, 0.45 * major_));
  }
  PhantomKind kind() const override { return PhantomKind::Torus; }
  double eval(const Vec3& world) const override {
    const Vec3 p = world - centre_;
    return std::hypot(std::hypot(p.x(), p.y()) - major_, p.z()) - minor_;
  }
  Box bounds() const override {
    const Vec3 h(major_ + minor_ + 0.5, major_ + minor_ + 0.5, minor_ + 0.5);
    return {centre_ - h, centre_ + h};
  }
  Vec3 interior_point() const override { return centre_ + Vec3(major_, 0, 0); }
  nlohmann::json parameters() const override {
    return {{"centre", vec_json(centre_)},
            {"axis", vec_json(Vec3::UnitZ())},
            {"major_radius_mm", major_},
            {"minor_radius_mm", minor_}};
  }
  std::optional<double> analytic_volume() const override { return 2.0 * kPi * kPi * major_ * minor_ * minor_; }

 private:
  Vec3 centre_;
  double major_ = 0.0, minor_ = 0.0;
};

class SpherePhantom final : public Phantom {
 public:
  explicit SpherePhantom(std::uint64_t seed) {
    Rng rng(seed);
    centre_ = Vec3(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
    radius_ = rng.uniform(10.0, 30.0);
  }
  PhantomKind kind() const override { return PhantomKind::Sphere; }
  double eval(const Vec3& p) const override { return (p - centre_).norm() - radius_; }
  Box bounds() const override {
    const Vec3 h = Vec3::Constant(radius_ + 0.5);
    return {centre_ - h, centre_ + h};
  }
  Vec3 interior_point() const override { return centre_; }
  nlohmann::json parameters() const override { return {{"centre", vec_json(centre_)}, {"radius_mm", radius_}}; }
  std::optional<double> analytic_volume() const override { return 4.0 / 3.0 * kPi * radius_ * radius_ * radius_; }

 private:
  Vec3 centre_;
  double radius_ = 0.0;
};

class RotatedPhantom final : public Phantom {
 public:
  RotatedPhantom(std::unique_ptr<Phantom> inner, const Eigen::Matrix3d& rotation)
      : inner_(std::move(inner)), rotation_(rotation) {
    const Box b = inner_->bounds();
    pivot_ = 0.5 * (b.min + b.max);
    bounds_ = empty_box();
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3 c((corner & 1) ? b.max.x() : b.min.x(), (corner & 2) ? b.max.y() : b.min.y(),
                   (corner & 4) ? b.max.z() : b.min.z());
      const Vec3 r = rotation_ * (c - pivot_) + pivot_;
      grow(bounds_, r, r);
    }
  }
  PhantomKind kind() const override { return inner_->kind(); }
  double eval(const Vec3& p) const override { return inner_->eval(rotation_.transpose() * (p - pivot_) + pivot_); }
  Box bounds() const override { return bounds_; }
  Vec3 interior_point() const override { return rotation_ * (inner_->interior_point() - pivot_) + pivot_; }
  nlohmann::json parameters() const override {
    nlohmann::json j = inner_->parameters();
    j["rotation"] = mat_json(rotation_);
    j["rotation_pivot"] = vec_json(pivot_);
    return j;
  }
  std::optional<double> analytic_volume() const override { return inner_->analytic_volume(); }

 private:
  std::unique_ptr<Phantom> inner_;
  Eigen::Matrix3d rotation_;
  Vec3 pivot_;
  Box bounds_;
};

constexpr std::array<std::pair<PhantomKind, const char*>, 6> kKindNames{{{PhantomKind::Blob, "blob"},
                                                                         {PhantomKind::Vessels, "vessels"},
                                                                         {PhantomKind::Bone, "bone"},
                                                                         {PhantomKind::Sheet, "sheet"},
                                                                         {PhantomKind::Torus, "torus"},
                                                                         {PhantomKind::Sphere, "sphere"}}};

}  // namespace

nlohmann::json vec_json(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

const char* to_string(PhantomKind kind) noexcept {
  for (const auto& [k, name] : kKindNames)
    if (k == kind) return name;
  return "unknown";
}

PhantomKind parse_phantom_kind(const std::string& name) {
  for (const auto& [k, known] : kKindNames)
    if (name == known) return k;
  throw Error(ErrorKind::InvalidArgument,
              "unknown phantom kind '" + name + "' (expected blob, vessels, bone, sheet, torus or sphere)");
}

const std::vector<PhantomKind>& default_phantom_kinds() {
  static const std::vector<PhantomKind> kinds{PhantomKind::Blob, PhantomKind::Vessels, PhantomKind::Bone,
                                              PhantomKind::Sheet, PhantomKind::Torus};
  return kinds;
}

std::unique_ptr<Phantom> make_phantom(PhantomKind kind, std::uint64_t seed) {
  switch (kind) {
    case PhantomKind::Blob: return std::make_unique<BlobPhantom>(seed);
    case PhantomKind::Vessels: return std::make_unique<VesselPhantom>(seed);
    case PhantomKind::Bone: return std::make_unique<BonePhantom>(seed);
    case PhantomKind::Sheet: return std::make_unique<SheetPhantom>(seed);
    case PhantomKind::Torus: return std::make_unique<TorusPhantom>(seed);
    case PhantomKind::Sphere: return std::make_unique<SpherePhantom>(seed);
  }
  throw Error(ErrorKind::InvalidArgument, "unknown phantom kind");
}

std::unique_ptr<Phantom> rotate_phantom(std::unique_ptr<Phantom> phantom, const Eigen::Matrix3d& rotation) {
  if (!phantom) throw Error(ErrorKind::InvalidArgument, "rotate_phantom: no phantom");
  if (!(rotation * rotation.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-9) || rotation.determinant() < 0)
    throw Error(ErrorKind::InvalidArgument, "rotate_phantom: matrix is not a rotation");
  return std::make_unique<RotatedPhantom>(std::move(phantom), rotation);
}

Vec3 phantom_gradient(const Phantom& phantom, const Vec3& p, double h) {
  Vec3 g;
  for (int i = 0; i < 3; ++i) {
    Vec3 step = Vec3::Zero();
    step[i] = h;
    g[i] = (phantom.eval(p + step) - phantom.eval(p - step)) / (2.0 * h);
  }
  return g;
}

}  // namespace medmesh::synth
