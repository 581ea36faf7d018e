#pragma once
/// @file
/// How much nearer a point of the swinging load can come to something while the load swings
/// within an amplitude, in every direction it can move: sideways as it swings, and down (or up)
/// as it tilts — a grabber's claw tip beside the hinge's plumb line drops towards the ground as
/// the grabber tilts, where the ground's normal is vertical and a horizontal-only allowance
/// reads nothing. The safety filter takes this off each swinging point's clearance.
///
/// A point at r from the hinge, r₀ = R₀ᵀr where it would hang plumb (R₀: the load's rotation
/// from plumb). Turned to any R₁ whose turn from plumb is ψ ≤ A about an axis û in the plane of
/// the hinges' axes, it comes nearer along n̂ by n̂·(r − r₀) − n̂·(R₁ − I)r₀, and by Rodrigues'
/// formula
///   −n̂·(R₁ − I)r₀ = −sin ψ û·(r₀ × n̂) + (1 − cos ψ)(n̂·r₀ − (û·n̂)(û·r₀))
///                ≤ sin A |P(r₀ × n̂)| + (1 − cos A) max(0, n̂·r₀ + |Pn̂||Pr₀|),
/// P the projection on the hinges' plane. Two hinges turned one after the other (b₁, b₂ with
/// b₁² + b₂² ≤ A², orthogonal axes through one point) are one turn about an axis off that plane by
/// at most |b₁b₂|/2 ≤ A²/4 rad (Baker–Campbell–Hausdorff to second order): |r₀| times it is added.
/// For a point plumb below the hinge this is r(β·n̂_h + A|n̂_h|) plus terms of order A².

#include <array>

#include <Eigen/Core>

#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/robot_model.h"

namespace craneguard {

struct SwingAllowance {
  double back = 0;     ///< m, n̂·(r − r₀): how far it is now displaced away along n̂ (it may swing back)
  double across = 0;   ///< m, |P(r₀ × n̂)|: approach per unit sin A
  double outward = 0;  ///< m, max(0, n̂·r₀ + |Pn̂||Pr₀|): approach per unit (1 − cos A)
  double lever = 0;    ///< m, |r₀|: times A²/4 for two hinges composed

  /// The most the point comes nearer along n̂ with the load within amplitude A (rad, [0, π]),
  /// given sin(min(A, π/2)), 1 − cos A and A²/4 (the same for every point of a cycle). May be
  /// negative (it can only move away).
  double Approach(double sin_A, double one_minus_cos_A, double quarter_A2) const noexcept {
    return back + across * sin_A + outward * one_minus_cos_A + lever * quarter_A2;
  }
  double Approach(double A) const noexcept;
};

/// The hinges' plane: an orthonormal basis of the span of the passive hinges' world axes.
struct SwingPlane {
  std::array<Eigen::Vector3d, 3> basis;
  int dims = 0;
  /// Adds an axis (W); ignored when within the span already.
  void Add(const Eigen::Vector3d& axis_W) noexcept;
  /// |Pv|.
  double ProjectedNorm(const Eigen::Vector3d& v_W) const noexcept;
};

/// Where the load hangs now against plumb: from every passive hinge j its turn δ_j from the angle
/// at which the load would hang plumb (inverse_kinematics.h PlumbAngle), about its world axis.
struct LoadSwing {
  Eigen::Vector3d p_W_hinge = Eigen::Vector3d::Zero();  ///< the first passive hinge's origin (W)
  /// The tilt as a horizontal vector (rad; the displacement per metre below the hinge), Σ δ_j ẑ × a_j.
  Eigen::Vector3d beta = Eigen::Vector3d::Zero();
  /// The rotation from plumb, R₀ = E_n ⋯ E₁ (E_j the turn δ_j about a_j, the leaf's last).
  Eigen::Matrix3d R_0 = Eigen::Matrix3d::Identity();
  SwingPlane plane;
  bool any = false;  ///< the model has a passive hinge
};
/// The model's passive revolute joints at q (kin computed at q). No allocation.
LoadSwing LoadSwingOf(const RobotModel& model, const KinematicsData& kin, const Eigen::Ref<const Eigen::VectorXd>& q) noexcept;

/// For the point at r_W from the hinge (W), the direction n_W it must not approach against
/// (unit, from the obstacle to the point), and the load's rotation from plumb R_0 (W).
SwingAllowance SwingAllowanceOf(const Eigen::Vector3d& r_W, const Eigen::Vector3d& n_W, const Eigen::Matrix3d& R_0,
                                const SwingPlane& plane) noexcept;

}  // namespace craneguard
