#include "craneguard/kinematics/inverse_kinematics.h"

#include <cmath>

#include <Eigen/Dense>

namespace craneguard {

double SolveTcpPosition(const RobotModel& model, const Eigen::Vector3d& p_WG, Eigen::VectorXd* q, const IkOptions& options) {
  KinematicsData data(model);
  Eigen::Matrix3Xd J(3, model.num_actuated());
  const Eigen::VectorXd lo = model.lower_limits(), hi = model.upper_limits();
  double error = std::numeric_limits<double>::infinity();
  for (int it = 0; it < options.max_iterations; ++it) {
    if (ComputeForwardKinematics(model, *q, &data) != KinematicsStatus::kOk) return error;
    const Eigen::Vector3d e = p_WG - TcpPosition(model, data);
    error = e.norm();
    if (error < options.tolerance) break;
    ComputeTcpJacobian(model, data, J);
    const Eigen::Matrix3d JJt = J * J.transpose() + options.damping * options.damping * Eigen::Matrix3d::Identity();
    Eigen::VectorXd dq = J.transpose() * JJt.ldlt().solve(e);
    const double biggest = dq.cwiseAbs().maxCoeff();
    if (biggest > options.max_step) dq *= options.max_step / biggest;
    for (const Joint& j : model.joints()) {
      if (j.actuated_index < 0) continue;
      double& v = (*q)[j.q_index];
      v = std::clamp(v + dq[j.actuated_index], lo[j.q_index], hi[j.q_index]);
    }
  }
  return error;
}

double PlumbAngle(const Joint& hinge, const Eigen::Isometry3d& X_WJ) noexcept {
  const Eigen::Matrix3d& R_WJ = X_WJ.linear();
  const Eigen::Vector3d a = R_WJ * hinge.axis_J;    // hinge axis in W
  const Eigen::Vector3d v = R_WJ.col(2);            // child's z axis at angle 0 (child = J at 0)
  const Eigen::Vector3d v_perp = v - a * a.dot(v);  // the part the hinge can turn
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  return std::atan2(a.cross(v_perp).dot(up), v_perp.dot(up));
}

void SetPlumbPassiveAngles(const RobotModel& model, Eigen::VectorXd* q) {
  KinematicsData data(model);
  for (const Joint& j : model.joints()) {
    if (!j.passive || j.type == JointType::kPrismatic) continue;
    (*q)[j.q_index] = 0.0;
    ComputeForwardKinematics(model, *q, &data);
    double angle = PlumbAngle(j, data.X_WJ[static_cast<std::size_t>(&j - model.joints().data())]);
    if (std::isfinite(j.lower) && std::isfinite(j.upper)) angle = std::clamp(angle, j.lower, j.upper);
    (*q)[j.q_index] = angle;
  }
}

}  // namespace craneguard
