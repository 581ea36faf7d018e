#include "craneguard/model/robot_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

#include "common/number_text.h"
#include "craneguard/common/error.h"

namespace craneguard {

using internal::NumberText;

const char* ToString(JointType type) {
  switch (type) {
    case JointType::kFixed: return "fixed";
    case JointType::kRevolute: return "revolute";
    case JointType::kContinuous: return "continuous";
    case JointType::kPrismatic: return "prismatic";
  }
  return "unknown";
}

RobotModel::RobotModel(std::string name, std::vector<Link> links, std::vector<Joint> joints, std::string tcp_link)
    : name_(std::move(name)), links_(std::move(links)) {
  CG_THROW_UNLESS(!links_.empty(), "robot '", name_, "' has no links");
  const int nl = static_cast<int>(links_.size());
  std::vector<int> parent_joint_of(links_.size(), -1);
  for (std::size_t j = 0; j < joints.size(); ++j) {
    const Joint& jt = joints[j];
    CG_THROW_UNLESS(jt.parent_link >= 0 && jt.parent_link < nl && jt.child_link >= 0 && jt.child_link < nl,
                    "joint '", jt.name, "' names a link that does not exist");
    CG_THROW_UNLESS(parent_joint_of[static_cast<std::size_t>(jt.child_link)] < 0, "link '",
                    links_[static_cast<std::size_t>(jt.child_link)].name, "' is the child of two joints");
    parent_joint_of[static_cast<std::size_t>(jt.child_link)] = static_cast<int>(j);
  }
  int roots = 0;
  for (int l = 0; l < nl; ++l) {
    if (parent_joint_of[static_cast<std::size_t>(l)] < 0) {
      root_link_ = l;
      ++roots;
    }
  }
  CG_THROW_UNLESS(roots == 1, "robot '", name_, "' must have exactly one root link, found ", roots);

  // Breadth-first from the root, so each joint follows its parent link's joint.
  std::vector<std::vector<int>> children(links_.size());
  for (std::size_t j = 0; j < joints.size(); ++j)
    children[static_cast<std::size_t>(joints[j].parent_link)].push_back(static_cast<int>(j));
  std::queue<int> open;
  open.push(root_link_);
  std::vector<int> order;
  while (!open.empty()) {
    const int l = open.front();
    open.pop();
    for (int j : children[static_cast<std::size_t>(l)]) {
      order.push_back(j);
      open.push(joints[static_cast<std::size_t>(j)].child_link);
    }
  }
  CG_THROW_UNLESS(order.size() == joints.size(), "robot '", name_, "' has a kinematic loop");
  for (int j : order) joints_.push_back(joints[static_cast<std::size_t>(j)]);

  // Links in the same tree order (root first), so listings read from the base outwards.
  std::vector<int> new_index(links_.size(), -1);
  std::vector<Link> ordered;
  ordered.reserve(links_.size());
  new_index[static_cast<std::size_t>(root_link_)] = 0;
  ordered.push_back(std::move(links_[static_cast<std::size_t>(root_link_)]));
  for (const Joint& jt : joints_) {
    new_index[static_cast<std::size_t>(jt.child_link)] = static_cast<int>(ordered.size());
    ordered.push_back(std::move(links_[static_cast<std::size_t>(jt.child_link)]));
  }
  links_ = std::move(ordered);
  root_link_ = 0;
  for (Joint& jt : joints_) {
    jt.parent_link = new_index[static_cast<std::size_t>(jt.parent_link)];
    jt.child_link = new_index[static_cast<std::size_t>(jt.child_link)];
  }

  for (auto& l : links_) l.parent_joint = -1;
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    Joint& jt = joints_[j];
    links_[static_cast<std::size_t>(jt.child_link)].parent_joint = static_cast<int>(j);
    jt.q_index = jt.actuated_index = jt.source_q_index = -1;
    jt.source_multiplier = 1.0;
    jt.source_offset = 0.0;
    jt.narrowed_by.clear();
    if (!jt.is_movable()) continue;
    CG_THROW_UNLESS(jt.axis_J.norm() > 1e-9, "joint '", jt.name, "' has a zero axis");
    jt.axis_J.normalize();
    if (jt.type == JointType::kContinuous) {
      jt.lower = -std::numeric_limits<double>::infinity();
      jt.upper = std::numeric_limits<double>::infinity();
    }
    if (jt.is_mimic()) {
      CG_THROW_UNLESS(!jt.passive, "joint '", jt.name, "' mimics '", jt.mimic_joint, "' and cannot also be passive");
      continue;
    }
    jt.q_index = jt.source_q_index = num_positions_++;
    q_to_joint_.push_back(static_cast<int>(j));
    if (!jt.passive) jt.actuated_index = num_actuated_++;
  }
  ResolveMimicJoints();
  ApplyMimicLimits();

