#include "craneguard/sim/crane_sim.h"

#include <cmath>

#include "craneguard/common/error.h"
#include "craneguard/kinematics/inverse_kinematics.h"

namespace craneguard {

CraneSim::CraneSim(const RobotModel& model, const Eigen::VectorXd& q0, ActuatorParams params)
    : model_(&model), params_(params), q_(q0), kin_(model), J_G_(3, model.num_actuated()) {
  params_.Validate("actuators");
  CG_THROW_UNLESS(q0.size() == model.num_positions(), "the start configuration has ", q0.size(), " values, the model ", model.num_positions(), " positions");
  const int n = model.num_actuated();
  v_ = Eigen::VectorXd::Zero(n);
  v_max_.resize(n);
  lo_.resize(n);
  hi_.resize(n);
  for (const Joint& j : model.joints()) {
    if (j.actuated_index < 0) continue;
    v_max_[j.actuated_index] = std::isfinite(j.max_velocity) ? j.max_velocity : 1.0;
    lo_[j.actuated_index] = j.lower;
    hi_[j.actuated_index] = j.upper;
  }
  CG_THROW_UNLESS(n <= 8, "at most 8 actuated joints");
  active_u_ = Eigen::VectorXd::Zero(n);
  // The two passive hinges: the first one is the pitch hinge (across the boom), the second roll.
  for (const Joint& j : model.joints()) {
    if (!j.passive) continue;
    if (pitch_q_ < 0) pitch_q_ = j.q_index;
    else if (roll_q_ < 0) roll_q_ = j.q_index;
  }
  UpdatePassiveJoints();
  ComputeForwardKinematics(model, q_, &kin_);
  ComputeTcpJacobian(model, kin_, J_G_);
  v_tcp_prev_ = J_G_ * v_;
}

void CraneSim::UpdatePassiveJoints() noexcept {
  if (pitch_q_ < 0) return;
  // Plumb angles for the current booms, then the pendulum's tilt on top.
  q_[pitch_q_] = 0.0;
  if (roll_q_ >= 0) q_[roll_q_] = 0.0;
  Eigen::VectorXd& q = q_;
  ComputeForwardKinematics(*model_, q, &kin_);
  const Joint& jp = model_->joint(model_->joint_of_position(pitch_q_));
  const double plumb = PlumbAngle(jp, kin_.X_WJ[static_cast<std::size_t>(&jp - model_->joints().data())]);
  q[pitch_q_] = std::clamp(plumb + beta_p_, jp.lower, jp.upper);
  if (roll_q_ >= 0) {
    const Joint& jr = model_->joint(model_->joint_of_position(roll_q_));
    q[roll_q_] = std::clamp(beta_r_, jr.lower, jr.upper);
  }
}

void CraneSim::Advance(const Eigen::Ref<const Eigen::VectorXd>& u, double duration, SimStepObserver* observer) noexcept {
  if (u.size() != v_.size() || !u.allFinite()) return;
  // The delay line: the command reaches the valves command_delay from now. When it is full the
  // oldest command takes effect early (never more than kMaxInFlight in flight).
  if (queue_size_ == kMaxInFlight) {
    active_u_ = queue_u_[static_cast<std::size_t>(queue_head_)];
    queue_head_ = (queue_head_ + 1) % kMaxInFlight;
    --queue_size_;
  }
  const int tail = (queue_head_ + queue_size_) % kMaxInFlight;
  queue_u_[static_cast<std::size_t>(tail)] = u;
  queue_at_[static_cast<std::size_t>(tail)] = t_ + params_.command_delay;
  ++queue_size_;
  const int steps = std::max(1, static_cast<int>(std::lround(duration / params_.step)));
  const double dt = duration / steps;
  const double g = 9.81, L = params_.pendulum_length;
  const double c = 2.0 * params_.pendulum_damping * std::sqrt(g / L);  // damping ratio → rate
  for (int s = 0; s < steps; ++s) {
    while (queue_size_ > 0 && t_ >= queue_at_[static_cast<std::size_t>(queue_head_)] - 1e-12) {
      active_u_ = queue_u_[static_cast<std::size_t>(queue_head_)];
      queue_head_ = (queue_head_ + 1) % kMaxInFlight;
      --queue_size_;
    }
    for (int j = 0; j < v_.size(); ++j) v_[j] = LagStep(v_[j], ValveFlow(active_u_[j], v_max_[j], params_), v_max_[j], dt, params_);
    for (const Joint& joint : model_->joints()) {
      const int a = joint.actuated_index;
      if (a < 0) continue;
      double& qa = q_[joint.q_index];
      qa += v_[a] * dt;
      if (qa >= hi_[a]) {
        if (v_[a] > 0) NoteEndStop(static_cast<int>(&joint - model_->joints().data()), v_[a] / v_max_[a]);
        qa = hi_[a];
        v_[a] = std::min(v_[a], 0.0);
      }
      if (qa <= lo_[a]) {
        if (v_[a] < 0) NoteEndStop(static_cast<int>(&joint - model_->joints().data()), -v_[a] / v_max_[a]);
        qa = lo_[a];
        v_[a] = std::max(v_[a], 0.0);
      }
    }
    // The pendulum, driven by the TCP's acceleration in the boom's horizontal frame.
    ComputeForwardKinematics(*model_, q_, &kin_);
    ComputeTcpJacobian(*model_, kin_, J_G_);
    const Eigen::Vector3d v_tcp = J_G_ * v_;
    a_tcp_ = (v_tcp - v_tcp_prev_) / dt;
    const Eigen::Vector3d& a_tcp = a_tcp_;
    v_tcp_prev_ = v_tcp;
    if (pitch_q_ >= 0) {
      const Joint& jp = model_->joint(model_->joint_of_position(pitch_q_));
      const Eigen::Vector3d hinge = kin_.X_WJ[static_cast<std::size_t>(&jp - model_->joints().data())].linear() * jp.axis_J;
      const Eigen::Vector3d lateral = Eigen::Vector3d(hinge.x(), hinge.y(), 0).normalized();
      const Eigen::Vector3d forward = lateral.cross(Eigen::Vector3d::UnitZ());  // horizontal, along the boom
      const double a_f = a_tcp.dot(forward), a_l = a_tcp.dot(lateral);
      // A positive pitch angle (about the lateral hinge) puts the load behind (−forward) and a
      // positive roll to +lateral: the load lags the TCP's acceleration.
      beta_p_dot_ += (-(g / L) * std::sin(beta_p_) + (a_f / L) * std::cos(beta_p_) - c * beta_p_dot_) * dt;
      beta_p_ += beta_p_dot_ * dt;
      beta_r_dot_ += (-(g / L) * std::sin(beta_r_) - (a_l / L) * std::cos(beta_r_) - c * beta_r_dot_) * dt;
      beta_r_ += beta_r_dot_ * dt;
      beta_p_ = std::clamp(beta_p_, -1.0, 1.0);
      beta_r_ = std::clamp(beta_r_, -1.0, 1.0);
    }
    UpdatePassiveJoints();
    t_ += dt;
    if (observer) observer->OnStep(*this);
  }
}

void CraneSim::NoteEndStop(int joint, double fraction) noexcept {
  if (!(fraction > kEndStopImpactFraction)) return;  // a crawl into the stop: what the cushioning is for
  ++impacts_.count;
  if (fraction > impacts_.worst_fraction) {
    impacts_.worst_fraction = fraction;
    impacts_.worst_joint = joint;
    impacts_.worst_t = t_;
  }
}

}  // namespace craneguard
