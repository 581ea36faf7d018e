#include "craneguard/control/safety_filter.h"

#include <cmath>
#include <Eigen/Geometry>

#include "craneguard/common/error.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/kinematics/kinematics.h"

namespace craneguard {
namespace {
constexpr double kGravity = 9.81;
constexpr double kTolerance = 1e-4;  // m of predicted approach counted as met
// rad or m short of a joint's limit where its predicted stop must end: the filter's prediction and
// the plant integrate the same lag in 1 ms steps, this absorbs their rounding.
constexpr double kEndStopMargin = 1e-3;
}  // namespace

SafetyFilter::SafetyFilter(const RobotModel& model, const ActuatorParams& actuators, const SafetyFilterParams& params,
                           const ActuatorUncertainty& uncertainty)
    : model_(&model), act_(actuators), params_(params) {
  act_.Validate("actuators");
  uncertainty.Validate("actuator_uncertainty", act_);
  models_[0] = act_;
  if (uncertainty.stated()) {
    const std::array<ActuatorParams, 2> extremes = uncertainty.Extremes(act_);
    models_[1] = extremes[0];
    models_[2] = extremes[1];
    num_models_ = 3;
  }
  max_delay_ = uncertainty.MaxCommandDelay(act_);
  max_time_constant_ = uncertainty.MaxTimeConstant(act_);
  CG_THROW_UNLESS(params.p_ddot_max > 0 && std::isfinite(params.p_ddot_max), "the filter's p_ddot_max must be > 0 m/s², got ",
                  params.p_ddot_max);
  CG_THROW_UNLESS(params.control_period > 0, "the control period must be > 0 s");
  CG_THROW_UNLESS(params.d_safe >= 0, "d_safe must be ≥ 0 m");
  n_ = model.num_actuated();
  CG_THROW_UNLESS(n_ <= kMaxFilterJoints, "at most ", kMaxFilterJoints, " actuated joints");
  v_max_.resize(n_);
  for (const Joint& j : model.joints())
    if (j.actuated_index >= 0) v_max_[j.actuated_index] = std::isfinite(j.max_velocity) ? j.max_velocity : 1.0;
  // Links that hang under the first passive hinge swing with the load.
  swinging_.assign(static_cast<std::size_t>(model.num_links()), false);
  for (const Joint& j : model.joints())
    if (j.passive && j.type != JointType::kPrismatic) {
      hinge_joint_ = static_cast<int>(&j - model.joints().data());
      break;
    }
  for (int l = 0; l < model.num_links(); ++l) {
    for (int k = l; k >= 0;) {
      const int j = model.link(k).parent_joint;
      if (j < 0) break;
      if (j == hinge_joint_) {
        swinging_[static_cast<std::size_t>(l)] = true;
        break;
      }
      k = model.joint(j).parent_link;
    }
  }
  link_corners_.resize(static_cast<std::size_t>(model.num_links()));
  for (int l = 0; l < model.num_links(); ++l) {
    const TriangleMesh& mesh = model.link(l).collision_mesh;
    auto& c = link_corners_[static_cast<std::size_t>(l)];
    if (mesh.empty()) {
      c.fill(Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
      continue;
    }
    const Eigen::Vector3d lo = mesh.BoundsMin(), hi = mesh.BoundsMax();
    for (int i = 0; i < 8; ++i) c[static_cast<std::size_t>(i)] = Eigen::Vector3d(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  }
  const double longest = uncertainty.pendulum_length.stated() ? uncertainty.pendulum_length.hi : act_.pendulum_length;
  const double shortest = uncertainty.pendulum_length.stated() ? uncertainty.pendulum_length.lo : act_.pendulum_length;
  omega_ = std::sqrt(kGravity / longest);
  omega_L_ = std::sqrt(kGravity / shortest) * shortest;
  for (auto& g : g_) g = FilterVector::Zero(n_);
  for (auto& s : sent_) s = FilterVector::Zero(n_);
  for (auto& s : scratch_) s = FilterVector::Zero(n_);
  for (auto& c : corners_) c.J = FilterJacobian::Zero(3, n_);
  for (auto& v : v_) v = FilterVector::Zero(n_);
}

void SafetyFilter::Reset() noexcept {
  for (auto& v : v_) v.setZero();
  sent_count_ = 0;
  has_beta_ = false;
}

void SafetyFilter::Commit(const Eigen::Ref<const Eigen::VectorXd>& u) noexcept {
  if (u.size() != n_) return;
  for (int m = kHistory - 1; m > 0; --m) sent_[static_cast<std::size_t>(m)] = sent_[static_cast<std::size_t>(m - 1)];
  sent_[0] = u.allFinite() ? FilterVector(u) : FilterVector::Zero(n_);
  sent_count_ = std::min(sent_count_ + 1, kHistory);
  // The period that starts now, integrated as the simulator does: sent_[m] was issued m periods
  // ago and reaches the valves command_delay after it was issued.
  const double T = params_.control_period;
  for (int k = 0; k < num_models_; ++k) {
    const ActuatorParams& a = models_[static_cast<std::size_t>(k)];
    FilterVector& v = v_[static_cast<std::size_t>(k)];
    const int steps = std::max(1, static_cast<int>(std::lround(T / a.step)));
    const double h = T / steps;
    for (int s = 0; s < steps; ++s) {
      const double tau = s * h;
      const int issued = static_cast<int>(std::floor((tau - a.command_delay) / T + 1e-9));  // ≤ 0
      const int m = -std::min(issued, 0);
      for (int j = 0; j < n_; ++j) {
        const double cmd = m < sent_count_ ? sent_[static_cast<std::size_t>(m)][j] : 0.0;
        v[j] = LagStep(v[j], ValveFlow(cmd, v_max_[j], a), v_max_[j], h, a);
      }
    }
  }
}

int SafetyFilter::PredictStop(const FilterVector& c, double ramp_time, std::array<FilterVector, kMaxCheckpoints>* out, int model) const noexcept {
  model = std::clamp(model, 0, num_models_ - 1);
  const ActuatorParams& act = models_[static_cast<std::size_t>(model)];
  const double T = params_.control_period;
  const double h = act.step;
  constexpr int kStride = 20;
  const int max_steps = (kMaxCheckpoints - 2) * kStride;
  FilterVector v = v_[static_cast<std::size_t>(model)], dq = FilterVector::Zero(n_);
  const int last_command = ramp_time > 0 ? static_cast<int>(std::ceil(ramp_time / T)) : 0;  // after this only zeros
  const double commands_end = (last_command + 1) * T + act.command_delay;
  int count = 0;
  for (int s = 0; s < max_steps; ++s) {
    const double tau = s * h;
    // The command at the valves: the latest issued at least command_delay ago. Issue index i ≥ 0
    // is the future (0: c now, then the backup ramp); i < 0 the commands already sent.
    const int i = static_cast<int>(std::floor((tau - act.command_delay) / T + 1e-9));
    double scale = 0;
    const FilterVector* src = &c;
    if (i >= 0) {
      scale = i == 0 ? 1.0 : (ramp_time > 0 ? std::max(0.0, 1.0 - i * T / ramp_time) : 0.0);
    } else {
      const int m = -i - 1;
      if (m < sent_count_) {
        src = &sent_[static_cast<std::size_t>(m)];
        scale = 1.0;
      }
    }
    bool saturated = false;
    for (int j = 0; j < n_; ++j) {
      v[j] = LagStep(v[j], ValveFlow(scale * (*src)[j], v_max_[j], act), v_max_[j], h, act);
      dq[j] += v[j] * h;
      saturated = saturated || std::abs(v[j]) > act.max_acceleration_factor * v_max_[j] * act.time_constant;
    }
    if (s % kStride == 0) (*out)[static_cast<std::size_t>(count++)] = dq;
    if (tau > commands_end && !saturated) {
      // Zero command, lag unsaturated: the rest is the first-order tail, v·τ in all, monotone.
      dq += v * act.time_constant;
      break;
    }
  }
  (*out)[static_cast<std::size_t>(count++)] = dq;
  return count;
}

double SafetyFilter::RampTime(const FilterVector& c, const FilterJacobian& J_G) const noexcept {
  // The backup ramps the command to zero with the TCP decelerating at p_ddot_max.
  const double speed = std::max((J_G * c).norm(), tcp_speed_);
  return speed / params_.p_ddot_max;
}

void SafetyFilter::Prepare(const KinematicsData& kin, const std::vector<WatchedPair>& pairs, const std::vector<PairResult>& results,
                           const Eigen::Ref<const Eigen::VectorXd>& q, const FilterJacobian& J_G, SafetyFilterInfo* info) noexcept {
  const RobotModel& model = *model_;
  *info = SafetyFilterInfo{};
  // The TCP's speed now: the fastest the plants may be moving.
  tcp_speed_ = 0;
  for (int k = 0; k < num_models_; ++k) tcp_speed_ = std::max(tcp_speed_, (J_G * v_[static_cast<std::size_t>(k)]).norm());
  // The load's tilt from plumb as a horizontal vector β (rad; the displacement per metre below
  // the hinge) from every passive hinge, its rate, and the energy amplitude: with any damping ≥ 0
  // the free pendulum never swings beyond A, where (g/L)(1 − cos A) = ½|β̇|² + (g/L)(1 − cos|β|).
  const LoadSwing load = LoadSwingOf(model, kin, q);
  const Eigen::Vector3d& beta = load.beta;
  const Eigen::Vector3d& p_W_hinge = load.p_W_hinge;
  const Eigen::Matrix3d& R_0 = load.R_0;
  const SwingPlane& plane = load.plane;
  if (hinge_joint_ >= 0) {
    const Eigen::Vector3d rate = has_beta_ ? Eigen::Vector3d((beta - beta_last_) / params_.control_period) : Eigen::Vector3d::Zero();
    beta_last_ = beta;
    has_beta_ = true;
    const double w2 = omega_ * omega_;
    const double energy = 0.5 * rate.squaredNorm() + w2 * (1.0 - std::cos(std::min(beta.norm(), M_PI)));
    swing_A_ = std::acos(std::clamp(1.0 - energy / w2, -1.0, 1.0));
  } else {
    swing_A_ = 0;
  }
  info->swing_amplitude = swing_A_;

  // One constraint per watched point within its margin.
  m_ = 0;
  num_corners_ = 0;
  FilterJacobian J_A(3, n_), J_B(3, n_);
  std::array<bool, 64> link_seen{};
  std::array<bool, 64> link_watched{};
  std::array<double, 64> link_margin{};
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const WatchedPair& pair = pairs[i];
    const PairResult& r = results[i];
    if (pair.link_b < 0 && pair.link_a >= 0 && pair.link_a < 64) {
      link_watched[static_cast<std::size_t>(pair.link_a)] = true;
      // Beyond the margin the certified clearance is margin − the pair's terms (the steel may be
      // nearer than the points by them); without a bound, the margin.
      const bool bounded = r.status == DistanceStatus::kBeyondMargin && std::isfinite(r.clearance_lower_bound_m);
      link_margin[static_cast<std::size_t>(pair.link_a)] = bounded ? std::min(pair.margin, r.clearance_lower_bound_m) : pair.margin;
    }
    if (!r.within_margin() || !r.nhat_BA_W.allFinite() || r.nhat_BA_W.isZero() || m_ >= kMaxConstraints) continue;
    if (pair.link_b < 0 && pair.link_a >= 0 && pair.link_a < 64) link_seen[static_cast<std::size_t>(pair.link_a)] = true;
    ComputePointJacobian(model, kin, pair.link_a, r.p_WCa, JacobianColumns::kActuated, J_A);
    if (pair.link_b >= 0) {
      ComputePointJacobian(model, kin, pair.link_b, r.p_WCb, JacobianColumns::kActuated, J_B);
      J_A -= J_B;
    }
    const FilterVector g = J_A.transpose() * r.nhat_BA_W;  // separation speed per joint speed
    if (g.squaredNorm() < 1e-12) continue;
    // The swing, in every direction the swinging body moves (control/swing_allowance.h), taken
    // off in Violations with the swing the braking excites. The body on side b of a self pair
    // approaches along −n̂.
    SwingAllowance swing;
    if (swinging_[static_cast<std::size_t>(pair.link_a)])
      swing = SwingAllowanceOf(r.p_WCa - p_W_hinge, r.nhat_BA_W, R_0, plane);
    else if (pair.link_b >= 0 && swinging_[static_cast<std::size_t>(pair.link_b)])
      swing = SwingAllowanceOf(r.p_WCb - p_W_hinge, -r.nhat_BA_W, R_0, plane);
    g_[static_cast<std::size_t>(m_)] = g;
    slack_[static_cast<std::size_t>(m_)] = FilterClearance(r) - params_.d_safe;
    swing_[static_cast<std::size_t>(m_)] = swing;
    ++m_;
  }
  // The joints' end stops, in the same form: the predicted travel to standstill of a joint
  // towards its limit must stay within what is left of its range (g = ∓e_a: the "approach" is
  // the joint's own displacement), so each joint brakes to its limit within its deceleration
  // instead of hitting it. Only joints whose stop could reach the limit: at top speed, the
  // command delay, the backup ramp's length and four lag time constants.
  const double reach_time = max_delay_ + 4 * max_time_constant_ + v_max_.maxCoeff() / params_.p_ddot_max + 2 * params_.control_period;
  for (const Joint& joint : model.joints()) {
    const int a = joint.actuated_index;
    if (a < 0 || m_ >= kMaxConstraints) continue;
    const double qa = q[joint.q_index];
    const double reach = v_max_[a] * reach_time;
    for (const int side : {+1, -1}) {
      const double limit = side > 0 ? joint.upper : joint.lower;
      if (!std::isfinite(limit) || m_ >= kMaxConstraints) continue;
      const double left = side * (limit - qa) - kEndStopMargin;
      if (left > reach) continue;
      FilterVector g = FilterVector::Zero(n_);
      g[a] = -side;
      g_[static_cast<std::size_t>(m_)] = g;
      slack_[static_cast<std::size_t>(m_)] = left;
      swing_[static_cast<std::size_t>(m_)] = SwingAllowance{};
      ++m_;
      ++info->joint_limits;
    }
  }
  info->constraints = m_;
  // Links watched against the environment but beyond their margin: whatever is out there is at
  // least the margin (less the bound's terms) away, so no corner may travel farther than that
  // less d_safe before it stops.
  for (int l = 0; l < model.num_links() && l < 64; ++l) {
    if (!link_watched[static_cast<std::size_t>(l)] || link_seen[static_cast<std::size_t>(l)]) continue;
    const auto& corners = link_corners_[static_cast<std::size_t>(l)];
    if (!corners[0].allFinite()) continue;
    for (const Eigen::Vector3d& p_L : corners) {
      if (num_corners_ >= kMaxCorners) break;
      const Eigen::Vector3d p_W = kin.X_WL[static_cast<std::size_t>(l)] * p_L;
      Corner& c = corners_[static_cast<std::size_t>(num_corners_)];
      ComputePointJacobian(model, kin, l, p_W, JacobianColumns::kActuated, c.J);
      const double lever = swinging_[static_cast<std::size_t>(l)] ? (p_W - p_W_hinge).norm() : 0.0;
      c.allowed = link_margin[static_cast<std::size_t>(l)] - params_.d_safe - lever * (beta.norm() + swing_A_);
      c.lever = lever;
      ++num_corners_;
    }
  }
}

double SafetyFilter::Violations(const FilterVector& c, double ramp_time, std::array<double, kMaxConstraints>* e, double* corner_excess) noexcept {
  // Swing the stop itself excites: the pendulum's amplitude grows at most at |a|/(ωL), so by
  // ∫|a|dt/(ωL) ≤ |Δv|/(ωL); with the ramp's deceleration a ≤ p_ddot_max it is also ≤ 2a/g.
  const double speed = std::max(tcp_speed_, last_tcp_command_speed_);
  double excited = speed / omega_L_;
  if (ramp_time > 0) excited = std::min(excited, 2.0 * params_.p_ddot_max / kGravity);
  const double S = params_.control_period + 0.5 * ramp_time;
  // The most the load may turn from plumb over the stop: its energy amplitude and what the stop
  // excites; each swinging point's approach for it (control/swing_allowance.h).
  const double A = std::min(swing_A_ + excited, M_PI);
  const double sin_A = std::sin(std::min(A, 0.5 * M_PI)), one_minus_cos_A = 1.0 - std::cos(A), quarter_A2 = 0.25 * A * A;
  std::array<double, kMaxConstraints> allowed{};
  for (int i = 0; i < m_; ++i) {
    const double swing = swing_[static_cast<std::size_t>(i)].Approach(sin_A, one_minus_cos_A, quarter_A2);
    allowed[static_cast<std::size_t>(i)] = slack_[static_cast<std::size_t>(i)] - std::max(0.0, swing);
    (*e)[static_cast<std::size_t>(i)] = -std::numeric_limits<double>::infinity();
  }
  double excess = -std::numeric_limits<double>::infinity();
  // Each plant's own stop from its own state; every constraint takes the worst of them.
  for (int model = 0; model < num_models_; ++model) {
    const int k = PredictStop(c, ramp_time, &scratch_, model);
    for (int i = 0; i < m_; ++i) {
      const FilterVector& g = g_[static_cast<std::size_t>(i)];
      const double room = allowed[static_cast<std::size_t>(i)];
      double v;
      if (room >= 0) {
        double approach = 0;
        for (int t = 0; t < k; ++t) approach = std::max(approach, -g.dot(scratch_[static_cast<std::size_t>(t)]));
        v = approach - room;
      } else {
        // Already too close: the stop must end farther out, by what a recovery at
        // max_recovery_speed gains in the time the command acts.
        v = -g.dot(scratch_[static_cast<std::size_t>(k - 1)]) - std::max(room, -params_.max_recovery_speed * S);
      }
      (*e)[static_cast<std::size_t>(i)] = std::max((*e)[static_cast<std::size_t>(i)], v);
    }
    for (int i = 0; i < num_corners_; ++i) {
      const Corner& corner = corners_[static_cast<std::size_t>(i)];
      double travel = 0;
      for (int t = 0; t < k; ++t) travel = std::max(travel, (corner.J * scratch_[static_cast<std::size_t>(t)]).norm());
      excess = std::max(excess, travel - (corner.allowed - corner.lever * excited));
    }
  }
  double worst = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < m_; ++i) worst = std::max(worst, (*e)[static_cast<std::size_t>(i)]);
  *corner_excess = excess;
  return worst;
}

bool SafetyFilter::ProjectAll(FilterVector* c, const FilterJacobian& J_G, const FilterMatrix* N, bool hard) noexcept {
  std::array<double, kMaxConstraints> e{};
  const double T = params_.control_period;
  for (int iteration = 0; iteration < 6; ++iteration) {
    last_tcp_command_speed_ = (J_G * *c).norm();
    const double ramp = hard ? 0.0 : RampTime(*c, J_G);
    double corner_excess = 0;
    const double worst = Violations(*c, ramp, &e, &corner_excess);
    if (worst <= kTolerance && corner_excess <= kTolerance) return true;
    // Linear model of the stop: Δq ≈ Δq₀ + c·S, S = T + ramp/2 (the command held one period,
    // then the ramp's triangle). Gauss–Seidel over the violated constraints.
    const double S = T + 0.5 * ramp;
    const FilterVector c0 = *c;
    for (int pass = 0; pass < 4; ++pass) {
      for (int i = 0; i < m_; ++i) {
        const FilterVector& g = g_[static_cast<std::size_t>(i)];
        const double remaining = e[static_cast<std::size_t>(i)] - S * g.dot(*c - c0);
        if (remaining <= 0) continue;
        FilterVector d = g;
        if (N) {
          const FilterVector Ng = *N * g;
          if (Ng.squaredNorm() > 0.25 * g.squaredNorm()) d = Ng;  // the null space can do it
        }
        const double gd = g.dot(d);
        if (gd < 1e-12) continue;
        *c += (remaining / S + 1e-4) / gd * d;
      }
    }
    if (corner_excess > kTolerance) {
      // Too fast for what might lie just beyond the margin: slow the whole command down.
      double travel_per_c = 0;
      for (int i = 0; i < num_corners_; ++i) travel_per_c = std::max(travel_per_c, (corners_[static_cast<std::size_t>(i)].J * *c).norm() * S);
      if (travel_per_c > 1e-12) *c *= std::clamp(1.0 - corner_excess / travel_per_c, 0.0, 1.0);
    }
    if (!c->allFinite()) c->setZero();
  }
  last_tcp_command_speed_ = (J_G * *c).norm();
  double corner_excess = 0;
  const double worst = Violations(*c, hard ? 0.0 : RampTime(*c, J_G), &e, &corner_excess);
  return worst <= 10 * kTolerance && corner_excess <= 10 * kTolerance;
}

void SafetyFilter::Solve(const FilterJacobian& J_G, const FilterMatrix& N, FilterVector* q_dot, SafetyFilterInfo* info) noexcept {
  const FilterVector nominal = *q_dot;
  FilterVector c = nominal;
  bool ok = ProjectAll(&c, J_G, &N, false);
  if (!ok && params_.margin_brake && num_corners_ > 0) {
    // A link beyond its margin whose stop cannot be kept within it, typically one that just left
    // the margin at the speed its closest point allowed: brake along the last command's own ramp
    // when that keeps every point within a margin, rather than dropping the command at once.
    const FilterVector b = BackupStep(J_G);
    if (AdmissibleWithinMargins(b, J_G)) {
      c = b;
      ok = true;
      info->margin_brake = true;
    }
  }
  if (!ok) {
    c = nominal;
    ok = ProjectAll(&c, J_G, &N, true);
    info->hard_brake = ok;
  }
  if (!ok) {
    c.setZero();
    ProjectAll(&c, J_G, nullptr, true);
    info->safety_stop = true;
  }
  std::array<double, kMaxConstraints> e{};
  double corner_excess = 0;
  last_tcp_command_speed_ = (J_G * c).norm();
  Violations(c, RampTime(c, J_G), &e, &corner_excess);
  double worst_slack = std::numeric_limits<double>::infinity();
  for (int i = 0; i < m_; ++i) {
    worst_slack = std::min(worst_slack, -e[static_cast<std::size_t>(i)]);
    info->active += e[static_cast<std::size_t>(i)] > -0.01;
  }
  info->worst_slack = std::isfinite(worst_slack) ? worst_slack : 0.0;
  info->speed_limited = corner_excess > -0.01 && num_corners_ > 0;
  info->changed = (c - nominal).norm() > 1e-9;
  info->task_altered = (J_G * (c - nominal)).norm() > 1e-6;
  *q_dot = c;
}

bool SafetyFilter::Admissible(const FilterVector& c, const FilterJacobian& J_G) noexcept {
  if (c.size() != n_ || !c.allFinite()) return false;
  std::array<double, kMaxConstraints> e{};
  double corner_excess = 0;
  last_tcp_command_speed_ = (J_G * c).norm();
  const double worst = Violations(c, RampTime(c, J_G), &e, &corner_excess);
  return worst <= 10 * kTolerance && corner_excess <= 10 * kTolerance;
}

bool SafetyFilter::Satisfied(const FilterVector& c, const FilterJacobian& J_G, bool within_margins_only) noexcept {
  std::array<double, kMaxConstraints> e{};
  double corner_excess = 0;
  last_tcp_command_speed_ = (J_G * c).norm();
  const double worst = Violations(c, 0.0, &e, &corner_excess);
  return worst <= 0.002 && (within_margins_only || corner_excess <= 0.002);
}

bool SafetyFilter::AdmissibleWithinMargins(const FilterVector& c, const FilterJacobian& J_G) noexcept {
  if (c.size() != n_ || !c.allFinite()) return false;
  std::array<double, kMaxConstraints> e{};
  double corner_excess = 0;
  last_tcp_command_speed_ = (J_G * c).norm();
  return Violations(c, RampTime(c, J_G), &e, &corner_excess) <= 10 * kTolerance;
}

FilterVector SafetyFilter::BackupStep(const FilterJacobian& J_G) const noexcept {
  if (sent_count_ == 0) return FilterVector::Zero(n_);
  const FilterVector& last = sent_[0];
  const double most = params_.p_ddot_max * params_.control_period;
  const double speed = (J_G * last).norm();
  return speed > most ? FilterVector(last * (1.0 - most / speed)) : FilterVector(FilterVector::Zero(n_));
}

}  // namespace craneguard
