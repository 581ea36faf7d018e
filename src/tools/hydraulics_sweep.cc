#include "hydraulics_sweep.h"

#include <algorithm>
#include <atomic>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"

namespace craneguard::tools {

ActuatorParams HydraulicsVariant::Apply(const Scenario& s) const {
  ActuatorParams a = s.actuators;
  a.time_constant = time_constant;
  a.deadband = deadband;
  a.deadband_compensation = compensated;
  a.max_acceleration_factor = s.actuators.max_acceleration_factor * acceleration_scale;
  a.pendulum_damping = pendulum_damping;
  a.command_delay = delay_periods * s.control_period;
  return a;
}

std::vector<HydraulicsVariant> HydraulicsGrid(const std::string& levels) {
  std::vector<double> lags, deadbands, accels, dampings;
  std::vector<int> delays;
  if (levels == "corners") {
    lags = {0.05, 0.40};
    deadbands = {0.0, 0.15};
    accels = {0.5, 1.0};
    dampings = {0.10, 0.5};
    delays = {1, 3};
  } else if (levels == "full") {
    lags = {0.05, 0.12, 0.25, 0.40};
    deadbands = {0.0, 0.08, 0.15};
    accels = {0.5, 0.75, 1.0};
    dampings = {0.10, 0.25, 0.5};
    delays = {1, 2, 3};
  } else if (levels == "proof") {
    // Both ends of lag and deadband (± compensation), each with the benign and with the hardest
    // setting of the other three (acceleration ×1, damping 0.5, delay 1 / ×0.5, 0.10, 3).
    std::vector<HydraulicsVariant> grid;
    for (double lag : {0.05, 0.40})
      for (auto [db, comp] : {std::pair{0.0, true}, std::pair{0.15, true}, std::pair{0.15, false}}) {
        grid.push_back({lag, db, comp, 1.0, 0.5, 1});
        grid.push_back({lag, db, comp, 0.5, 0.10, 3});
      }
    return grid;
  } else if (levels == "ci") {
    return {{0.40, 0.15, true, 0.5, 0.10, 3}, {0.40, 0.15, false, 0.5, 0.10, 3}};
  } else {
    throw ArgumentError("--levels must be proof, corners, full or ci, got '" + levels + "'");
  }
  std::vector<HydraulicsVariant> grid;
  for (double lag : lags)
    for (double db : deadbands)
      for (bool comp : {true, false}) {
        if (db == 0.0 && !comp) continue;  // no deadband: nothing to compensate
        for (double acc : accels)
          for (double damp : dampings)
            for (int delay : delays) grid.push_back({lag, db, comp, acc, damp, delay});
      }
  return grid;
}

HydraulicsRow RunHydraulicsVariant(const Scenario& base, const Scene& scene, const EnvironmentModel& environment,
                                   const HydraulicsVariant& variant, bool safety_layer) {
  Scenario s = base;
  s.actuators = variant.Apply(base);
  s.controller.safety_layer = safety_layer;
  RunOptions options;
  options.record = false;
  options.scene = &scene;
  options.environment = &environment;
  const RunResult run = RunScenario(s, options);
  HydraulicsRow row;
  row.scenario = base.name;
  row.variant = variant;
  row.goals = static_cast<int>(s.goals.size());
  for (const auto& g : run.goals) row.reached += g.reached;
  row.collided = run.collided;
  row.reason = run.reason;
  row.min_certified_clearance = run.min_backend_clearance;
  row.min_true_clearance = run.judge.min_clearance;
  row.deepest_penetration = run.judge.deepest_penetration;
  row.deepest_pair = run.judge.deepest_penetration_pair;
  row.peak_tcp_acceleration = run.judge.peak_tcp_acceleration;
  row.peak_swing = run.judge.peak_swing;
  row.hard_brake_cycles = run.hard_brake_cycles;
  row.accel_limit_breaks = run.accel_limit_breaks;
  row.safety_stop_cycles = run.safety_stop_cycles;
  return row;
}

namespace {

struct Args {
  std::vector<std::string> scenarios;
  std::string levels = "corners";
  std::string csv;
  bool json = false;
  bool no_safety = false;
  int jobs = 1;
};

void Run(const Args& args) {
  if (args.jobs < 1 || args.jobs > 64) throw ArgumentError("--jobs must be in [1, 64]");
  const std::vector<HydraulicsVariant> grid = HydraulicsGrid(args.levels);
  // Every scenario read before the CSV is opened: --csv naming one of them (or a folder, a device,
  // a path that cannot be written) is refused before the first run, and nothing is replaced until
  // every run is in (an input the runs read later is refused at the commit).
  std::vector<Scenario> scenarios;
  for (const std::string& file : args.scenarios) scenarios.push_back(Scenario::Load(file));
  std::unique_ptr<AtomicOutput> csv_file;
  std::ostream* csv = nullptr;
  if (!args.csv.empty()) {
    csv_file = std::make_unique<AtomicOutput>(args.csv);
    csv = &csv_file->stream();
    *csv << "scenario,time_constant_s,deadband,compensated,acceleration_scale,pendulum_damping,delay_periods,goals,reached,collided,"
           "reason,min_certified_clearance_m,min_true_clearance_m,deepest_penetration_m,deepest_pair,peak_tcp_acceleration_m_s2,"
           "peak_swing_rad,hard_brake_cycles,accel_limit_breaks,safety_stop_cycles\n";
  }
  nlohmann::json out = nlohmann::json::array();
  int total_runs = 0, total_collisions = 0;
  std::cout << std::fixed;
  for (std::size_t n = 0; n < scenarios.size(); ++n) {
    const std::string& file = args.scenarios[n];
    const Scenario& scenario = scenarios[n];
    const Scene scene = LoadScene(scenario.scene);
    const EnvironmentModel environment = BuildScenarioEnvironment(scenario, scene);  // the same scan for every variant
    std::vector<HydraulicsRow> rows(grid.size());
    std::atomic<std::size_t> next{0};
    std::mutex error_mutex;
    std::string error;
    auto worker = [&] {
      for (std::size_t i; (i = next++) < grid.size();) {
        try {
          rows[i] = RunHydraulicsVariant(scenario, scene, environment, grid[i], !args.no_safety);
        } catch (const std::exception& e) {
          std::lock_guard<std::mutex> lock(error_mutex);
          error = e.what();
        }
      }
    };
    std::vector<std::thread> threads;
    for (int t = 1; t < args.jobs; ++t) threads.emplace_back(worker);
    worker();
    for (auto& t : threads) t.join();
    if (!error.empty()) throw LoadError(file, error);
    int reached = 0, collisions = 0, hard = 0, breaks = 0;
    std::map<std::string, int> reasons;
    double min_cert = std::numeric_limits<double>::infinity(), min_true = min_cert, peak_acc = 0, peak_swing = 0, deepest = 0;
    for (const HydraulicsRow& r : rows) {
      reached += r.reached == r.goals;
      collisions += r.collided;
      if (r.reached != r.goals) ++reasons[ShortName(r.reason)];
      min_cert = std::min(min_cert, r.min_certified_clearance);
      min_true = std::min(min_true, r.min_true_clearance);
      deepest = std::max(deepest, r.deepest_penetration);
      peak_acc = std::max(peak_acc, r.peak_tcp_acceleration);
      peak_swing = std::max(peak_swing, r.peak_swing);
      hard += r.hard_brake_cycles > 0;
      breaks += r.accel_limit_breaks > 0;
      if (csv) {
        const auto& v = r.variant;
        *csv << r.scenario << "," << v.time_constant << "," << v.deadband << "," << v.compensated << "," << v.acceleration_scale << ","
            << v.pendulum_damping << "," << v.delay_periods << "," << r.goals << "," << r.reached << "," << r.collided << ","
            << ShortName(r.reason) << "," << r.min_certified_clearance << "," << r.min_true_clearance << "," << r.deepest_penetration
            << "," << r.deepest_pair << "," << r.peak_tcp_acceleration << "," << r.peak_swing << "," << r.hard_brake_cycles << ","
            << r.accel_limit_breaks << "," << r.safety_stop_cycles << "\n";
      }
      if (!args.json && (r.collided || args.levels == "ci"))  // --json prints one JSON object and nothing else
        std::cout << "  " << r.scenario << " lag " << r.variant.time_constant << " deadband " << r.variant.deadband
                  << (r.variant.compensated ? " (compensated)" : " (not compensated)") << " accel x" << r.variant.acceleration_scale
                  << " damping " << r.variant.pendulum_damping << " delay " << r.variant.delay_periods << ": reached " << r.reached
                  << "/" << r.goals << (r.collided ? ", COLLISION " : ", no collision") << (r.collided ? std::to_string(r.deepest_penetration) + " m deep, " + r.deepest_pair : "")
                  << (r.reached != r.goals ? std::string(", ") + ToString(r.reason) : "") << ", true clearance "
                  << std::setprecision(3) << r.min_true_clearance << " m\n";
    }
    total_runs += static_cast<int>(rows.size());
    total_collisions += collisions;
    std::string reason_text;
    for (const auto& [k, n] : reasons) reason_text += (reason_text.empty() ? "" : " ") + k + ":" + std::to_string(n);
    nlohmann::json j = {{"scenario", scenario.name}, {"runs", rows.size()}, {"reached", reached}, {"collisions", collisions},
                        {"stopped", reasons}, {"min_certified_clearance_m", min_cert}, {"min_true_clearance_m", min_true},
                        {"deepest_penetration_m", deepest}, {"peak_tcp_acceleration_m_s2", peak_acc}, {"peak_swing_rad", peak_swing},
                        {"runs_with_hard_braking", hard}, {"runs_over_accel_limit", breaks}};
    out.push_back(j);
    if (!args.json)
      std::cout << std::setprecision(3) << "| " << scenario.name << " | " << rows.size() << " | " << reached << " | "
                << (reason_text.empty() ? "-" : reason_text) << " | " << collisions << " | " << min_cert << " | " << min_true << " | "
                << peak_acc << " | " << std::setprecision(1) << peak_swing * 180 / M_PI << " | " << hard << " |\n"
                << std::flush;
  }
  if (csv_file) csv_file->Commit();
  if (args.json) std::cout << nlohmann::json{{"levels", args.levels}, {"scenarios", out}, {"collisions", total_collisions}}.dump(2) << "\n";
  else std::cout << "total: " << total_runs << " runs, " << total_collisions << " collisions\n";
}

}  // namespace

void AddHydraulicsCommand(CLI::App* app) {
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand("hydraulics", "Proof sweep over the hydraulics (lag, deadband, acceleration, damping, delay), strict judge");
  cmd->add_option("scenarios", args->scenarios, "Scenario YAML files")->required();
  cmd->add_option("--levels", args->levels, "proof (12 runs a scenario), corners (48), full (540) or ci (2)")->capture_default_str();
  cmd->add_option("--csv", args->csv, "One row per run");
  cmd->add_option("--jobs", args->jobs, "Runs in parallel")->capture_default_str();
  cmd->add_flag("--json", args->json, "Print the tables as JSON");
  cmd->add_flag("--no-safety-layer", args->no_safety, "The paper's controller alone");
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