  chains_.resize(links_.size());
  for (int l = 0; l < nl; ++l) {
    std::vector<int> chain;
    for (int j = links_[static_cast<std::size_t>(l)].parent_joint; j >= 0;
         j = links_[static_cast<std::size_t>(joints_[static_cast<std::size_t>(j)].parent_link)].parent_joint) {
      if (joints_[static_cast<std::size_t>(j)].is_movable()) chain.push_back(j);
    }
    std::reverse(chain.begin(), chain.end());
    chains_[static_cast<std::size_t>(l)] = std::move(chain);
  }

  if (tcp_link.empty()) {
    // Without a stated TCP, take the deepest leaf along actuated joints: the usual tool flange.
    int best = root_link_;
    std::size_t best_depth = 0;
    for (int l = 0; l < nl; ++l) {
      std::size_t depth = 0;
      for (int j : chains_[static_cast<std::size_t>(l)]) depth += joints_[static_cast<std::size_t>(j)].actuated_index >= 0 ? 1 : 0;
      if (depth > best_depth) { best = l; best_depth = depth; }
    }
    tcp_link_ = best;
  } else {
    tcp_link_ = FindLink(tcp_link);
    CG_THROW_UNLESS(tcp_link_ >= 0, "TCP link '", tcp_link, "' is not a link of robot '", name_, "'");
  }
}

void RobotModel::ResolveMimicJoints() {
  for (Joint& jt : joints_) {
    if (!jt.is_movable() || !jt.is_mimic()) continue;
    // Walk the chain mimic → leader → … to an independent joint, composing
    // q_this = m · q_at + o with q_at = multiplier · q_leader + offset at each step.
    double m = 1.0, o = 0.0;
    std::vector<std::string> path{jt.name};
    const Joint* at = &jt;
    while (at->is_mimic()) {
      CG_THROW_UNLESS(at->mimic_joint != at->name, "joint '", at->name, "' mimics itself");
      const int l = FindJoint(at->mimic_joint);
      CG_THROW_UNLESS(l >= 0, "joint '", at->name, "' mimics '", at->mimic_joint, "', which is not a joint of robot '", name_, "'");
      const Joint& leader = joints_[static_cast<std::size_t>(l)];
      CG_THROW_UNLESS(leader.is_movable(), "joint '", at->name, "' mimics '", leader.name, "', a fixed joint");
      o += m * at->mimic_offset;
      m *= at->mimic_multiplier;
      const bool loop = std::find(path.begin(), path.end(), leader.name) != path.end();
      path.push_back(leader.name);
      if (loop) {
        std::string chain;
        for (const auto& n : path) chain += (chain.empty() ? "" : " -> ") + n;
        throw ArgumentError("the mimic chain from joint '" + jt.name + "' comes back on itself (" + chain + ")");
      }
      at = &leader;
    }
    jt.source_q_index = at->q_index;
    jt.source_multiplier = m;
    jt.source_offset = o;
  }
}

