#pragma once
/// @file
/// Numerical TCP inverse kinematics and the resting angles of the free-hanging grabber.

#include <Eigen/Core>

#include "craneguard/kinematics/kinematics.h"

namespace craneguard {

struct IkOptions {
  int max_iterations = 200;
  double tolerance = 1e-4;   ///< m, on the TCP position
  double damping = 0.05;     ///< damped least squares λ
  double max_step = 0.2;     ///< rad or m per joint per iteration
};

/// Moves the actuated joints of q (passive ones untouched) so the TCP reaches p_WG, by damped
/// least squares on J_G, clamping to joint limits. Returns the final TCP error in meters. Not
/// real-time (it loops until converged).
double SolveTcpPosition(const RobotModel& model, const Eigen::Vector3d& p_WG, Eigen::VectorXd* q,
                        const IkOptions& options = {});

/// Sets every passive joint of q to the angle at which the body below it hangs plumb: each hinge
/// turns its child's z axis as close to world "up" as its axis allows (the static equilibrium
/// of a load whose centre of mass lies on the −z axis of the last passive link).
void SetPlumbPassiveAngles(const RobotModel& model, Eigen::VectorXd* q);

/// The angle of a revolute hinge with joint frame X_WJ at which its child's z axis points as close
/// to world "up" as the hinge allows (unclamped). RT-safe.
double PlumbAngle(const Joint& hinge, const Eigen::Isometry3d& X_WJ) noexcept;

}  // namespace craneguard
