#include "craneguard/control/swing_allowance.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "craneguard/kinematics/inverse_kinematics.h"

namespace craneguard {

double SwingAllowance::Approach(double A) const noexcept {
  A = std::clamp(A, 0.0, M_PI);
  return Approach(std::sin(std::min(A, 0.5 * M_PI)), 1.0 - std::cos(A), 0.25 * A * A);
}

void SwingPlane::Add(const Eigen::Vector3d& axis_W) noexcept {
  if (dims >= 3 || !(axis_W.norm() > 0)) return;
  Eigen::Vector3d e = axis_W.normalized();
  for (int k = 0; k < dims; ++k) e -= e.dot(basis[static_cast<std::size_t>(k)]) * basis[static_cast<std::size_t>(k)];
  if (e.norm() > 1e-6) basis[static_cast<std::size_t>(dims++)] = e.normalized();
}

double SwingPlane::ProjectedNorm(const Eigen::Vector3d& v_W) const noexcept {
  double sq = 0;
  for (int k = 0; k < dims; ++k) {
    const double c = v_W.dot(basis[static_cast<std::size_t>(k)]);
    sq += c * c;
  }
  return std::sqrt(sq);
}

LoadSwing LoadSwingOf(const RobotModel& model, const KinematicsData& kin, const Eigen::Ref<const Eigen::VectorXd>& q) noexcept {
  LoadSwing s;
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joint(j);
    if (!joint.passive || joint.type == JointType::kPrismatic) continue;
    const Eigen::Isometry3d& X_WJ = kin.X_WJ[static_cast<std::size_t>(j)];
    if (!s.any) s.p_W_hinge = X_WJ.translation();
    s.any = true;
    const double delta = std::remainder(q[joint.q_index] - PlumbAngle(joint, X_WJ), 2 * M_PI);
    const Eigen::Vector3d axis = X_WJ.linear() * joint.axis_J;
    s.beta -= delta * axis.cross(Eigen::Vector3d::UnitZ());
    if (axis.norm() > 0) s.R_0 = Eigen::AngleAxisd(delta, axis.normalized()).toRotationMatrix() * s.R_0;
    s.plane.Add(axis);
  }
  s.beta.z() = 0;
  return s;
}

SwingAllowance SwingAllowanceOf(const Eigen::Vector3d& r_W, const Eigen::Vector3d& n_W, const Eigen::Matrix3d& R_0,
                                const SwingPlane& plane) noexcept {
  const Eigen::Vector3d r_0 = R_0.transpose() * r_W;
  SwingAllowance a;
  a.back = n_W.dot(r_W - r_0);
  a.across = plane.ProjectedNorm(r_0.cross(n_W));
  a.outward = std::max(0.0, n_W.dot(r_0) + plane.ProjectedNorm(n_W) * plane.ProjectedNorm(r_0));
  a.lever = r_0.norm();
  return a;
}

}  // namespace craneguard
