#pragma once
/// @file
/// The answer of one distance query between two objects A and B.

#include <cstdint>
#include <limits>

#include <Eigen/Core>

namespace craneguard {

enum class DistanceStatus : uint8_t {
  kWithinMargin,  ///< distance ≤ margin: distance and closest points are filled (exact for point backends)
  kBeyondMargin,  ///< no part of A is within the margin of B; distance is +inf or a value > margin
  kInvalidInput,  ///< a pose or the margin was not finite, or the margin ≤ 0: nothing computed
  kEmptyObject,   ///< an object has no geometry: nothing computed
  kError,         ///< the backend failed internally (e.g. a library error): treat as unsafe
  /// The query's work budget or deadline ran out: `distance` is a guaranteed lower bound on the
  /// true distance (never larger), the closest points are unset. Treat as "slow down".
  kBudgetExhausted,
};

/// "within_margin", "beyond_margin", "invalid_input", "empty_object", "error" or
/// "budget_exhausted".
const char* ToString(DistanceStatus status);

/// Closest points Ca on A and Cb on B. Unset vectors are NaN, an unset distance +inf.
struct PairResult {
  DistanceStatus status = DistanceStatus::kBeyondMargin;
  /// Shortest distance |p_WCa − p_WCb| in meters; 0 when a mesh backend finds the objects touching
  /// or interpenetrating.
  double distance = std::numeric_limits<double>::infinity();
  Eigen::Vector3d p_WCa = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d p_WCb = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  /// The same points in each object's own frame: the controller needs the point Jacobian at Ca.
  Eigen::Vector3d p_ACa = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d p_BCb = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  /// Unit vector from Cb to Ca in W: the direction that moves A away from B.
  Eigen::Vector3d nhat_BA_W = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  /// Indices of Ca and Cb in the objects' input clouds; -1 for mesh or voxel results.
  int32_t index_a = -1;
  int32_t index_b = -1;
  /// How many points of each object the query examined (a measure of its work).
  int32_t examined_a = 0;
  int32_t examined_b = 0;
  /// A certified lower bound (m) on the true clearance between the surfaces A and B stand for:
  /// the distance (beyond the margin: the margin) minus every term in clearance_terms — the links'
  /// proven covering radii and the environment's own bound (CollisionWorld fills it; a backend
  /// alone leaves it NaN). May be negative: contact cannot be ruled out. NaN when nothing was
  /// computed (invalid input, empty object, error).
  double clearance_lower_bound_m = std::numeric_limits<double>::quiet_NaN();
  /// ClearanceTerm bits (clearance_bound.h): which terms the bound subtracted.
  uint32_t clearance_terms = 0;

  bool within_margin() const { return status == DistanceStatus::kWithinMargin; }
};

}  // namespace craneguard
