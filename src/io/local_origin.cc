#include "io/local_origin.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "craneguard/common/error.h"

namespace craneguard::internal {

PointCloud CloudFromPointsInW(const std::vector<double>& xyz_W) {
  const Eigen::Index n = static_cast<Eigen::Index>(xyz_W.size() / 3);
  const Eigen::Map<const Eigen::Matrix3Xd> p_W(xyz_W.data(), 3, n);
  PointCloud cloud;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  if (n > 0 && p_W.cwiseAbs().maxCoeff() > kLocalOriginThreshold) {
    // The centre of the bounds halves the largest local coordinate; whole units keep the origin
    // exact and readable in outputs.
    origin = (0.5 * (p_W.rowwise().minCoeff() + p_W.rowwise().maxCoeff())).array().round().matrix();
    cloud.X_W_local = Eigen::Translation3d(origin);
  }
  cloud.points = (p_W.colwise() - origin).cast<float>();
  return cloud;
}

void CheckLocalExtent(const std::string& path, const PointCloud& cloud) {
  if (cloud.empty()) return;
  const double reach_m = static_cast<double>(cloud.points.cwiseAbs().maxCoeff());
  if (!(reach_m <= kMaxLocalExtent_m)) {
    std::ostringstream msg;
    msg << "its points reach " << reach_m << " m from " << (cloud.has_local_origin() ? "their local origin" : "the origin")
        << "; a float keeps 1 mm only within " << kMaxLocalExtent_m
        << " m, so crop the cloud to the crane's surroundings (or check the unit)";
    throw LoadError(path, msg.str());
  }
}

}  // namespace craneguard::internal
