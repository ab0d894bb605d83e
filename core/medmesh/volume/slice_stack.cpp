// SliceStack (slice_stack.hpp): the kept slices' exact 2-D signed distances (distance_transform.cpp),
// domes, spline coefficients and, for the slice prior, window means; sampling is linear, cubic
// (PCHIP or Catmull-Rom) or the natural spline along the slice axis, plus the prior's correction.
#include "medmesh/volume/slice_stack.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include "medmesh/error.hpp"
#include "medmesh/parallel.hpp"
#include "medmesh/volume/distance_transform.hpp"

namespace medmesh::volume {
namespace {

// Per pixel, the mean of `d` over the (2 radius + 1)² window around it (cut at the plane's border),
// minus d there: by a summed-area table, so the cost does not grow with the window.
std::vector<float> window_mean_offset(const std::vector<float>& d, std::int64_t na, std::int64_t nb,
                                      std::int64_t radius) {
  std::vector<double> sums(static_cast<std::size_t>((na + 1) * (nb + 1)), 0.0);
  const auto at = [&](std::int64_t u, std::int64_t v) -> double& {
    return sums[static_cast<std::size_t>(u + (na + 1) * v)];
  };
  for (std::int64_t v = 0; v < nb; ++v)
    for (std::int64_t u = 0; u < na; ++u)
      at(u + 1, v + 1) = double(d[static_cast<std::size_t>(u + na * v)]) + at(u, v + 1) + at(u + 1, v) - at(u, v);
  std::vector<float> out(d.size());
  for (std::int64_t v = 0; v < nb; ++v) {
    const std::int64_t v0 = std::max<std::int64_t>(0, v - radius), v1 = std::min(nb, v + radius + 1);
    for (std::int64_t u = 0; u < na; ++u) {
      const std::int64_t u0 = std::max<std::int64_t>(0, u - radius), u1 = std::min(na, u + radius + 1);
      const double sum = at(u1, v1) - at(u0, v1) - at(u1, v0) + at(u0, v0);
      const std::size_t p = static_cast<std::size_t>(u + na * v);
      out[p] = static_cast<float>(sum / double((u1 - u0) * (v1 - v0)) - double(d[p]));
    }
  }
  return out;
}

// Fritsch–Carlson slope at a knot from the secants on either side (unit spacing): their harmonic
// mean where they agree in sign, else 0, which keeps the interpolant monotone between knots.
inline float pchip_slope(float left, float right) {
  return left * right > 0 ? 2 * left * right / (left + right) : 0.0f;
}

inline float central_slope(float left, float right) { return 0.5f * (left + right); }

// Relative slack of every rounding of a spacing ratio: spacings read from float32 files or
// recovered from a mesh's vertices carry that much noise, and a ratio of 4 must stay 4 steps.
constexpr double kRatioSlack = 1e-6;

double steps_per_slab(double slice_mm, double target_mm) {
  return std::max(1.0, std::ceil(slice_mm / target_mm - kRatioSlack));
}

double target_step(const MaskVolume& volume, const ShapeInterpolationParams& params) {
  const int axis = volume.slice_axis();
  const Eigen::Vector3d spacing = volume.spacing();
  const double target = params.target_spacing_mm.value_or(std::min(spacing[(axis + 1) % 3], spacing[(axis + 2) % 3]));
  if (!(target > 0) || !std::isfinite(target))
    throw Error(ErrorKind::InvalidArgument, "shape interpolation: target spacing must be positive");
  return target;
}

// The selected voxels' bounding box grown by `margin` voxels per axis, as the geometry of a volume
// of its own (labels left empty: the stack reads the source through `origin`) with the same world
// coordinates; nullopt when nothing is selected; `origin` receives the source index of its first
// voxel, which may lie outside the image. Columns further than the clamp from every selected voxel
// hold -clamp on every slice, so the field there is constant and carries no surface: a margin past
// the clamp (along the slice axis too, past the domes) changes no sample that matters, saves the
// empty part of the image (most of a CT slice around one organ), and makes the surface independent
// of where the image ends.
template <class Selected>
std::optional<MaskVolume> crop_to_object(const MaskVolume& volume, const std::array<std::int64_t, 3>& margin,
                                         const Selected& selected, std::array<std::int64_t, 3>& origin) {
  std::array<std::int64_t, 3> lo = volume.dims, hi{-1, -1, -1};
  for (std::int64_t k = 0; k < volume.dims[2]; ++k)
    for (std::int64_t j = 0; j < volume.dims[1]; ++j)
      for (std::int64_t i = 0; i < volume.dims[0]; ++i)
        if (selected(volume.labels[volume.index(i, j, k)])) {
          const std::array<std::int64_t, 3> idx{i, j, k};
          for (int d = 0; d < 3; ++d) {
            lo[d] = std::min(lo[d], idx[d]);
            hi[d] = std::max(hi[d], idx[d]);
          }
        }
  if (hi[0] < 0) return std::nullopt;
  MaskVolume out;
  out.frame = volume.frame;
  out.source_type = volume.source_type;
  for (int d = 0; d < 3; ++d) {
    lo[d] -= margin[d];
    out.dims[d] = hi[d] + margin[d] - lo[d] + 1;
  }
  out.voxel_to_world = volume.voxel_to_world;
  out.voxel_to_world.topRightCorner<3, 1>() =
      (volume.voxel_to_world * Eigen::Vector4d(double(lo[0]), double(lo[1]), double(lo[2]), 1.0)).head<3>();
  origin = lo;
  return out;
}

}  // namespace

SliceStack::SliceStack(const MaskVolume& full, const ShapeInterpolationParams& params, bool derivatives)
    : prior_(params.prior) {
  for (const std::int64_t d : full.dims)
    if (d <= 0) throw Error(ErrorKind::InvalidArgument, "shape interpolation: volume has a zero dimension");
  if (full.labels.size() != full.num_voxels())
    throw Error(ErrorKind::InvalidArgument, "shape interpolation: label array does not match the dimensions");
  if (!(params.clamp_slices > 0))
    throw Error(ErrorKind::InvalidArgument, "shape interpolation: clamp must be positive");
  const auto selected = [&params](std::int32_t v) { return params.label ? v == *params.label : v != 0; };
  axis_ = full.slice_axis();
  const int axis = axis_;
  const double clamp = params.clamp_slices * full.spacing()[axis];
  std::array<std::int64_t, 3> margin{};
  for (int d = 0; d < 3; ++d)
    margin[d] = static_cast<std::int64_t>(std::ceil(clamp / full.spacing()[d])) + (d == axis ? 1 : 2);
  const std::optional<MaskVolume> cropped = crop_to_object(full, margin, selected, origin_);
  if (!cropped)
    throw Error(ErrorKind::Unusable, params.label ? "shape interpolation: label " + std::to_string(*params.label) +
                                                        " is absent from the mask"
                                                  : std::string("shape interpolation: the mask is empty"));
  const MaskVolume& volume = *cropped;
  const int ua = (axis + 1) % 3, va = (axis + 2) % 3;
  a_ = std::min(ua, va);  // in-plane axes, a fastest in memory
  b_ = std::max(ua, va);
  const int a = a_, b = b_;
  const Eigen::Vector3d spacing = volume.spacing();
  const double target = target_step(volume, params);
  n_ = volume.dims[axis];
  na_ = volume.dims[a];
  const std::int64_t n = n_, na = na_, nb = volume.dims[b];
  // Fine samples span coarse slice coordinates [-1, n] (one virtual empty slice beyond each end),
  // a whole number of steps per slab so that every kept slice is a plane of the fine grid.
  const double per_slab = steps_per_slab(spacing[axis], target);
  const double samples = (per_slab * double(n + 1) + 1) * double(na * nb);  // checked before any cast
  if (!(samples <= double(params.max_field_voxels)))
    throw Error(ErrorKind::TooLarge, "shape interpolation: fine grid of " + std::to_string(samples) +
                                         " samples exceeds the limit of " + std::to_string(params.max_field_voxels));
  const std::int64_t fine = static_cast<std::int64_t>(per_slab) * (n + 1) + 1;
  step_ = 1.0 / per_slab;
  per_slab_ = static_cast<std::int64_t>(per_slab);

  // The source's label at crop index idx: 0 past the image's faces.
  const auto source_selected = [&](const std::array<std::int64_t, 3>& idx) {
    const std::int64_t i = idx[0] + origin_[0], j = idx[1] + origin_[1], k = idx[2] + origin_[2];
    return i >= 0 && j >= 0 && k >= 0 && i < full.dims[0] && j < full.dims[1] && k < full.dims[2] &&
           selected(full.labels[full.index(i, j, k)]);
  };
  const std::size_t plane = static_cast<std::size_t>(na * nb);
  sdf_.resize(static_cast<std::size_t>(n));
  auto& sdf = sdf_;
  parallel_for(
      static_cast<std::size_t>(n),
      [&](std::size_t s) {
        std::vector<std::uint8_t> mask(plane);
        std::array<std::int64_t, 3> idx{};
        idx[axis] = static_cast<std::int64_t>(s);
        bool any = false;
        for (std::int64_t v = 0; v < nb; ++v)
          for (std::int64_t u = 0; u < na; ++u) {
            idx[a] = u;
            idx[b] = v;
            any |= (mask[static_cast<std::size_t>(u + na * v)] = source_selected(idx) ? 1 : 0);
          }
        // Empty slices stay empty vectors, read as -clamp like the virtual end slices.
        if (any) sdf[s] = signed_distance_2d(mask, na, nb, spacing[a], spacing[b], clamp);
      },
      1);

  // Per slice k in [-2, n + 1] (stored at k + 2): its signed distances, or none for a constant
  // -clamp (empty slices, the virtual slices beyond the stack).
  empty_ = static_cast<float>(-clamp);
  const float empty = empty_;
  empty_row_.assign(static_cast<std::size_t>(na), empty);
  slice_.assign(static_cast<std::size_t>(n + 4), nullptr);
  auto& slice = slice_;
  for (std::int64_t k = 0; k < n; ++k)
    if (!sdf[static_cast<std::size_t>(k)].empty())
      slice[static_cast<std::size_t>(k + 2)] = &sdf[static_cast<std::size_t>(k)];
  domes_.resize(static_cast<std::size_t>(n + 4));
  auto& domes = domes_;
  if (params.dome_caps) {
    for (std::int64_t k = -1; k <= n; ++k) {
      if (slice[static_cast<std::size_t>(k + 2)]) continue;
      // The nearest non-empty slice, within the clamp distance.
      std::int64_t nearest = -1;
      for (std::int64_t m = 1; double(m) * spacing[axis] < clamp && nearest < 0; ++m)
        for (const std::int64_t j : {k - m, k + m})
          if (j >= 0 && j < n && slice[static_cast<std::size_t>(j + 2)]) nearest = j;
      if (nearest < 0) continue;
      const double dz = double(std::abs(nearest - k)) * spacing[axis];
      const std::vector<float>& from = *slice[static_cast<std::size_t>(nearest + 2)];
      std::vector<float>& dome = domes[static_cast<std::size_t>(k + 2)];
      dome.resize(plane);
      for (std::size_t p = 0; p < plane; ++p) {
        const double outside = std::max(0.0, -double(from[p]));
        dome[p] = static_cast<float>(-std::min(clamp, std::sqrt(dz * dz + outside * outside)));
      }
    }
    for (std::size_t k = 0; k < domes.size(); ++k)
      if (!domes[k].empty()) slice[k] = &domes[k];
  }

  slice_mm_ = spacing[axis];
  pixel_mm_ = std::min(spacing[a], spacing[b]);
  inv_a_ = float(1.0 / spacing[a]);
  inv_b_ = float(1.0 / spacing[b]);
  pixel_a_ = float(spacing[a]);
  pixel_b_ = float(spacing[b]);
  if (derivatives || prior_) {
    // The window about one slice spacing wide, its radius rounded down with kRatioSlack: a slice of
    // exactly 5 pixels recovered from a mesh as 4.999999999 must get the mask's window.
    window_offset_.resize(slice.size());
    const auto window_radius =
        std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(0.5 * spacing[axis] / pixel_mm_ + kRatioSlack)));
    parallel_for(
        slice.size(),
        [&](std::size_t k) {
          if (slice[k]) window_offset_[k] = window_mean_offset(*slice[k], na, nb, window_radius);
        },
        1);
  }

  // Natural spline: per column the second derivatives m_k at knots -1..n (m = 0 at both ends,
  // where the virtual empty slices are), by the Thomas algorithm on 4 m_k + m_{k-1} + m_{k+1} = 6 Δ²y_k.
  second_.resize(static_cast<std::size_t>(n + 4));
  auto& second = second_;
  if (params.interpolation == SliceInterpolation::NaturalSpline) {
    for (auto& m : second) m.assign(plane, 0.0f);
    parallel_for(
        plane,
        [&](std::size_t p) {
          const auto y = [&](std::int64_t k) {
            const std::vector<float>* s = slice[static_cast<std::size_t>(k + 2)];
            return s ? double((*s)[p]) : double(empty);
          };
          const std::int64_t knots = n + 2;  // -1 .. n; interior -0 .. n-1
          std::vector<double> c(static_cast<std::size_t>(knots), 0.0), d(static_cast<std::size_t>(knots), 0.0);
          for (std::int64_t k = 0; k < n; ++k) {
            const std::size_t i = static_cast<std::size_t>(k + 1);
            const double rhs = 6.0 * (y(k + 1) - 2.0 * y(k) + y(k - 1));
            const double denom = 4.0 - (k > 0 ? c[i - 1] : 0.0);
            c[i] = 1.0 / denom;
            d[i] = (rhs - (k > 0 ? d[i - 1] : 0.0)) / denom;
          }
          double next = 0.0;
          for (std::int64_t k = n - 1; k >= 0; --k) {
            const std::size_t i = static_cast<std::size_t>(k + 1);
            next = d[i] - c[i] * next;
            second[static_cast<std::size_t>(k + 2)][p] = static_cast<float>(next);
          }
        },
        1024);
  }

  geometry_.dims = volume.dims;
  geometry_.dims[axis] = fine;
  geometry_.frame = volume.frame;
  Eigen::Matrix4d fine_to_coarse = Eigen::Matrix4d::Identity();
  fine_to_coarse(axis, axis) = step_;
  fine_to_coarse(axis, 3) = -1.0;
  geometry_.voxel_to_world = volume.voxel_to_world * fine_to_coarse;
  spline_ = params.interpolation == SliceInterpolation::NaturalSpline;
  cubic_ = !spline_ && params.interpolation != SliceInterpolation::Linear;
  pchip_ = params.interpolation == SliceInterpolation::Pchip;
}

