#include "craneguard/world/mapped_volume.h"

#include <cmath>
#include <limits>

namespace craneguard {
namespace {

// Distance from p inside the box to its nearest face (ties: the first axis); the face's inward
// normal. Outside, the box's nearest point and the signed distance −|p − nearest|.
double SignedToBoundary(const Eigen::Vector3d& p, const Aabb& box, Eigen::Vector3d* on_boundary, Eigen::Vector3d* nhat_in) {
  if (box.Contains(p)) {
    double best = std::numeric_limits<double>::infinity();
    int axis = 0;
    double sign = 1;
    for (int k = 0; k < 3; ++k) {
      const double to_min = p[k] - box.min[k], to_max = box.max[k] - p[k];
      if (to_min < best) best = to_min, axis = k, sign = 1;
      if (to_max < best) best = to_max, axis = k, sign = -1;
    }
    *on_boundary = p;
    (*on_boundary)[axis] = sign > 0 ? box.min[axis] : box.max[axis];
    *nhat_in = Eigen::Vector3d::Unit(axis) * sign;
    return best;
  }
  const Eigen::Vector3d q = p.cwiseMax(box.min).cwiseMin(box.max);
  *on_boundary = q;
  const double d = (q - p).norm();
  *nhat_in = (q - p) / d;  // d > 0: p is outside
  return -d;
}

}  // namespace

bool NearestBoundaryApproach(const Eigen::Matrix3Xf& p_AL, const Eigen::Isometry3d& X_WA, const Eigen::Vector3d& c_A, double r,
                             const Aabb& box_W, double farther_than, BoundaryApproach* out) noexcept {
  if (p_AL.cols() == 0 || box_W.empty()) return false;
  // The sphere's centre nearer every face than farther_than + r: no point can be nearer.
  const Eigen::Vector3d c_W = X_WA * c_A;
  if (box_W.Contains(c_W)) {
    const double to_face = std::min((c_W - box_W.min).minCoeff(), (box_W.max - c_W).minCoeff());
    if (!(to_face - r < farther_than)) return false;  // also for faces at infinity
  }
  BoundaryApproach nearest{0, -1, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  nearest.signed_distance = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < p_AL.cols(); ++i) {
    const Eigen::Vector3d p_W = X_WA * p_AL.col(i).cast<double>();
    Eigen::Vector3d on, n;
    const double d = SignedToBoundary(p_W, box_W, &on, &n);
    if (d < nearest.signed_distance) nearest = {d, static_cast<int>(i), p_W, on, n};
  }
  if (!(nearest.signed_distance < farther_than)) return false;
  *out = nearest;
  return true;
}

}  // namespace craneguard
