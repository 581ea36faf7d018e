#pragma once
/// @file
/// The terms of a certified clearance bound: how far the geometry a backend measures can be from
/// the true surfaces it stands for. The world subtracts every term of a pair from the measured
/// distance; the result is a lower bound on the true clearance (PairResult::clearance_lower_bound_m).

#include <cstdint>
#include <string>

namespace craneguard {

/// Bits of PairResult::clearance_terms: which terms the pair's lower bound subtracted.
enum ClearanceTerm : uint32_t {
  kTermCoveringA = 1u << 0,    ///< object A's (a crane link's) proven sampling covering radius
  kTermCoveringB = 1u << 1,    ///< object B's covering radius (self pairs: the other link)
  kTermEnvSpacing = 1u << 2,   ///< the scan's thinning spacing: every dropped return is within it of a kept point
  kTermEnvVoxel = 1u << 3,     ///< the voxel half-diagonal (OctoMap-derived clouds): a return lies in its voxel
  kTermEnvNoise = 1u << 4,     ///< the scanner's range noise at a stated confidence (plus half the range quantum)
  /// Not a term but what B was: the environment's mapped-volume boundary (nothing beyond it was
  /// scanned), nearer than any scanned point. The bound is A's covering radius alone (the wall is exact).
  kTermMappedBoundary = 1u << 5,
};

/// One object's own bound: a radius (m) such that every point of the true surface the object
/// stands for is within it of the object's geometry, and the terms it is made of.
struct ClearanceBound {
  double radius_m = 0.0;
  uint32_t terms = 0;

  bool operator==(const ClearanceBound&) const = default;
};

/// "covering_a,env_spacing,env_noise", or "none" for 0.
std::string ClearanceTermsToString(uint32_t terms);

struct PairResult;
/// Fills result->clearance_lower_bound_m and clearance_terms from its status and distance:
/// within the margin or budget exhausted (its distance a lower bound), distance − bound.radius_m;
/// beyond it, margin − bound.radius_m (nothing of the geometry is nearer than the margin);
/// otherwise NaN. RT-safe.
void ApplyClearanceBound(const ClearanceBound& bound, double margin, PairResult* result) noexcept;

}  // namespace craneguard