const std::vector<float>* SliceStack::slice_at(std::int64_t k) const {
  return slice_[static_cast<std::size_t>(std::clamp<std::int64_t>(k, -2, n_ + 1) + 2)];
}

void SliceStack::interpolate_row(double c, std::int64_t v, float* out) const {
  const std::int64_t n = n_;
  const std::int64_t k0 = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(c)), -1, n - 1);
  const float w = static_cast<float>(std::clamp(c - double(k0), 0.0, 1.0));
  // Each slice's row, the constant -clamp row for slices without distances: the loops below then
  // have no branch and vectorise.
  const std::size_t row = static_cast<std::size_t>(na_ * v);
  const auto row_of = [&](std::int64_t k) {
    const std::vector<float>* slice = slice_at(k);
    return slice ? slice->data() + row : empty_row_.data();
  };
  const float* __restrict dm = row_of(k0 - 1), * __restrict d0 = row_of(k0), * __restrict d1 = row_of(k0 + 1), * __restrict d2 = row_of(k0 + 2);
  const std::size_t count = static_cast<std::size_t>(na_);
  if (cubic_) {
    // Cubic Hermite basis at w (unit knot spacing).
    const float w2 = w * w, w3 = w2 * w;
    const float h00 = 2 * w3 - 3 * w2 + 1, h10 = w3 - 2 * w2 + w, h01 = -2 * w3 + 3 * w2, h11 = w3 - w2;
    const auto hermite = [&](auto slope) {
      for (std::size_t u = 0; u < count; ++u)
        out[u] = h00 * d0[u] + h10 * slope(d0[u] - dm[u], d1[u] - d0[u]) + h01 * d1[u] +
                 h11 * slope(d1[u] - d0[u], d2[u] - d1[u]);
    };
    if (pchip_)
      hermite([](float left, float right) { return pchip_slope(left, right); });
    else
      hermite([](float left, float right) { return central_slope(left, right); });
    return;
  }
  for (std::size_t u = 0; u < count; ++u) out[u] = (1 - w) * d0[u] + w * d1[u];
  if (!spline_) return;
  // Spline: y = (1-w) y0 + w y1 + ((1-w)^3 - (1-w)) m0 / 6 + (w^3 - w) m1 / 6.
  const float w3 = w * w * w, omw = 1 - w, c0 = (omw * omw * omw - omw) / 6, c1 = (w3 - w) / 6;
  const float* m0 = second_[static_cast<std::size_t>(std::clamp<std::int64_t>(k0, -2, n + 1) + 2)].data() + row;
  const float* m1 = second_[static_cast<std::size_t>(std::clamp<std::int64_t>(k0 + 1, -2, n + 1) + 2)].data() + row;
  for (std::size_t u = 0; u < count; ++u) out[u] += c0 * m0[u] + c1 * m1[u];
}

