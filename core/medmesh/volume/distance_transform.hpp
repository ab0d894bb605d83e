#pragma once
// Exact Euclidean distance transforms of sampled functions (Felzenszwalb & Huttenlocher 2012,
// Theory of Computing 8: lower envelope of parabolas, one 1-D pass per axis), in millimetres.
#include <cstdint>
#include <span>
#include <vector>

namespace medmesh::volume {

// Squared distance (mm^2) from every pixel of an nx x ny image (x fastest, spacing sx, sy) to the
// nearest pixel with feature != 0; +infinity everywhere when there is none.
std::vector<double> squared_distance_transform_2d(std::span<const std::uint8_t> feature, std::int64_t nx,
                                                  std::int64_t ny, double sx, double sy);

// Signed distance (mm): inside pixels get +distance to the nearest outside pixel, outside pixels
// -distance to the nearest inside pixel, so the zero level lies halfway between them. Values are
// clamped to [-clamp, clamp] (which also stands in for an image that is all inside or all outside).
std::vector<float> signed_distance_2d(std::span<const std::uint8_t> inside, std::int64_t nx, std::int64_t ny, double sx,
                                      double sy, double clamp);

}  // namespace medmesh::volume