void RobotModel::ApplyMimicLimits() {
  for (Joint& jt : joints_) {
    jt.declared_lower = jt.lower;
    jt.declared_upper = jt.upper;
    jt.declared_max_velocity = jt.max_velocity;
  }
  constexpr double kTolerance = 1e-9;  // rad or m: rounding in a description's numbers
  for (const Joint& mimic : joints_) {
    if (!mimic.is_movable() || !mimic.is_mimic()) continue;
    Joint& source = joints_[static_cast<std::size_t>(q_to_joint_[static_cast<std::size_t>(mimic.source_q_index)])];
    const double m = mimic.source_multiplier, o = mimic.source_offset;
    bool narrowed = false;
    if (std::isfinite(mimic.max_velocity) && m != 0.0) {
      const double v = mimic.max_velocity / std::abs(m);
      if (v < source.max_velocity) {
        source.max_velocity = v;
        narrowed = true;
      }
    }
    if (mimic.type != JointType::kContinuous) {
      // The leader's positions that keep the mimic within its own limits.
      double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
      if (m != 0.0) {
        const double a = (mimic.lower - o) / m, b = (mimic.upper - o) / m;
        lo = std::min(a, b);
        hi = std::max(a, b);
      } else if (!(o >= mimic.lower - kTolerance && o <= mimic.upper + kTolerance)) {
        lo = hi = std::numeric_limits<double>::quiet_NaN();
      }
      const double from = std::max(lo, source.declared_lower), to = std::min(hi, source.declared_upper);
      if (!(to - from > kTolerance)) {
        const double a = m * source.declared_lower + o, b = m * source.declared_upper + o;
        AddWarning("mimic joint '" + mimic.name + "' reaches [" + NumberText(std::min(a, b)) + ", " + NumberText(std::max(a, b)) +
                   "] over '" + source.name + "' from " + NumberText(source.declared_lower) + " to " + NumberText(source.declared_upper) +
                   ", but its own limits [" + NumberText(mimic.lower) + ", " + NumberText(mimic.upper) +
                   "] hold at no more than one position there (they contradict its multiplier " + NumberText(m) +
                   "): they are left out, and '" + source.name + "' keeps its range");
      } else {
        if (lo > source.lower + kTolerance) { source.lower = lo; narrowed = true; }
        if (hi < source.upper - kTolerance) { source.upper = hi; narrowed = true; }
        CG_THROW_UNLESS(source.lower <= source.upper, "the mimic joints following '", source.name,
                        "' leave it no range: '", mimic.name, "' keeps its own limits only with '", source.name, "' in [",
                        NumberText(lo), ", ", NumberText(hi), "], outside what the others allow");
      }
    }
    if (narrowed) source.narrowed_by.push_back(mimic.name);
  }
}

int RobotModel::FindLink(const std::string& name) const {
  for (std::size_t i = 0; i < links_.size(); ++i)
    if (links_[i].name == name) return static_cast<int>(i);
  return -1;
}

int RobotModel::FindJoint(const std::string& name) const {
  for (std::size_t i = 0; i < joints_.size(); ++i)
    if (joints_[i].name == name) return static_cast<int>(i);
  return -1;
}

Eigen::VectorXd RobotModel::lower_limits() const {
  Eigen::VectorXd v(num_positions_);
  for (const auto& j : joints_)
    if (j.q_index >= 0) v[j.q_index] = j.lower;
  return v;
}

Eigen::VectorXd RobotModel::upper_limits() const {
  Eigen::VectorXd v(num_positions_);
  for (const auto& j : joints_)
    if (j.q_index >= 0) v[j.q_index] = j.upper;
  return v;
}

Eigen::VectorXd RobotModel::velocity_limits() const {
  Eigen::VectorXd v(num_positions_);
  for (const auto& j : joints_)
    if (j.q_index >= 0) v[j.q_index] = j.max_velocity;
  return v;
}

}  // namespace craneguard