// |∇d| by central differences and pixel · Δd by the 5-point stencil, in mm; computed where a
// sample asks rather than stored per slice (two planes the size of the distances themselves).
SliceStack::PlaneDerivatives SliceStack::derivatives_at(const std::vector<float>& d, std::size_t p) const {
  const std::size_t row = static_cast<std::size_t>(na_);
  const float left = d[p - 1], right = d[p + 1], down = d[p - row], up = d[p + row];
  const float ha = pixel_a_, hb = pixel_b_, px = float(pixel_mm_);
  const float ga = (right - left) / (2 * ha), gb = (up - down) / (2 * hb);
  return {std::sqrt(ga * ga + gb * gb),
          px * ((left - 2 * d[p] + right) / (ha * ha) + (down - 2 * d[p] + up) / (hb * hb))};
}

void SliceStack::prior_samples(double c, std::int64_t v, const float* interpolated, double band_mm,
                               PriorRowSamples& out) const {
  out.pixels.clear();
  out.gate.clear();
  if (window_offset_.empty()) throw Error(ErrorKind::Internal, "slice stack: built without the prior's window means");
  const std::int64_t k0 = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(c)), -1, n_ - 1);
  const float t = static_cast<float>(std::clamp(c - double(k0), 0.0, 1.0));
  const auto band = static_cast<float>(band_mm);
  for (std::int64_t u = 0; u < na_; ++u) {
    const float gate = slice_prior_gate(t, interpolated[u], band);
    if (gate > 0.0f) {
      out.pixels.push_back(u);
      out.gate.push_back(gate);
    }
  }
  out.features.resize(static_cast<Eigen::Index>(out.pixels.size()), kSlicePriorFeatures);
  if (out.pixels.empty()) return;
  const auto index = [&](std::int64_t k) {
    return static_cast<std::size_t>(std::clamp<std::int64_t>(k, -2, n_ + 1) + 2);
  };
  const std::vector<float>* s[4] = {slice_at(k0 - 1), slice_at(k0), slice_at(k0 + 1), slice_at(k0 + 2)};
  const std::vector<float>& w0 = window_offset_[index(k0)];
  const std::vector<float>& w1 = window_offset_[index(k0 + 1)];
  const std::int64_t nb = geometry_.dims[b_];
  const float inv_h = float(1.0 / slice_mm_), empty = empty_;
  for (std::size_t i = 0; i < out.pixels.size(); ++i) {
    const std::int64_t u = out.pixels[i];
    const std::size_t p = static_cast<std::size_t>(u + na_ * v);
    float* f = out.features.row(static_cast<Eigen::Index>(i)).data();
    f[0] = t;
    f[1] = float(pixel_mm_) * inv_h;
    for (int j = 0; j < 4; ++j) f[2 + j] = (s[j] ? (*s[j])[p] : empty) * inv_h;
    f[6] = interpolated[u] * inv_h;
    const bool inside = u > 0 && u + 1 < na_ && v > 0 && v + 1 < nb;
    const PlaneDerivatives e0 = s[1] && inside ? derivatives_at(*s[1], p) : PlaneDerivatives{};
    const PlaneDerivatives e1 = s[2] && inside ? derivatives_at(*s[2], p) : PlaneDerivatives{};
    f[7] = e0.gradient;
    f[8] = e1.gradient;
    f[9] = e0.laplacian;
    f[10] = e1.laplacian;
    f[11] = 1.0f;
    if (s[1] && s[2] && inside) {
      const std::vector<float>& d0 = *s[1];
      const std::vector<float>& d1 = *s[2];
      const std::size_t row = static_cast<std::size_t>(na_);
      // Differences over the pixel spacings (mm), so the angle is the world's on non-square pixels.
      const float a0 = (d0[p + 1] - d0[p - 1]) * inv_a_, b0 = (d0[p + row] - d0[p - row]) * inv_b_;
      const float a1 = (d1[p + 1] - d1[p - 1]) * inv_a_, b1 = (d1[p + row] - d1[p - row]) * inv_b_;
      const float norms = std::sqrt((a0 * a0 + b0 * b0) * (a1 * a1 + b1 * b1));
      if (norms > 0) f[11] = (a0 * a1 + b0 * b1) / norms;
    }
    f[12] = w0.empty() ? 0.0f : w0[p] * inv_h;
    f[13] = w1.empty() ? 0.0f : w1[p] * inv_h;
  }
}

