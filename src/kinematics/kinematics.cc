#include "craneguard/kinematics/kinematics.h"

namespace craneguard {

KinematicsData::KinematicsData(const RobotModel& model)
    : X_WL(static_cast<std::size_t>(model.num_links()), Eigen::Isometry3d::Identity()),
      X_WJ(static_cast<std::size_t>(model.num_joints()), Eigen::Isometry3d::Identity()) {}

KinematicsStatus ComputeForwardKinematics(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                                          KinematicsData* data) noexcept {
  if (q.size() != model.num_positions() || data == nullptr ||
      data->X_WL.size() != static_cast<std::size_t>(model.num_links()))
    return KinematicsStatus::kWrongSize;
  if (!q.allFinite()) return KinematicsStatus::kNonFinite;
  data->X_WL[static_cast<std::size_t>(model.root_link())] = data->X_WR;
  // Joints are stored parent-first, so one pass poses the whole tree.
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joint(j);
    const Eigen::Isometry3d X_WJ = data->X_WL[static_cast<std::size_t>(joint.parent_link)] * joint.X_PJ;
    data->X_WJ[static_cast<std::size_t>(j)] = X_WJ;
    Eigen::Isometry3d X_WC = X_WJ;
    switch (joint.type) {
      case JointType::kFixed: break;
      case JointType::kRevolute:
      case JointType::kContinuous:
        X_WC.linear() = X_WJ.linear() * Eigen::AngleAxisd(joint.Position(q), joint.axis_J).toRotationMatrix();
        break;
      case JointType::kPrismatic:
        X_WC.translation() += X_WJ.linear() * (joint.axis_J * joint.Position(q));
        break;
    }
    data->X_WL[static_cast<std::size_t>(joint.child_link)] = X_WC;
  }
  return KinematicsStatus::kOk;
}

KinematicsStatus ComputePointJacobian(const RobotModel& model, const KinematicsData& data, int link,
                                      const Eigen::Vector3d& p_WO, JacobianColumns columns,
                                      Eigen::Ref<Eigen::Matrix3Xd> J) noexcept {
  if (link < 0 || link >= model.num_links()) return KinematicsStatus::kBadLink;
  const int cols = columns == JacobianColumns::kActuated ? model.num_actuated() : model.num_positions();
  if (J.cols() != cols) return KinematicsStatus::kWrongSize;
  if (!p_WO.allFinite()) return KinematicsStatus::kNonFinite;
  J.setZero();
  for (int j : model.movable_chain(link)) {
    const Joint& joint = model.joint(j);
    // A mimic joint moves with the independent joint it follows: its motion adds to that joint's
    // column, times the chain's multiplier.
    const int source = joint.source_q_index;
    const int c = columns == JacobianColumns::kActuated ? model.joint(model.joint_of_position(source)).actuated_index : source;
    if (c < 0) continue;  // a passive joint (or one following it): not commanded, not part of J
    const Eigen::Isometry3d& X_WJ = data.X_WJ[static_cast<std::size_t>(j)];
    const Eigen::Vector3d a_W = X_WJ.linear() * joint.axis_J;
    if (joint.type == JointType::kPrismatic) {
      J.col(c) += joint.source_multiplier * a_W;
    } else {
      J.col(c) += joint.source_multiplier * a_W.cross(p_WO - X_WJ.translation());
    }
  }
  return KinematicsStatus::kOk;
}

KinematicsStatus ComputeTcpJacobian(const RobotModel& model, const KinematicsData& data,
                                    Eigen::Ref<Eigen::Matrix3Xd> J_G) noexcept {
  return ComputePointJacobian(model, data, model.tcp_link(), TcpPosition(model, data), JacobianColumns::kActuated, J_G);
}

}  // namespace craneguard
