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

void ReexpressInW(const Eigen::Isometry3d& X_WF, PointCloud* cloud) {
  if (X_WF.matrix() == Eigen::Matrix4d::Identity()) return;
  const Eigen::Isometry3d X_W_old = X_WF * cloud->X_W_local;
  const Eigen::Matrix3d R = X_W_old.linear();
  const Eigen::Vector3d t = X_W_old.translation();
  const Eigen::Index n = cloud->points.cols();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d p_W = R * cloud->points.col(i).cast<double>() + t;
    lo = lo.cwiseMin(p_W);
    hi = hi.cwiseMax(p_W);
  }
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  if (n > 0 && std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()) > kLocalOriginThreshold)
    origin = (0.5 * (lo + hi)).array().round().matrix();
  const Eigen::Vector3d t_origin = t - origin;
  for (Eigen::Index i = 0; i < n; ++i) cloud->points.col(i) = (R * cloud->points.col(i).cast<double>() + t_origin).cast<float>();
  cloud->X_W_local = Eigen::Isometry3d::Identity();
  cloud->X_W_local.translation() = origin;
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
