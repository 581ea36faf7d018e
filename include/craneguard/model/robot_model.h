#pragma once
/// @file
/// The robot description after loading: a tree of links and joints with limits and collision
/// geometry. Immutable once built; per-cycle state lives in KinematicsData.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard {

enum class JointType { kFixed, kRevolute, kContinuous, kPrismatic };

/// "fixed", "revolute", "continuous" or "prismatic".
const char* ToString(JointType type);

struct Joint {
  std::string name;
  JointType type = JointType::kFixed;
  int parent_link = -1;  ///< index into RobotModel::links()
  int child_link = -1;
  /// Pose of the joint frame J in the parent link frame P (the URDF <origin>). The child link
  /// frame C equals J moved by the joint: X_PC = X_PJ · Motion(q).
  Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis_J = Eigen::Vector3d::UnitX();  ///< unit axis, in J (= in C)
  /// The limits in force: rad or m (-inf, +inf for continuous joints) and rad/s or m/s (+inf when
  /// the description gives none). RobotModel narrows an independent joint's to keep every mimic
  /// joint following it within that joint's own limits (see `declared_*` and `narrowed_by`).
  double lower = 0.0;
  double upper = 0.0;
  double max_velocity = 0.0;
  /// A non-actuated joint the controller cannot command but reads from a sensor (the grabber's
  /// free swing axes). Marked in the URDF's <craneguard> element.
  bool passive = false;
  /// A mimic joint (URDF <mimic>) has no coordinate of its own: its position is
  /// mimic_multiplier · (position of joint `mimic_joint`) + mimic_offset. Empty: an independent joint.
  std::string mimic_joint;
  double mimic_multiplier = 1.0;
  double mimic_offset = 0.0;  ///< rad or m
  int q_index = -1;         ///< position in the full joint vector q; -1 for fixed and mimic joints
  int actuated_index = -1;  ///< position in the actuated subset; -1 for fixed, passive or mimic
  /// Set by RobotModel for a mimic joint, its chain of mimics resolved: the joint's position is
  /// source_multiplier · q[source_q_index] + source_offset, source_q_index the independent joint
  /// at the chain's end. An independent movable joint has its own q_index, 1 and 0.
  int source_q_index = -1;
  double source_multiplier = 1.0;
  double source_offset = 0.0;
  /// Set by RobotModel: the limits as described, before narrowing (equal to lower, upper and
  /// max_velocity unless `narrowed_by` names a mimic joint).
  double declared_lower = 0.0;
  double declared_upper = 0.0;
  double declared_max_velocity = 0.0;
  /// Set by RobotModel for an independent joint: the mimic joints whose own position or velocity
  /// limits narrowed its range or speed (a mimic joint's stop stops its leader too).
  std::vector<std::string> narrowed_by;

  bool is_movable() const { return type != JointType::kFixed; }
  bool is_mimic() const { return !mimic_joint.empty(); }
  /// The joint's position (rad or m) in the full joint vector q. A movable joint only.
  double Position(const Eigen::Ref<const Eigen::VectorXd>& q) const {
    return source_multiplier * q[source_q_index] + source_offset;
  }
};

/// One file or primitive that makes up a link's collision geometry.
struct GeometrySource {
  std::string description;  ///< the URI, or e.g. "box 0.1 0.2 0.3"
  std::string path;         ///< resolved file path; empty for primitives
  std::size_t triangles = 0;
};

struct Link {
  std::string name;
  int parent_joint = -1;  ///< -1 for the root link
  /// All collision geometry of the link, in the link frame L, meters (URDF scale and collision
  /// origins applied). Empty when the link has none.
  TriangleMesh collision_mesh;
  std::vector<GeometrySource> collision_sources;
  bool collision_from_visual = false;  ///< no <collision>, so the <visual> geometry stands in
};

class RobotModel {
 public:
  RobotModel() = default;

  /// Builds the model from links and joints in any order; sorts joints so that every joint comes
  /// after the joint of its parent link and assigns q and actuated indices in that order.
  /// Resolves mimic joints to the independent joint at the end of their chain, and narrows that
  /// joint's range and speed so each mimic joint stays within its own limits: q_mimic =
  /// m · q + o within [lower, upper] and |m| · q_dot within max_velocity. A mimic whose own
  /// range holds at no more than one position of its leader's (limits that contradict its
  /// multiplier, e.g. a mirrored finger limited to the other side) cannot be what the mechanism
  /// does: its range is left out, with a warning.
  /// @throws ArgumentError when the links and joints do not form one tree, a mimic joint names
  ///         no movable joint, itself, or a chain of mimics that comes back to itself, or the
  ///         mimics of one joint together leave it no range.
  RobotModel(std::string name, std::vector<Link> links, std::vector<Joint> joints, std::string tcp_link);

  const std::string& name() const { return name_; }
  const std::vector<Link>& links() const { return links_; }
  const std::vector<Joint>& joints() const { return joints_; }
  const Link& link(int i) const { return links_[static_cast<std::size_t>(i)]; }
  const Joint& joint(int i) const { return joints_[static_cast<std::size_t>(i)]; }
  int num_links() const { return static_cast<int>(links_.size()); }
  int num_joints() const { return static_cast<int>(joints_.size()); }
  /// Size of the full joint vector q (actuated and passive movable joints; a mimic joint follows
  /// its leader and has no entry).
  int num_positions() const { return num_positions_; }
  /// Number of actuated joints: the columns of J_G and J_O.
  int num_actuated() const { return num_actuated_; }
  int root_link() const { return root_link_; }
  /// The link whose origin is the tool centre point G.
  int tcp_link() const { return tcp_link_; }

  /// Index of the link or joint with that name, or -1.
  int FindLink(const std::string& name) const;
  int FindJoint(const std::string& name) const;
  /// Index into `joints()` of the joint at q index i.
  int joint_of_position(int q_index) const { return q_to_joint_[static_cast<std::size_t>(q_index)]; }
  /// Movable joints between the root and link i, root first (indices into joints()).
  const std::vector<int>& movable_chain(int link) const { return chains_[static_cast<std::size_t>(link)]; }

  /// Lower/upper position limits and velocity limits over the full q (±inf where unlimited).
  Eigen::VectorXd lower_limits() const;
  Eigen::VectorXd upper_limits() const;
  Eigen::VectorXd velocity_limits() const;

  /// Non-fatal problems met while loading (e.g. a missing visual mesh).
  const std::vector<std::string>& warnings() const { return warnings_; }
  void AddWarning(std::string w) { warnings_.push_back(std::move(w)); }

 private:
  void ResolveMimicJoints();
  void ApplyMimicLimits();

  std::string name_;
  std::vector<Link> links_;
  std::vector<Joint> joints_;
  std::vector<int> q_to_joint_;
  std::vector<std::vector<int>> chains_;
  int num_positions_ = 0;
  int num_actuated_ = 0;
  int root_link_ = -1;
  int tcp_link_ = -1;
  std::vector<std::string> warnings_;
};

}  // namespace craneguard
