#pragma once
/// @file
/// The exact closest pair between two point sets, in double precision: the last step of the
/// paper's Table I (step 11) and the whole of the brute-force backend. Both share this kernel, so
/// the same pair gives bit-identical distances in both.

#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

namespace craneguard {

/// Coordinates of one point set as three contiguous double arrays (structure of arrays), the
/// layout the kernel's inner loop vectorizes over.
struct PointsSoA {
  std::vector<double> x, y, z;
  void resize(std::size_t n) { x.resize(n); y.resize(n); z.resize(n); }
  std::size_t size() const { return x.size(); }
};

/// out[k] = X_AB · points.col(index ? index[k] : k) for k < n, in double. Every backend that
/// must agree with brute force transforms through this one function. RT-safe when `out` has
/// room for n points.
void TransformPoints(const Eigen::Isometry3d& X_AB, const Eigen::Matrix3Xf& points, const int32_t* index, int32_t n,
                     PointsSoA* out) noexcept;

struct ClosestPair {
  double dist_sq = std::numeric_limits<double>::infinity();
  int32_t a = -1;  ///< position in the A set
  int32_t b = -1;  ///< position in the B set
};

/// Closest pair between A (na points, in frame A) and B (nb points, already in frame A).
/// Ties keep the lowest b, then the lowest a. RT-safe.
ClosestPair FindClosestPair(const double* ax, const double* ay, const double* az, int32_t na, const double* bx,
                            const double* by, const double* bz, int32_t nb) noexcept;

}  // namespace craneguard
