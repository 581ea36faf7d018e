// craneguard simulate SCENARIO.yaml -o RUN_DIR: the closed-loop run of a scenario, its logs, a
// summary and plots.

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "time_stats.h"
#include "option_ranges.h"
#include "json_util.h"
#include "object_loading.h"
#include "common/input_file.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/server/protocol.h"
#include "craneguard/sim/scenario.h"
#include "craneguard/sim/scene_family.h"
#include "run_folder.h"
#include "run_output.h"
#include "sweep.h"
#include "viewer_page.h"
#include "viewer_run_files.h"

namespace fs = std::filesystem;

namespace craneguard::tools {
namespace {

struct SimulateArgs {
  std::string scenario;
  std::string output;
  std::string backend;
  bool no_avoidance = false;
  bool no_guidance = false;
  bool no_safety = false;
  bool no_plots = false;
  bool json = false;
  int sweep = 0;
  uint64_t seed = 1;
  std::string sweep_backends = "eobb,eobb_refined";
  std::string csv;
  int sweep_only = -1;
  std::string shard;
  bool shard_given = false;  // --shard '' is an error, not the whole sweep
  std::string records;
  std::string server;
  std::string server_key;
  std::string server_scan_key;
  bool realtime = false;
  bool no_viewer = false;
};

void Run(const SimulateArgs& args) {
  if (IsSceneFamilyFile(args.scenario))
    throw ArgumentError(args.scenario + ": a scene family, not a scenario: run its members with craneguard campaign " + args.scenario +
                        " --runs N");
  Scenario scenario = Scenario::Load(args.scenario);
  if (args.sweep > 0) {
    SweepOptions sweep;
    sweep.count = args.sweep;
    sweep.seed = args.seed;
    sweep.backends = args.backend.empty() ? args.sweep_backends : args.backend;
    sweep.csv = args.csv;
    sweep.records = args.records;
    sweep.json = args.json;
    sweep.only = args.sweep_only;
    sweep.output = args.output;
    if (args.shard_given) sweep.shard = ShardSpec::Parse(args.shard);
    RunSweep(scenario, sweep);
    return;
  }
  if (args.shard_given || !args.records.empty()) throw ArgumentError("--shard and --records: only with --sweep N");
  // Without --sweep they were ignored in silence: a run with no --csv written, not variation K.
  if (args.sweep_only >= 0 || !args.csv.empty()) throw ArgumentError("--sweep-only and --csv: only with --sweep N");
  if (args.no_safety) scenario.controller.safety_layer = false;
  RunOptions options;
  options.avoidance = !args.no_avoidance;
  options.guidance = !args.no_guidance;
  options.backend = args.backend;
  options.server = args.server;
  options.server_key = args.server_key;
  options.server_scan_key = args.server_scan_key;
  options.realtime = args.realtime;
  // The scenario and what it names are read: the run folder is checked before the run.
  if (!args.output.empty()) PrepareRunFolder(args.output);
  const RunResult run = RunScenario(scenario, options);
  nlohmann::json summary = Summary(scenario, run);
  summary["avoidance"] = options.avoidance;
  summary["safety_layer"] = scenario.controller.safety_layer;
  if (!args.output.empty()) {
    WriteLogs(run, args.output);
    WriteFileAtomically(args.output + "/summary.json", [&](std::ostream& out) { out << summary.dump(2) << "\n"; });
    if (!args.no_plots) PlotRun(args.output);
    WriteViewerRunFiles(scenario, run, args.output);
    if (!args.no_viewer) WriteViewerPage(args.output, ViewerOptionsFromEnvironment());
  }
  if (args.json) {
    std::cout << summary.dump(2) << "\n";
    return;
  }
  std::cout << "scenario " << scenario.name << ", backend " << run.backend << ", avoidance " << (options.avoidance ? "on" : "off")
            << ", safety layer " << (scenario.controller.safety_layer ? "on" : "off") << "\n";
  for (std::size_t g = 0; g < summary["goals"].size(); ++g) {
    const auto& goal = summary["goals"][g];
    const bool tried = goal["time_s"].is_number();
    std::cout << "  goal " << g << ": " << (goal["reached"].get<bool>() ? "reached" : tried ? "NOT reached" : "not tried (a run stops at its first missed goal)");
    if (tried) {
      const GoalSmoothness& m = run.goals[g].smoothness;
      std::cout << " after " << std::fixed << std::setprecision(2) << goal["time_s"].get<double>() << " s; path "
                << m.path_ratio << "x the straight line, " << m.total_joint_speed_reversals() << " joint speed reversals, "
                << m.approach_retreat_cycles << " approach-retreat cycles, " << std::setprecision(3) << m.height_overshoot
                << " m height overshoot";
    }
    std::cout << "\n";
  }
  std::cout << std::fixed << std::setprecision(3) << "  judge (every " << scenario.actuators.step * 1000 << " ms step, signed, link-link too): "
            << (run.collided ? "COLLISION" : "collision-free") << ", minimum clearance " << run.judge_min_clearance << " m ("
            << run.judge.min_clearance_pair << " at " << run.judge.min_clearance_time << " s)";
  if (run.collided)
    std::cout << ", deepest penetration " << run.judge.deepest_penetration << " m (" << run.judge.deepest_penetration_pair << " at "
              << run.judge.deepest_penetration_time << " s, " << run.judge.steps_in_contact << " steps in contact)";
  if (run.judge.BelowDSafe()) {
    std::cout << "\n  BELOW d_safe " << run.judge.d_safe << " m for " << run.judge.time_below_d_safe << " s ("
              << run.judge.steps_below_d_safe << " steps, " << run.judge.cycles_below_d_safe << " cycles):";
    for (const auto& b : run.judge.below_d_safe)
      std::cout << " " << b.pair << " " << b.time_s << " s, deepest " << b.min_clearance << " m at " << b.min_clearance_time << " s;";
  } else {
    std::cout << "; never below d_safe " << run.judge.d_safe << " m";
  }
  if (!run.judge.min_person_separation_pair.empty()) {
    std::cout << "\n  people: closest " << run.judge.min_person_separation << " m (" << run.judge.min_person_separation_pair << " at "
              << run.judge.min_person_separation_time << " s)";
    if (run.judge.WithinSeparation())
      std::cout << "; MOVING WITHIN " << run.judge.separation << " m of a person for " << run.judge.time_within_separation << " s";
    else if (run.judge.separation > 0)
      std::cout << "; never moving within " << run.judge.separation << " m of one";
  }
  if (run.separation_kept) {
    const SeparationTerms& t = run.separation;
    std::cout << "\n  people separation " << t.separation << " m = (" << t.approach_speed << " + " << t.crane_speed << " m/s) x ("
              << t.reaction_time << " + " << t.stopping_time << " s) + " << t.intrusion << " m: " << run.protective_stops.size()
              << " protective stops (" << run.protective_stop_cycles << " cycles)";
    for (const auto& st : run.protective_stops)
      std::cout << "\n    at " << st.t << " s for " << st.duration << " s: " << st.link << " " << st.distance << (st.hidden ? " m from unobserved space that could hide a person at (" : " m from what arrived at (")
                << st.cell_W.x() << ", " << st.cell_W.y() << ", " << st.cell_W.z() << ")";
  }
  if (run.end_stops.count > 0)
    std::cout << "\n  END-STOP IMPACTS: " << run.end_stops.count << ", the worst '" << run.end_stop_joint << "' at "
              << 100 * run.end_stops.worst_fraction << " % of its top speed at " << run.end_stops.worst_t << " s (the cushioning takes "
              << 100 * CraneSim::kEndStopImpactFraction << " %)";
  else
    std::cout << "\n  no end-stop impact (every joint reached its limits below " << 100 * CraneSim::kEndStopImpactFraction << " % of its top speed)";
  std::cout << "\n  peak TCP acceleration " << run.judge.peak_tcp_acceleration << " m/s^2, peak swing "
            << run.judge.peak_swing * 180 / M_PI << " deg; safety filter changed " << run.filter_cycles << " cycles ("
            << run.task_altered_cycles << " altering the TCP task, " << run.hard_brake_cycles << " braking at the hydraulic limit, "
            << run.safety_stop_cycles << " safety stops, " << run.margin_brake_cycles << " braking at the margin, "
            << run.accel_limit_breaks << " over the TCP acceleration limit, "
            << run.accel_governed_cycles << " smoothed to stay within it)\n";
  {
    const RunResult::CommandedAcceleration& a = run.commanded_acceleration;
    std::cout << "  commanded TCP acceleration: peak " << a.peak << " m/s^2, " << a.peak_outside_stops
              << " outside protective stops; over the " << a.limit << " m/s^2 limit on " << a.exceptions() << " protective-stop cycles ("
              << a.hard_brake << " hard brake, " << a.safety_stop << " safety stop, " << a.stop_ramp << " stop ramp, " << a.protective_stop
              << " people stop) and " << a.other << " others\n";
    if (scenario.has_plant || scenario.actuator_uncertainty.stated()) {
      const ActuatorParams& m = scenario.actuators;
      const ActuatorParams& p = scenario.Plant();
      std::cout << "  hydraulics: the filter's model lag " << m.time_constant << " s, delay " << m.command_delay << " s, deadband "
                << m.deadband << ", accel x" << m.max_acceleration_factor << "; the crane's " << p.time_constant << " s, "
                << p.command_delay << " s, " << p.deadband << ", x" << p.max_acceleration_factor << ", "
                << (scenario.actuator_uncertainty.Contains(m, p) ? "inside" : "OUTSIDE") << " the filter's stated uncertainty\n";
    }
  }
  std::cout << "  unknown space: " << run.environment.unknown.shadow_cells << " shadow cells filled, "
            << run.environment.unknown.never_observed_cells << " never-observed frontier cells left free\n"
            << "  mapped volume (the working area, nothing scanned beyond): a link within its margin of the boundary in "
            << run.mapped_boundary_cycles << " cycles";
  if (run.perception.merges > 0) {
    const TimeStats merge = Summarize(run.perception.merge_seconds);
    const TimeStats backend = Summarize(run.perception.backend_update_seconds);
    const ObservedSpaceCounts& c = run.perception.counts;
    std::cout << "\n  live map: " << run.perception.merges << " merges, each " << merge.median * 1e3 << " ms median, "
              << merge.p99 * 1e3 << " ms p99, " << merge.max * 1e3 << " ms max (one core), then the backend "
              << backend.median * 1e3 << " ms median, " << backend.p99 * 1e3 << " ms p99, " << backend.max * 1e3 << " ms max; "
              << run.perception.returns
              << " returns, " << run.perception.self_filtered << " of them the crane's own; " << run.perception.beams_traced
              << " beams traced through " << run.perception.cells_crossed << " cells; cells: " << c.free << " observed free, "
              << c.occupied << " occupied, " << c.declared_free << " declared free, " << c.unobserved << " unobserved ("
              << c.frontier << " at the frontier, the environment's unobserved points)";
  }
  if (run.mapped_boundary_cycles > 0) std::cout << ", closest " << run.min_mapped_boundary_clearance << " m certified";
  std::cout << "\n"
            << "  TCP path " << run.path_length << " m in " << run.cycles << " cycles\n"
            << std::setprecision(1) << "  query us: median " << summary["query_us"]["median"].get<double>() << ", p99 "
            << summary["query_us"]["p99"].get<double>() << ", max " << summary["query_us"]["max"].get<double>() << "\n"
            << "  controller us: median " << summary["controller_us"]["median"].get<double>() << ", p99 "
            << summary["controller_us"]["p99"].get<double>() << ", max " << summary["controller_us"]["max"].get<double>() << "\n";
  if (run.stop_cycles > 0) {
    char flags[160];
    protocol::FlagsToString(run.stop_flags, flags, sizeof flags);
    std::cout << "  stopped (ramped down) in " << run.stop_cycles << " cycles: " << flags << "\n";
  }
  for (const GuidanceEvent& e : run.guidance_events)
    std::cout << "  guidance, goal " << e.goal << " at " << std::setprecision(2) << e.t << " s: " << e.what << "\n";
  if (!run.failure.empty()) std::cout << "  " << run.failure << "\n";
  if (!args.output.empty()) std::cout << "  logs, summary.json and plots in " << args.output << "\n";
  if (!args.output.empty() && !args.no_viewer) std::cout << "  3D viewer: " << args.output << "/viewer.html (craneguard view " << args.output << ")\n";
}

}  // namespace

void AddSimulateCommand(CLI::App* app) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* cmd = app->add_subcommand("simulate", "Run a scenario in closed loop: controller, simulated crane, judge");
  cmd->add_option("scenario", args->scenario, "Scenario YAML (scenarios/*.yaml)")->required();
  cmd->add_option("-o,--output", args->output, "Run folder for logs, summary.json and plots");
  cmd->add_option("--backend", args->backend, "Override the scenario's distance backend");
  cmd->add_flag("--no-avoidance", args->no_avoidance, "Disable collision avoidance (the straight run)");
  cmd->add_flag("--no-guidance", args->no_guidance, "No intermediate targets when the APF stalls (the paper's controller with its safety filter only)");
  cmd->add_flag("--no-safety-layer", args->no_safety, "Run the paper's controller alone");
  cmd->add_flag("--no-plots", args->no_plots, "Skip the PNG plots");
  cmd->add_flag("--no-viewer", args->no_viewer, "Skip viewer.html (the files it is built from are still written)");
  cmd->add_flag("--json", args->json, "Print the summary as JSON");
  cmd->add_option("--sweep", args->sweep, "Run N seeded variations (safety layer on and off) and print their statistics")->check(Within(1, 100'000));
  cmd->add_option("--seed", args->seed, "Seed of the sweep")->capture_default_str();
  cmd->add_option("--sweep-backends", args->sweep_backends, "Backends the sweep alternates")->capture_default_str();
  cmd->add_option("--csv", args->csv, "With --sweep: one row per run");
  cmd->add_option("--server", args->server, "host:port of a collision server serving this scenario (craneguard serve)");
  cmd->add_option("--server-key", args->server_key, "This client's key file for --server (e.g. configs/demo_keys/crane.key)");
  cmd->add_option("--server-scan-key", args->server_scan_key,
                  "With --server and a scenario with a live map (perception:): a scanner client's key file, under which the "
                  "crane's scans stream to the server (e.g. configs/demo_keys/scanner.key)");
  cmd->add_flag("--realtime", args->realtime, "Pace the loop to the control period on the wall clock");
  cmd->add_option("--sweep-only", args->sweep_only, "With --sweep: run only variation K (logs to -o, to study it)")->check(Within(0, 100'000));
  CLI::Option* shard = cmd->add_option("--shard", args->shard,
                  "With --sweep: run only slice i of K (i/K, 1-based; variation j is in slice j mod K + 1); merge with merge-sweep");
  cmd->add_option("--records", args->records, "With --sweep: write every run as mergeable JSON (craneguard merge-sweep)");
  cmd->callback([args, shard] {
    args->shard_given = shard->count() > 0;
    Run(*args);
  });
}

}  // namespace craneguard::tools
