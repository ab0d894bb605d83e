#pragma once
// Analytic anatomy-like phantoms for training and test pairs (docs/algorithms.md, "Training pairs and
// phantoms"): implicit functions in world mm, f < 0 inside, signed-distance-like near the surface, randomised
// by a seed.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "medmesh/mesh.hpp"

namespace medmesh::synth {

enum class PhantomKind {
  Blob,     // organ: smooth union of ellipsoids with a low-frequency radial perturbation
  Vessels,  // branching tree of tapered capsules, radii from ~4 mm down to ~1 mm
  Bone,     // cylindrical shaft cut by planes (sharp ridge and rim) joined to an epiphysis
  Sheet,    // curved shell 1.5-3 mm thick with a rounded rim
  Torus,
  Sphere  // exact answer for error-floor checks; not in the default mix
};

const char* to_string(PhantomKind kind) noexcept;
// Throws Error(InvalidArgument) naming the accepted kinds.
PhantomKind parse_phantom_kind(const std::string& name);
// The anatomy-like kinds used when none are asked for (Sphere excluded).
const std::vector<PhantomKind>& default_phantom_kinds();

struct Box {
  Vec3 min = Vec3::Zero();
  Vec3 max = Vec3::Zero();
};

class Phantom {
 public:
  virtual ~Phantom() = default;
  virtual PhantomKind kind() const = 0;
  // Implicit function at world point p (mm): negative inside, |f| ≈ distance near the surface.
  virtual double eval(const Vec3& p) const = 0;
  // Contains the whole inside region.
  virtual Box bounds() const = 0;
  // A point inside, at the deepest place the construction knows.
  virtual Vec3 interior_point() const = 0;
  // Everything that defines the shape, for meta.json.
  virtual nlohmann::json parameters() const = 0;
  virtual std::optional<double> analytic_volume() const { return std::nullopt; }
};

std::unique_ptr<Phantom> make_phantom(PhantomKind kind, std::uint64_t seed);

// The phantom rigidly rotated about the centre of its bounding box (so that a fixed slice axis
// becomes oblique to the anatomy); bounds grow to the rotated box.
std::unique_ptr<Phantom> rotate_phantom(std::unique_ptr<Phantom> phantom, const Eigen::Matrix3d& rotation);

// [x, y, z], the form points and directions take in phantom and pair descriptions.
nlohmann::json vec_json(const Vec3& v);

// Gradient of f by central differences (step h mm); points outward on the surface.
Vec3 phantom_gradient(const Phantom& phantom, const Vec3& p, double h = 1e-3);

}  // namespace medmesh::synth