void SliceStack::fine_row(std::int64_t f, std::int64_t v, float* out) const {
  const double c = -1.0 + double(f) * step_;
  interpolate_row(c, v, out);
  if (!prior_) return;
  thread_local PriorRowSamples samples;
  prior_samples(c, v, out, prior_->band_slices * slice_mm_, samples);
  if (samples.pixels.empty()) return;
  const Eigen::VectorXf correction = regression::evaluate(prior_->network, samples.features);
  for (std::size_t i = 0; i < samples.pixels.size(); ++i)
    out[samples.pixels[i]] += samples.gate[i] * float(slice_mm_) *
                              slice_prior_bounded(correction[static_cast<Eigen::Index>(i)], float(prior_->band_slices));
}

SampleField SliceStack::field() const {
  const MaskVolume& g = geometry_;
  SampleField out(g.num_voxels());
  const std::int64_t nb = g.dims[b_];
  parallel_for(
      static_cast<std::size_t>(g.dims[axis_]),
      [&](std::size_t f) {
        std::vector<float> row(a_ == 0 ? 0 : static_cast<std::size_t>(na_));  // only for strided rows
        std::array<std::int64_t, 3> idx{};
        idx[axis_] = static_cast<std::int64_t>(f);
        for (std::int64_t v = 0; v < nb; ++v) {
          idx[b_] = v;
          idx[a_] = 0;
          if (a_ == 0) {  // the row is contiguous in the field
            fine_row(static_cast<std::int64_t>(f), v, out.data() + g.index(idx[0], idx[1], idx[2]));
            continue;
          }
          fine_row(static_cast<std::int64_t>(f), v, row.data());
          for (std::int64_t u = 0; u < na_; ++u) {
            idx[a_] = u;
            out[g.index(idx[0], idx[1], idx[2])] = row[static_cast<std::size_t>(u)];
          }
        }
      },
      1);
  return out;
}

double fine_slice_step(const MaskVolume& volume, const ShapeInterpolationParams& params) {
  const double slice = volume.spacing()[volume.slice_axis()];
  return slice / steps_per_slab(slice, target_step(volume, params));
}

}  // namespace medmesh::volume
