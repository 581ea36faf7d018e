#pragma once
/// @file
/// Forward kinematics and Jacobians on a RobotModel. RT-safe: no allocation after the
/// KinematicsData is built, nothing throws.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "craneguard/model/robot_model.h"

namespace craneguard {

enum class KinematicsStatus { kOk, kWrongSize, kNonFinite, kBadLink };

/// Per-loop workspace for one RobotModel: every pose the kinematics computes.
struct KinematicsData {
  explicit KinematicsData(const RobotModel& model);

  /// Pose of the root link R in world W (e.g. the crane mounted on a truck). Identity by default.
  Eigen::Isometry3d X_WR = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Isometry3d> X_WL;  ///< per link, after ComputeForwardKinematics
  std::vector<Eigen::Isometry3d> X_WJ;  ///< per joint: its joint frame J in W (before its own motion)
};

/// Poses every link for the full joint vector q (size num_positions(): actuated and passive).
/// RT-safe: no allocation. Returns kWrongSize or kNonFinite (and leaves `data` unchanged) on bad q.
KinematicsStatus ComputeForwardKinematics(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                                          KinematicsData* data) noexcept;

/// Which joint-space columns a Jacobian has.
enum class JacobianColumns {
  kActuated,  ///< num_actuated() columns: what the controller commands (passive joints held)
  kAll,       ///< num_positions() columns
};

/// Translational Jacobian J_O of the point O fixed to link `link`, at world position p_WO:
/// v_WO = J_O · q̇. Uses the poses of the last ComputeForwardKinematics call.
/// `J` must already have 3 rows and the column count of `columns`. RT-safe: no allocation.
KinematicsStatus ComputePointJacobian(const RobotModel& model, const KinematicsData& data, int link,
                                      const Eigen::Vector3d& p_WO, JacobianColumns columns,
                                      Eigen::Ref<Eigen::Matrix3Xd> J) noexcept;

/// The TCP position Jacobian J_G (3 × num_actuated) at the origin of model.tcp_link().
KinematicsStatus ComputeTcpJacobian(const RobotModel& model, const KinematicsData& data,
                                    Eigen::Ref<Eigen::Matrix3Xd> J_G) noexcept;

/// p_WG, the TCP position of the last ComputeForwardKinematics call.
inline Eigen::Vector3d TcpPosition(const RobotModel& model, const KinematicsData& data) {
  return data.X_WL[static_cast<std::size_t>(model.tcp_link())].translation();
}

}  // namespace craneguard
