#include "craneguard/distance/distance_backend.h"

#include <cmath>

#include "craneguard/common/error.h"

namespace craneguard {

const char* ToString(DistanceStatus status) {
  switch (status) {
    case DistanceStatus::kWithinMargin: return "within_margin";
    case DistanceStatus::kBeyondMargin: return "beyond_margin";
    case DistanceStatus::kInvalidInput: return "invalid_input";
    case DistanceStatus::kEmptyObject: return "empty_object";
    case DistanceStatus::kError: return "error";
    case DistanceStatus::kBudgetExhausted: return "budget_exhausted";
  }
  return "unknown";
}

namespace {
bool IsRigid(const Eigen::Isometry3d& X) {
  if (!X.matrix().allFinite()) return false;
  const Eigen::Matrix3d R = X.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 && R.determinant() > 0;
}
}  // namespace

void DistanceBackend::ComputeDistance(PairId pair, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB,
                                      double margin, PairResult* result) noexcept {
  if (result == nullptr) return;
  *result = PairResult{};
  if (pair < 0 || pair >= num_pairs() || !(margin > 0.0) || !std::isfinite(margin) || !IsRigid(X_WA) || !IsRigid(X_WB)) {
    result->status = DistanceStatus::kInvalidInput;
    return;
  }
  DoComputeDistance(pair, X_WA, X_WB, margin, result);
}

void DistanceBackend::CheckPairIds(ObjectId a, ObjectId b, std::size_t num_objects) {
  const auto n = static_cast<ObjectId>(num_objects);
  CG_THROW_UNLESS(a >= 0 && b >= 0 && a < n && b < n, "unknown object id in pair (", a, ", ", b, "); ", n, " objects");
}

void DistanceBackend::CheckPoints(const ObjectGeometry& object) {
  CG_THROW_UNLESS(!object.points.empty(), "object '", object.name, "' has an empty point cloud");
  CG_THROW_UNLESS(object.points.points.allFinite(), "object '", object.name, "' has non-finite points");
}

void FillPointResult(const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& p_ACa,
                     const Eigen::Vector3d& p_BCb, int32_t index_a, int32_t index_b, double margin,
                     PairResult* result) noexcept {
  result->p_ACa = p_ACa;
  result->p_BCb = p_BCb;
  result->p_WCa = X_WA * p_ACa;
  result->p_WCb = X_WB * p_BCb;
  const Eigen::Vector3d d_W = result->p_WCa - result->p_WCb;
  result->distance = d_W.norm();
  result->nhat_BA_W = result->distance > 0 ? Eigen::Vector3d(d_W / result->distance) : Eigen::Vector3d::Zero();
  result->index_a = index_a;
  result->index_b = index_b;
  result->status = result->distance <= margin ? DistanceStatus::kWithinMargin : DistanceStatus::kBeyondMargin;
}

}  // namespace craneguard
