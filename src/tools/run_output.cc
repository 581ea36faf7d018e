#include "run_output.h"

#include "data_paths.h"

#include "craneguard/server/protocol.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "object_loading.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/io/cloud_io.h"
#include "json_util.h"
#include "child_process.h"

namespace craneguard::tools {

nlohmann::json SmoothnessJson(const GoalSmoothness& g) {
  return {{"joint_speed_reversals", g.joint_speed_reversals},
          {"joint_speed_reversals_total", g.total_joint_speed_reversals()},
          {"peak_joint_acceleration", g.peak_joint_acceleration},
          {"path_ratio", g.path_ratio},
          {"height_overshoot_m", g.height_overshoot},
          {"approach_retreat_cycles", g.approach_retreat_cycles}};
}

nlohmann::json Summary(const Scenario& s, const RunResult& run) {
  nlohmann::json j;
  j["scenario"] = s.name;
  j["backend"] = run.backend;
  j["goals"] = nlohmann::json::array();
  for (const auto& g : run.goals)
    j["goals"].push_back({{"reached", g.reached}, {"time_s", g.time_s}, {"smoothness", SmoothnessJson(g.smoothness)}});
  for (std::size_t g = run.goals.size(); g < s.goals.size(); ++g) j["goals"].push_back({{"reached", false}, {"time_s", nullptr}});
  bool all = run.goals.size() == s.goals.size();
  for (const auto& g : run.goals) all = all && g.reached;
  j["all_goals_reached"] = all;
  j["collided"] = run.collided;
  j["judge_min_clearance_m"] = run.judge_min_clearance;
  j["path_length_m"] = run.path_length;
  j["smoothness"] = SmoothnessJson(run.smoothness);
  j["smoothness"]["peak_tcp_acceleration_m_s2"] = run.judge.peak_tcp_acceleration;
  j["smoothness"]["peak_swing_rad"] = run.judge.peak_swing;
  j["cycles"] = run.cycles;
  j["environment_points"] = run.environment.cloud.size();
  // Where the crane's frame W (every position here) stands in the environment file's frame.
  j["base_pose"] = s.X_FW.matrix() == Eigen::Matrix4d::Identity() ? nlohmann::json(nullptr) : PoseJson(s.X_FW);
  const TimeStats q = Summarize(run.query_us), c = Summarize(run.controller_us);
  j["query_us"] = {{"median", q.median}, {"p99", q.p99}, {"max", q.max}, {"mean", q.mean}};
  j["controller_us"] = {{"median", c.median}, {"p99", c.p99}, {"max", c.max}, {"mean", c.mean}};
  j["failure"] = run.failure.empty() ? nlohmann::json(nullptr) : nlohmann::json(run.failure);
  j["failure_reason"] = ShortName(run.reason);
  j["judge"] = {{"min_clearance_m", run.judge.min_clearance},
                {"min_clearance_time_s", run.judge.min_clearance_time},
                {"min_clearance_pair", run.judge.min_clearance_pair},
                {"deepest_penetration_m", run.judge.deepest_penetration},
                {"deepest_penetration_time_s", run.judge.deepest_penetration_pair.empty() ? nlohmann::json(nullptr) : nlohmann::json(run.judge.deepest_penetration_time)},
                {"deepest_penetration_pair", run.judge.deepest_penetration_pair},
                {"steps", run.judge.steps},
                {"steps_in_contact", run.judge.steps_in_contact},
                {"peak_tcp_acceleration_m_s2", run.judge.peak_tcp_acceleration},
                {"peak_swing_rad", run.judge.peak_swing}};
  {
    nlohmann::json pairs = nlohmann::json::array();
    for (const auto& b : run.judge.below_d_safe)
      pairs.push_back({{"pair", b.pair}, {"steps", b.steps}, {"time_s", b.time_s}, {"min_clearance_m", b.min_clearance},
                       {"min_clearance_time_s", b.min_clearance_time}});
    j["judge"]["below_d_safe"] = {{"d_safe_m", run.judge.d_safe},
                                  {"breached", run.judge.BelowDSafe()},
                                  {"steps", run.judge.steps_below_d_safe},
                                  {"time_s", run.judge.time_below_d_safe},
                                  {"cycles", run.judge.cycles_below_d_safe},
                                  {"pairs", pairs}};
  }
  j["below_d_safe"] = run.judge.BelowDSafe();
  {
    const RunResult::CommandedAcceleration& a = run.commanded_acceleration;
    j["commanded_tcp_acceleration"] = {{"limit_m_s2", a.limit},
                                       {"peak_m_s2", a.peak},
                                       {"peak_outside_protective_stops_m_s2", a.peak_outside_stops},
                                       {"cycles_over_limit", {{"hard_brake", a.hard_brake},
                                                              {"safety_stop", a.safety_stop},
                                                              {"stop_ramp", a.stop_ramp},
                                                              {"protective_stop", a.protective_stop},
                                                              {"other", a.other}}},
                                       {"protective_stop_exceptions", a.exceptions()}};
  }
  {
    // The filter's actuator model, the simulated crane's, and the box the filter was told the
    // crane's lie in (null: the crane is taken to be the model).
    auto params = [](const ActuatorParams& a) {
      return nlohmann::json{{"time_constant_s", a.time_constant},         {"command_delay_s", a.command_delay},
                            {"deadband", a.deadband},                     {"deadband_compensation", a.deadband_compensation},
                            {"max_acceleration_factor", a.max_acceleration_factor}, {"pendulum_length_m", a.pendulum_length},
                            {"pendulum_damping", a.pendulum_damping}};
    };
    const ActuatorUncertainty& u = s.actuator_uncertainty;
    nlohmann::json box = nullptr;
    if (u.stated()) {
      box = nlohmann::json::object();
      auto range = [&box](const char* key, const ParamRange& r) {
        if (r.stated()) box[key] = {r.lo, r.hi};
      };
      range("time_constant_s", u.time_constant);
      range("command_delay_s", u.command_delay);
      range("deadband", u.deadband);
      range("max_acceleration_factor", u.max_acceleration_factor);
      range("pendulum_damping", u.pendulum_damping);
      range("pendulum_length_m", u.pendulum_length);
    }
    j["hydraulics"] = {{"model", params(s.actuators)},
                       {"plant", params(s.Plant())},
                       {"plant_is_model", !s.has_plant},
                       {"uncertainty", box},
                       {"plant_within_uncertainty", u.Contains(s.actuators, s.Plant())}};
  }
  {
    const CraneSim::EndStopImpacts& e = run.end_stops;
    nlohmann::json impacts = {{"count", e.count}, {"threshold_speed_fraction", CraneSim::kEndStopImpactFraction}};
    if (e.count > 0)
      impacts.update({{"worst_speed_fraction", e.worst_fraction}, {"joint", run.end_stop_joint},
                      {"t_s", e.worst_t}});
    j["end_stop_impacts"] = impacts;
  }
  if (run.separation_kept) {
    nlohmann::json stops = nlohmann::json::array();
    for (const auto& st : run.protective_stops)
      stops.push_back({{"t_s", st.t}, {"distance_m", st.distance}, {"link", st.link}, {"cell", Vec3(st.cell_W)},
                       {"why", st.hidden ? "unobserved space that could hide a person" : "arrived where a scan had seen it empty"},
                       {"duration_s", st.duration}});
    const SeparationTerms& t = run.separation;
    j["people_separation"] = {{"separation_m", t.separation},
                              {"approach_speed_m_s", t.approach_speed},
                              {"crane_speed_m_s", t.crane_speed},
                              {"reaction_time_s", t.reaction_time},
                              {"stopping_time_s", t.stopping_time},
                              {"intrusion_m", t.intrusion},
                              {"protective_stop_cycles", run.protective_stop_cycles},
                              {"protective_stops", stops}};
  }
  if (!run.judge.min_person_separation_pair.empty() || run.judge.separation > 0) {
    auto or_null = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
    j["judge"]["people"] = {{"min_separation_m", or_null(run.judge.min_person_separation)},
                            {"min_separation_time_s", run.judge.min_person_separation_time},
                            {"min_separation_pair", run.judge.min_person_separation_pair},
                            {"moving_within_m", run.judge.separation},
                            {"steps_moving_within", run.judge.steps_within_separation},
                            {"time_moving_within_s", run.judge.time_within_separation},
                            {"breached", run.judge.WithinSeparation()}};
  }
  j["safety_filter"] = {{"changed_cycles", run.filter_cycles},
                        {"task_altered_cycles", run.task_altered_cycles},
                        {"hard_brake_cycles", run.hard_brake_cycles},
                        {"safety_stop_cycles", run.safety_stop_cycles},
                        {"margin_brake_cycles", run.margin_brake_cycles},
                        {"accel_limit_breaks", run.accel_limit_breaks},
                        {"accel_governed_cycles", run.accel_governed_cycles},
                        {"peak_commanded_tcp_acceleration_m_s2", run.peak_commanded_tcp_acceleration},
                        {"min_clearance_m", std::isfinite(run.min_backend_clearance) ? nlohmann::json(run.min_backend_clearance) : nlohmann::json(nullptr)},
                        {"min_point_distance_m", std::isfinite(run.min_point_distance) ? nlohmann::json(run.min_point_distance) : nlohmann::json(nullptr)}};
  j["unknown_space"] = {{"shadow_cells", run.environment.unknown.shadow_cells},
                        {"never_observed_cells", run.environment.unknown.never_observed_cells}};
  if (run.perception.merges > 0) {
    const PerceptionStats& p = run.perception;
    const TimeStats m = Summarize(p.merge_seconds), b = Summarize(p.backend_update_seconds);
    j["live_map"] = {{"merges", p.merges},
                     {"merge_ms", {{"median", m.median * 1e3}, {"p99", m.p99 * 1e3}, {"max", m.max * 1e3}}},
                     {"backend_update_ms", {{"median", b.median * 1e3}, {"p99", b.p99 * 1e3}, {"max", b.max * 1e3}}},
                     {"returns", p.returns},
                     {"self_filtered", p.self_filtered},
                     {"beams_traced", p.beams_traced},
                     {"cells_crossed", p.cells_crossed},
                     {"cells", {{"observed_free", p.counts.free}, {"occupied", p.counts.occupied},
                                {"declared_free", p.counts.declared_free}, {"unobserved", p.counts.unobserved},
                                {"frontier", p.counts.frontier}}}};
  }
  j["mapped_volume"] = {{"boundary_cycles", run.mapped_boundary_cycles},
                        {"min_clearance_m", std::isfinite(run.min_mapped_boundary_clearance) ? nlohmann::json(run.min_mapped_boundary_clearance) : nlohmann::json(nullptr)}};
  j["stop_cycles"] = run.stop_cycles;
  j["guidance"] = nlohmann::json::array();
  for (const GuidanceEvent& e : run.guidance_events) {
    nlohmann::json via = nlohmann::json::array();
    for (const auto& p : e.via) via.push_back({p.x(), p.y(), p.z()});
    j["guidance"].push_back({{"t_s", e.t}, {"goal", e.goal}, {"what", e.what}, {"via", via}});
  }
  {
    char flags[160];
    protocol::FlagsToString(run.stop_flags, flags, sizeof flags);
    j["stop_flags"] = flags;
  }
  return j;
}

namespace {
// What the safety filter did on a cycle, for trajectory.csv's `filter` column: the strongest of
// its interventions (a safety stop over a hard brake over a margin brake over the acceleration
// limit broken for safety over a smoothed command over a changed one).
const char* FilterEvent(const ApfStepInfo& c) {
  if (c.filter.safety_stop || c.safety_stop) return "safety_stop";
  if (c.filter.hard_brake) return "hard_brake";
  if (c.filter.margin_brake) return "margin_brake";
  if (c.acceleration_needed_for_safety) return "over_limit";
  if (c.acceleration_governed) return "governed";
  if (c.filter.changed) return "changed";
  return "none";
}
}  // namespace

void WriteLogs(const RunResult& run, const std::string& dir) {
  // Three files written side by side, each renamed into place only when all of it is written.
  AtomicOutput traj_file(dir + "/trajectory.csv"), pairs_file(dir + "/pairs.csv"), timing_file(dir + "/timing.csv");
  std::ostream& traj = traj_file.stream();
  std::ostream& pairs = pairs_file.stream();
  std::ostream& timing = timing_file.stream();
  traj << "t,goal";
  if (!run.log.empty()) {
    for (Eigen::Index i = 0; i < run.log[0].q.size(); ++i) traj << ",q" << i;
    for (Eigen::Index i = 0; i < run.log[0].q_dot.size(); ++i) traj << ",qd" << i;
  }
  traj << ",tcp_x,tcp_y,tcp_z,judge_clearance_m,backend_min_m,swing_rad,damped_points,ee_points,body_points,"
          "commanded_tcp_acceleration_m_s2,filter\n";
  pairs << "t";
  for (const auto& n : run.pair_names) pairs << "," << n;
  pairs << "\n";
  timing << "t,query_us,controller_us\n";
  traj << std::setprecision(9);
  pairs << std::setprecision(6);
  for (const auto& c : run.log) {
    traj << c.t << "," << c.goal;
    for (Eigen::Index i = 0; i < c.q.size(); ++i) traj << "," << c.q[i];
    for (Eigen::Index i = 0; i < c.q_dot.size(); ++i) traj << "," << c.q_dot[i];
    traj << "," << c.p_WG.x() << "," << c.p_WG.y() << "," << c.p_WG.z() << "," << c.judge_clearance << ","
         << (std::isfinite(c.backend_min) ? c.backend_min : -1.0) << "," << c.controller.swing_amplitude << ","
         << c.controller.damped_points << "," << c.controller.end_effector_points << "," << c.controller.body_points << ","
         << c.controller.commanded_tcp_acceleration << "," << FilterEvent(c.controller) << "\n";
    pairs << c.t;
    for (double d : c.pair_distance) pairs << "," << (std::isfinite(d) ? d : -1.0);
    pairs << "\n";
    timing << c.t << "," << c.query_us << "," << c.controller_us << "\n";
  }
  traj_file.Commit();
  pairs_file.Commit();
  timing_file.Commit();
  WritePly(dir + "/environment.ply", run.environment.cloud);
}

void PlotRun(const std::string& dir) {
  // No shell: a run folder named with a quote and a ';' ran what followed it as a command.
  const std::vector<std::string> argv = {"/usr/bin/python3", DefaultDataPath("scripts/plot_run.py"), dir};
  if (RunProgram(argv, /*quiet=*/true) != 0)
    std::cerr << "craneguard: warning: plotting failed (" << argv[0] << " " << argv[1] << " " << argv[2] << ")\n";
}

}  // namespace craneguard::tools
