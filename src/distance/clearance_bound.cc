#include "craneguard/distance/clearance_bound.h"

#include <limits>
#include <utility>

#include "craneguard/distance/pair_result.h"

namespace craneguard {

std::string ClearanceTermsToString(uint32_t terms) {
  static const std::pair<uint32_t, const char*> kNames[] = {{kTermCoveringA, "covering_a"},
                                                            {kTermCoveringB, "covering_b"},
                                                            {kTermEnvSpacing, "env_spacing"},
                                                            {kTermEnvVoxel, "env_voxel"},
                                                            {kTermEnvNoise, "env_noise"},
                                                            {kTermMappedBoundary, "mapped_boundary"}};
  std::string out;
  for (const auto& [bit, name] : kNames)
    if (terms & bit) out += (out.empty() ? "" : ",") + std::string(name);
  return out.empty() ? "none" : out;
}

void ApplyClearanceBound(const ClearanceBound& bound, double margin, PairResult* result) noexcept {
  result->clearance_terms = bound.terms;
  switch (result->status) {
    case DistanceStatus::kWithinMargin: result->clearance_lower_bound_m = result->distance - bound.radius_m; return;
    case DistanceStatus::kBeyondMargin: result->clearance_lower_bound_m = margin - bound.radius_m; return;
    // The budget ran out: its distance is still a lower bound on the geometry's, so the
    // difference is still certified (only looser).
    case DistanceStatus::kBudgetExhausted: result->clearance_lower_bound_m = result->distance - bound.radius_m; return;
    default: result->clearance_lower_bound_m = std::numeric_limits<double>::quiet_NaN(); return;
  }
}

}  // namespace craneguard
