#include "craneguard/sim/motion_smoothness.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace craneguard {

int GoalSmoothness::total_joint_speed_reversals() const {
  return std::accumulate(joint_speed_reversals.begin(), joint_speed_reversals.end(), 0);
}

SmoothnessMeter::SmoothnessMeter(std::vector<double> max_speed, double margin)
    : max_speed_(std::move(max_speed)), margin_(margin) {}

void SmoothnessMeter::Start(const Eigen::Vector3d& p_WG_start, const Eigen::Vector3d& p_WG_goal) {
  const std::size_t n = max_speed_.size();
  goal_ = GoalSmoothness{};
  goal_.joint_speed_reversals.assign(n, 0);
  goal_.peak_joint_acceleration.assign(n, 0.0);
  goal_.straight_line = (p_WG_goal - p_WG_start).norm();
  goal_WG_ = p_WG_goal;
  last_WG_ = p_WG_start;
  top_z_ = std::max(p_WG_start.z(), p_WG_goal.z());
  sign_.assign(n, 0);
  last_q_dot_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n));
  has_last_ = false;
  retreating_ = false;
  extreme_ = std::numeric_limits<double>::infinity();
}

void SmoothnessMeter::Observe(double t, const Eigen::Ref<const Eigen::VectorXd>& q_dot, const Eigen::Vector3d& p_WG,
                              double clearance) {
  const std::size_t n = std::min(max_speed_.size(), static_cast<std::size_t>(q_dot.size()));
  for (std::size_t j = 0; j < n; ++j) {
    const double v = q_dot[static_cast<Eigen::Index>(j)];
    const double threshold = kReversalSpeedFraction * max_speed_[j];
    const int s = v > threshold ? 1 : (v < -threshold ? -1 : 0);
    if (s != 0) {
      if (sign_[j] != 0 && s != sign_[j]) ++goal_.joint_speed_reversals[j];
      sign_[j] = s;
    }
    if (has_last_ && t > last_t_)
      goal_.peak_joint_acceleration[j] =
          std::max(goal_.peak_joint_acceleration[j], std::abs(v - last_q_dot_[static_cast<Eigen::Index>(j)]) / (t - last_t_));
    last_q_dot_[static_cast<Eigen::Index>(j)] = v;
  }
  last_t_ = t;
  has_last_ = true;

  goal_.path_length += (p_WG - last_WG_).norm();
  last_WG_ = p_WG;
  goal_.path_ratio = goal_.straight_line >= 1e-3 ? goal_.path_length / goal_.straight_line : 1.0;
  goal_.height_overshoot = std::max(goal_.height_overshoot, p_WG.z() - top_z_);

  if (!std::isfinite(clearance)) return;
  if (!retreating_) {
    extreme_ = std::min(extreme_, clearance);
    if (extreme_ < margin_ && clearance >= extreme_ + kApproachRetreatHysteresis) {
      retreating_ = true;
      extreme_ = clearance;
    }
  } else {
    extreme_ = std::max(extreme_, clearance);
    if (clearance < margin_ && clearance <= extreme_ - kApproachRetreatHysteresis) {
      ++goal_.approach_retreat_cycles;
      retreating_ = false;
      extreme_ = clearance;
    }
  }
}

GoalSmoothness CombineSmoothness(const std::vector<GoalSmoothness>& goals) {
  GoalSmoothness all;
  for (const GoalSmoothness& g : goals) {
    const std::size_t n = g.joint_speed_reversals.size();
    all.joint_speed_reversals.resize(std::max(all.joint_speed_reversals.size(), n), 0);
    all.peak_joint_acceleration.resize(std::max(all.peak_joint_acceleration.size(), n), 0.0);
    for (std::size_t j = 0; j < n; ++j) {
      all.joint_speed_reversals[j] += g.joint_speed_reversals[j];
      all.peak_joint_acceleration[j] = std::max(all.peak_joint_acceleration[j], g.peak_joint_acceleration[j]);
    }
    all.path_length += g.path_length;
    all.straight_line += g.straight_line;
    all.path_ratio = std::max(all.path_ratio, g.path_ratio);
    all.height_overshoot = std::max(all.height_overshoot, g.height_overshoot);
    all.approach_retreat_cycles += g.approach_retreat_cycles;
  }
  return all;
}

}  // namespace craneguard
