#pragma once
/// @file
/// The environment's own clearance bound, from how it was made: how far the true surface the
/// scanner saw can be from the points (or voxel centres) the distance backends measure.

#include <cmath>
#include <limits>

#include "craneguard/distance/clearance_bound.h"

namespace craneguard {

/// The scanner's range error as the environment states it. Simulated scans carry their scanner's
/// configuration; for a real scan the user supplies sigma_m (unknown: NaN, and the bound then
/// leaves the noise term out and says so).
struct RangeNoise {
  double sigma_m = std::numeric_limits<double>::quiet_NaN();  ///< m, 1σ statistical range error
  double resolution_m = 0.0;  ///< m, the quantum of the reported range
  /// The confidence, in σ: the term is sigmas·σ + resolution/2. 4σ: a return is within it of its
  /// surface point with probability erf(4/√2) = 0.99994 (Gaussian noise).
  double sigmas = 4.0;

  bool known() const { return std::isfinite(sigma_m) && sigma_m >= 0; }
  double term_m() const { return known() ? sigmas * sigma_m + 0.5 * resolution_m : 0.0; }
  /// Two-sided probability that one return's error is within term_m (resolution aside).
  double confidence() const { return std::erf(sigmas / std::sqrt(2.0)); }
};

/// The terms, each ≥ 0 (0: not part of this environment).
struct EnvironmentBound {
  double spacing_m = 0.0;  ///< thinning spacing: every dropped return lies within it of a kept point
  double voxel_m = 0.0;    ///< voxel half-diagonal √3/2·resolution, for clouds of occupied voxel centres
  RangeNoise noise;        ///< the scanner's range noise at its stated confidence

  /// The sum and its ClearanceTerm bits.
  ClearanceBound Total() const {
    ClearanceBound b;
    if (spacing_m > 0) b.terms |= kTermEnvSpacing;
    if (voxel_m > 0) b.terms |= kTermEnvVoxel;
    if (noise.known()) b.terms |= kTermEnvNoise;
    b.radius_m = spacing_m + voxel_m + noise.term_m();
    return b;
  }
};

}  // namespace craneguard
