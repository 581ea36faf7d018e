#include "craneguard/control/apf_controller.h"

#include <array>
#include <cmath>

#include <Eigen/Dense>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/kinematics/inverse_kinematics.h"

namespace craneguard {

void ApfParams::Validate(const std::string& where) const {
  auto positive = [&](double v, const char* key) {
    if (!(v > 0) || !std::isfinite(v)) throw LoadError(where + "." + key, "must be a finite number > 0, got " + std::to_string(v));
  };
  positive(k_v, "k_v");
  positive(mu, "mu");
  positive(rho_o, "rho_o");
  positive(p_dot_max, "p_dot_max");
  positive(damping, "damping");
  positive(goal_tolerance, "goal_tolerance");
  positive(control_period, "control_period");
  if (!(control_period >= 1e-3 && control_period <= 0.1)) throw LoadError(where + ".control_period", "must be in [0.001, 0.1] s");
  if (!(p_ddot_max >= 0) || !std::isfinite(p_ddot_max)) throw LoadError(where + ".p_ddot_max", "must be ≥ 0 (0 disables it)");
  if (!(max_recovery_speed >= 0)) throw LoadError(where + ".max_recovery_speed", "must be ≥ 0 m/s");
  if (!(stop_ramp_time >= 0 && stop_ramp_time < 10)) throw LoadError(where + ".stop_ramp_time", "must be in [0, 10) s");
  if (!(goal_fade >= 0 && goal_fade <= 5)) throw LoadError(where + ".goal_fade", "must be in [0, 5] m (0: the paper's full repulsion)");
  if (!(joint_limit_gain >= 0 && joint_limit_gain <= 10)) throw LoadError(where + ".joint_limit_gain", "must be in [0, 10] 1/s (0: no joint-limit term)");
  if (!(joint_limit_band > 0 && joint_limit_band < 0.5)) throw LoadError(where + ".joint_limit_band", "must be in (0, 0.5), a fraction of each joint's range");
  if (!(d_safe >= 0) || d_safe >= rho_o) throw LoadError(where + ".d_safe", "must be in [0, rho_o)");
}

ApfParams LoadApfParams(const std::string& yaml_file, const std::string& section) {
  const auto root = internal::YamlReader::LoadFile(yaml_file);
  ApfParams p;
  if (!root.Has(section)) return p;
  const auto r = root.Child(section);
  r.CheckKeys({"k_v", "mu", "rho_o", "p_dot_max", "damping", "goal_tolerance", "safety_layer", "d_safe", "control_period", "p_ddot_max", "max_recovery_speed", "stop_ramp_time", "goal_fade", "joint_limit_gain", "joint_limit_band", "margin_brake"});
  p.k_v = r.Double("k_v", p.k_v);
  p.mu = r.Double("mu", p.mu);
  p.rho_o = r.Double("rho_o", p.rho_o);
  p.p_dot_max = r.Double("p_dot_max", p.p_dot_max);
  p.damping = r.Double("damping", p.damping);
  p.goal_tolerance = r.Double("goal_tolerance", p.goal_tolerance);
  p.safety_layer = r.Bool("safety_layer", p.safety_layer);
  p.d_safe = r.Double("d_safe", p.d_safe);
  p.control_period = r.Double("control_period", p.control_period);
  p.p_ddot_max = r.Double("p_ddot_max", p.p_ddot_max);
  p.max_recovery_speed = r.Double("max_recovery_speed", p.max_recovery_speed);
  p.stop_ramp_time = r.Double("stop_ramp_time", p.stop_ramp_time);
  p.goal_fade = r.Double("goal_fade", p.goal_fade);
  p.joint_limit_gain = r.Double("joint_limit_gain", p.joint_limit_gain);
  p.joint_limit_band = r.Double("joint_limit_band", p.joint_limit_band);
  p.margin_brake = r.Bool("margin_brake", p.margin_brake);
  p.Validate(r.Where());
  return p;
}

Eigen::Vector3d RepulsiveVelocity(double rho, const Eigen::Vector3d& nhat, double mu, double rho_o) {
  if (!(rho <= rho_o)) return Eigen::Vector3d::Zero();
  const double r = std::max(rho, 1e-3);  // at contact the field is unbounded; (7) bounds it anyway
  return mu * (1.0 / r - 1.0 / rho_o) / (r * r) * nhat;  // eq. (5)
}

Eigen::Vector3d BoundVelocity(const Eigen::Vector3d& p_dot, double p_dot_max) {
  const double biggest = p_dot.cwiseAbs().maxCoeff();
  return biggest > p_dot_max ? Eigen::Vector3d(p_dot * (p_dot_max / biggest)) : p_dot;  // eq. (7)
}

Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMaxControlledJoints, 3> DampedPseudoInverse(const PointJacobian& J, double lambda) {
  const Eigen::Matrix3d JJt = J * J.transpose() + lambda * lambda * Eigen::Matrix3d::Identity();
  return J.transpose() * JJt.inverse();
}

namespace {
SafetyFilterParams FilterParams(const ApfParams& p) {
  p.Validate("controller");
  SafetyFilterParams f;
  f.d_safe = p.d_safe;
  f.max_recovery_speed = p.max_recovery_speed;
  f.p_ddot_max = p.p_ddot_max > 0 ? p.p_ddot_max : 0.5;
  f.control_period = p.control_period;
  f.margin_brake = p.margin_brake;
  return f;
}
}  // namespace

ApfController::ApfController(const RobotModel& model, ApfParams params, const ActuatorParams& actuators,
                             const ActuatorUncertainty& uncertainty)
    : model_(&model), params_(params), filter_(model, actuators, FilterParams(params), uncertainty) {
  CG_THROW_UNLESS(model.num_actuated() <= kMaxControlledJoints, "at most ", kMaxControlledJoints, " actuated joints");
  // Links whose chain from the root passes the TCP link are end-effector links.
  end_effector_.assign(static_cast<std::size_t>(model.num_links()), false);
  for (int l = 0; l < model.num_links(); ++l) {
    for (int k = l; k >= 0;) {
      if (k == model.tcp_link()) {
        end_effector_[static_cast<std::size_t>(l)] = true;
        break;
      }
      const int j = model.link(k).parent_joint;
      k = j < 0 ? -1 : model.joint(j).parent_link;
    }
  }
  const int n = model.num_actuated();
  q_dot_max_.resize(n);
  q_lo_.resize(n);
  q_hi_.resize(n);
  q_dot_last_ = JointVector::Zero(n);
  q_dot_stop_start_ = JointVector::Zero(n);
  for (const Joint& j : model.joints()) {
    if (j.actuated_index < 0) continue;
    q_dot_max_[j.actuated_index] = j.max_velocity;
    q_lo_[j.actuated_index] = j.lower;
    q_hi_[j.actuated_index] = j.upper;
  }
}

void ApfController::Step(const CollisionWorld& world, const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Vector3d& p_WGd,
                         bool avoidance, Eigen::Ref<Eigen::VectorXd> q_dot_command, ApfStepInfo* info) noexcept {
  Step(world.kinematics(), world.pairs(), world.results(), q, p_WGd, avoidance, q_dot_command, info);
}

bool ApfController::StopStep(Eigen::Ref<Eigen::VectorXd> q_dot_command) noexcept {
  if (!stopping_) {
    stopping_ = true;
    stop_cycles_ = 0;
    q_dot_stop_start_ = q_dot_last_;
    p_dot_stop_start_ = p_dot_last_;
  }
  const double ramp = params_.stop_ramp_time > 0 ? params_.stop_ramp_time : params_.control_period;
  // From the cycle count, not by repeated subtraction, so it reaches exactly zero on time.
  ++stop_cycles_;
  stop_fraction_ = 1.0 - stop_cycles_ * params_.control_period / ramp;
  if (stop_fraction_ < 1e-9) stop_fraction_ = 0.0;
  q_dot_last_ = stop_fraction_ * q_dot_stop_start_;
  // The TCP ramp resumes from what is still commanded when the data comes back.
  p_dot_last_ = stop_fraction_ * p_dot_stop_start_;
  if (q_dot_command.size() == q_dot_last_.size()) q_dot_command = q_dot_last_;
  else q_dot_command.setZero();
  filter_.Commit(q_dot_command);
  return stop_fraction_ == 0.0;
}

template <typename Limit>
void ApfController::GovernAcceleration(const PointJacobian& J_G, Limit&& limit, JointVector* q_dot, ApfStepInfo* out) noexcept {
  const double most = params_.p_ddot_max * params_.control_period;  // m/s of TCP velocity change per cycle
  const Eigen::Vector3d d1 = J_G * (*q_dot - q_dot_last_);
  if (!(d1.norm() > 1.01 * most)) return;
  // The filter found no gentle stop from its own command: braking harder is what keeps it safe.
  if (out->filter.hard_brake || out->filter.safety_stop) {
    out->acceleration_needed_for_safety = true;
    return;
  }
  // b: the last command one step down its own backup ramp (the TCP slowing at p_ddot_max). The
  // previous cycle verified exactly that stop, so b keeps the constraints up to what the new
  // measurement adds, and it is within the limit by construction.
  const double last_speed = (J_G * q_dot_last_).norm();
  const JointVector b = last_speed > most ? JointVector(q_dot_last_ * (1.0 - most / last_speed)) : JointVector(JointVector::Zero(q_dot_last_.size()));
  const Eigen::Vector3d d0 = J_G * (b - q_dot_last_);
  // The largest λ ∈ [0, 1] with |d0 + λ(d1 − d0)| ≤ most: the constraints are close to linear in
  // the command, so the blend of two admissible commands is admissible (checked below).
  const Eigen::Vector3d e = d1 - d0;
  const double A = e.squaredNorm(), B = 2.0 * d0.dot(e), C = d0.squaredNorm() - most * most;
  double lambda = 0;
  if (A > 1e-18) lambda = std::clamp((-B + std::sqrt(std::max(0.0, B * B - 4 * A * C))) / (2 * A), 0.0, 1.0);
  // Candidates, each checked: the step from the last command straight towards the filter's (it
  // keeps the speed: blending towards b first made the crane decelerate on every governed cycle
  // and, with the certified bound's tighter constraints, stall before the paper's first goal),
  // then the blend with b, then b.
  const double toward = std::min(1.0, most / d1.norm());
  for (int k = 0; k < 3; ++k) {
    JointVector c = k == 0 ? JointVector(q_dot_last_ + toward * (*q_dot - q_dot_last_))
                           : JointVector((k == 1 ? lambda : 0.0) * *q_dot + (1.0 - (k == 1 ? lambda : 0.0)) * b);
    limit(&c);
    if ((J_G * (c - q_dot_last_)).norm() > 1.01 * most || !filter_.Admissible(c, J_G)) continue;
    *q_dot = c;
    out->acceleration_governed = true;
    p_dot_last_ = J_G * c;  // the APF's ramp continues from what is commanded
    return;
  }
  // None keeps the margin's speed bound too: b still keeps every point within a margin (a link
  // that just left its margin meets the all-directions bound beyond it at once): brake along it.
  JointVector brake = b;
  limit(&brake);
  if ((J_G * (brake - q_dot_last_)).norm() <= 1.01 * most && filter_.AdmissibleWithinMargins(brake, J_G)) {
    *q_dot = brake;
    out->filter.margin_brake = true;
    p_dot_last_ = J_G * brake;
    return;
  }
  out->acceleration_needed_for_safety = true;
}

void ApfController::Step(const KinematicsData& kin, const std::vector<WatchedPair>& pairs, const std::vector<PairResult>& results,
                         const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Vector3d& p_WGd, bool avoidance,
                         Eigen::Ref<Eigen::VectorXd> q_dot_command, ApfStepInfo* info) noexcept {
  const RobotModel& model = *model_;
  stopping_ = false;
  const int n = model.num_actuated();
  ApfStepInfo local;
  ApfStepInfo& out = info ? *info : local;
  out = ApfStepInfo{};

  PointJacobian J_G(3, n);
  ComputeTcpJacobian(model, kin, J_G);
  const Eigen::Vector3d p_WG = TcpPosition(model, kin);

  // Eq. (3): the TCP heads for the goal.
  out.p_dot_goal = params_.k_v * (p_WGd - p_WG);
  // Eq. (5)–(6): end-effector avoidance points push the TCP.
  Eigen::Vector3d p_dot = out.p_dot_goal;
  if (avoidance) {
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      if (!results[i].within_margin() || !is_end_effector_link(pairs[i].link_a)) continue;
      const Eigen::Vector3d v = RepulsiveVelocity(results[i].distance, results[i].nhat_BA_W, params_.mu, params_.rho_o);
      if (v.isZero()) continue;
      out.p_dot_repulse += v;
      ++out.end_effector_points;
    }
    const double error = (p_WGd - p_WG).norm();
    if (error < params_.goal_fade) out.p_dot_repulse *= (error / params_.goal_fade) * (error / params_.goal_fade);
    p_dot += out.p_dot_repulse;
  }
  // Eq. (7): bound the TCP speed.
  p_dot = BoundVelocity(p_dot, params_.p_dot_max);
  // Ramp (not in the paper): bound the change of ṗ per period.
  if (params_.p_ddot_max > 0) {
    const Eigen::Vector3d change = p_dot - p_dot_last_;
    const double most = params_.p_ddot_max * params_.control_period;
    if (change.norm() > most) p_dot = p_dot_last_ + change * (most / change.norm());
  }
  p_dot_last_ = p_dot;
  out.p_dot = p_dot;

  // Eq. (8)/(11): primary task through the damped pseudo-inverse, body points in the null space.
  // The projector uses the exact pseudo-inverse (J_G has full row rank away from singularities),
  // so the body term lies exactly in the null space of J_G; the damped inverse serves the task.
  const auto J_G_pinv_damped = DampedPseudoInverse(J_G, params_.damping);
  JointVector q_dot = J_G_pinv_damped * p_dot;
  const auto J_G_pinv = DampedPseudoInverse(J_G, 1e-6);
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxControlledJoints, kMaxControlledJoints> N =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxControlledJoints, kMaxControlledJoints>::Identity(n, n) -
      J_G_pinv * J_G;
  PointJacobian J_O(3, n);
  if (avoidance) {
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      if (!results[i].within_margin() || is_end_effector_link(pairs[i].link_a)) continue;
      const Eigen::Vector3d v = RepulsiveVelocity(results[i].distance, results[i].nhat_BA_W, params_.mu, params_.rho_o);
      if (v.isZero()) continue;
      // J_O at the link's closest point (eq. 10).
      ComputePointJacobian(model, kin, pairs[i].link_a, results[i].p_WCa, JacobianColumns::kActuated, J_O);
      q_dot += N * (DampedPseudoInverse(J_O, params_.damping) * v);  // eq. (11)
      ++out.body_points;
    }
  }

  // Not in the paper: joints inside their limit band are pushed back out, in the null space only.
  if (avoidance && params_.joint_limit_gain > 0) {
    JointVector push = JointVector::Zero(n);
    for (const Joint& joint : model.joints()) {
      const int a = joint.actuated_index;
      if (a < 0 || !std::isfinite(q_lo_[a]) || !std::isfinite(q_hi_[a])) continue;
      const double band = params_.joint_limit_band * (q_hi_[a] - q_lo_[a]);
      const double qa = q[joint.q_index];
      if (qa < q_lo_[a] + band) push[a] = params_.joint_limit_gain * (q_lo_[a] + band - qa);
      else if (qa > q_hi_[a] - band) push[a] = params_.joint_limit_gain * (q_hi_[a] - band - qa);
      else continue;
      ++out.joints_near_limit;
    }
    if (out.joints_near_limit > 0) q_dot += N * push;
  }

  // Joint limits: never drive past a position limit within one period; scale to speed limits.
  auto limit = [&](JointVector* v) {
    for (const Joint& joint : model.joints()) {
      const int a = joint.actuated_index;
      if (a < 0) continue;
      const double qa = q[joint.q_index];
      if (std::isfinite(q_hi_[a])) (*v)[a] = std::min((*v)[a], (q_hi_[a] - qa) / params_.control_period);
      if (std::isfinite(q_lo_[a])) (*v)[a] = std::max((*v)[a], (q_lo_[a] - qa) / params_.control_period);
    }
    double scale = 1.0;
    for (int j = 0; j < n; ++j)
      if (std::isfinite(q_dot_max_[j]) && std::abs((*v)[j]) > q_dot_max_[j]) scale = std::min(scale, q_dot_max_[j] / std::abs((*v)[j]));
    if (scale < 1.0) {
      *v *= scale;
      out.velocity_scaled = true;
    }
  };
  if (avoidance && params_.safety_layer) {
    filter_.Filter(kin, pairs, results, q, J_G, N, &q_dot, limit, &out.filter);
    out.damped_points = out.filter.active;
    out.safety_stop = out.filter.safety_stop;
    out.swing_amplitude = out.filter.swing_amplitude;
    // The TCP ramp continues from what is really commanded, so the APF does not pull back to
    // its own wish in one jump after the filter changed the TCP velocity.
    if (out.filter.task_altered) p_dot_last_ = J_G * q_dot;
    if (params_.p_ddot_max > 0) GovernAcceleration(J_G, limit, &q_dot, &out);
  } else {
    limit(&q_dot);
  }
  if (!q_dot.allFinite()) q_dot.setZero();
  out.commanded_tcp_acceleration = (J_G * (q_dot - q_dot_last_)).norm() / params_.control_period;
  q_dot_last_ = q_dot;
  q_dot_command = q_dot;
  filter_.Commit(q_dot_command);
}

}  // namespace craneguard
