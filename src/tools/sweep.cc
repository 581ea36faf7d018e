#include "sweep.h"

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "object_loading.h"
#include "progress.h"
#include "run_folder.h"
#include "run_output.h"
#include "viewer_page.h"
#include "viewer_run_files.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"

namespace craneguard::tools {
namespace {

struct Variant {
  std::string name;
  bool safety_layer;
};

}  // namespace

SweepRecord RecordRun(int index, const std::string& variant, const std::string& backend, const Scenario& scenario, const RunResult& run) {
  SweepRecord r;
  r.run = index;
  r.variant = variant;
  r.backend = backend;
  r.goals = static_cast<int>(scenario.goals.size());
  r.goals_attempted = static_cast<int>(run.goals.size());
  for (const auto& g : run.goals) r.goals_reached += g.reached;
  r.reached = r.goals_reached == r.goals;
  r.refused = run.reason == FailureReason::kGoalUnreachable;
  r.reason = r.reached ? "" : (run.reason == FailureReason::kNone ? "error" : ShortName(run.reason));
  r.collided = run.collided;
  r.below_d_safe = run.judge.BelowDSafe();
  r.time_below_d_safe_s = run.judge.time_below_d_safe;
  r.people_breach = run.judge.WithinSeparation();
  r.protective_stops = static_cast<int>(run.protective_stops.size());
  r.end_stop_impacts = run.end_stops.count;
  r.accel_exceptions = run.commanded_acceleration.exceptions();
  r.accel_over_limit_other = run.commanded_acceleration.other;
  r.peak_commanded_tcp_acceleration_outside_stops = run.commanded_acceleration.peak_outside_stops;
  r.min_person_separation_m = run.judge.min_person_separation;
  r.stalled = run.stalled;
  r.judge_min_clearance_m = run.judge_min_clearance;
  const TimeStats q = Summarize(run.query_us);
  r.query_median_us = q.median;
  r.query_p99_us = q.p99;
  r.failure = run.failure;
  r.path_ratio = run.smoothness.path_ratio;
  r.joint_speed_reversals = run.smoothness.total_joint_speed_reversals();
  r.approach_retreat_cycles = run.smoothness.approach_retreat_cycles;
  r.peak_swing_rad = run.judge.peak_swing;
  return r;
}

void RunSweep(const Scenario& base, const SweepOptions& opt) {
  const int count = opt.count, only = opt.only;
  const uint64_t seed = opt.seed;
  const std::string& backend_list = opt.backends;
  const std::string& output = opt.output;
  if (count < 1 || count > 10000000) throw ArgumentError("--sweep: must be in [1, 10000000], got " + std::to_string(count));
  if (opt.shard.count > count) throw ArgumentError("--shard: more shards than variations");
  std::vector<std::string> backends;
  std::stringstream ss(backend_list);
  for (std::string b; std::getline(ss, b, ',');)
    if (!b.empty()) backends.push_back(b);
  const Scene scene0 = LoadScene(base.scene);
  if (backends.empty()) throw ArgumentError("--sweep-backends: no backend named");
  // The scenario and scene are read: --csv or --records naming one of them, a folder, a device or
  // a path that cannot be written is refused before the first run, not after the last.
  CheckOutputsWritable({opt.csv, opt.records});
  if (only >= count) throw ArgumentError("--sweep-only: must be below --sweep (" + std::to_string(count) + "), got " + std::to_string(only));
  if (!output.empty() && only < 0) throw ArgumentError("-o: a sweep writes run folders only of the variation --sweep-only K runs");
  const std::vector<Variant> variants = {{"paper + safety layer", true}, {"paper only", false}};
  if (only >= 0 && !output.empty())
    for (const Variant& v : variants) PrepareRunFolder(output + "/" + (v.safety_layer ? "safety" : "paper_only"));
  SweepMeta meta;
  meta.scenario = base.name;
  meta.runs = count;
  meta.seed = seed;
  meta.backends = backend_list;
  for (const auto& v : variants) meta.variants.push_back(v.name);
  std::vector<SweepRecord> records;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int redrawn = 0;
  Progress progress("sweep", static_cast<std::size_t>(only >= 0 ? 1 : count), opt.json);
  for (int i = 0; i < count; ++i) {
    if (only < 0) progress.Update(static_cast<std::size_t>(i));
    // One variation of the world, the goals and the scanner, run by both controller variants.
    Scene scene = scene0;
    Scenario scenario = base;
    double scale = 1.0;
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    // Draw until every goal leaves room for the hanging grabber beside the obstacle: a goal
    // inside the obstacle is no test of avoidance.
    for (int attempt = 0;; ++attempt) {
      scale = 1.0 + 0.2 * u(rng);
      offset = Eigen::Vector3d(0.3 * u(rng), 0.3 * u(rng), 0.0);
      scenario = base;
      for (auto& g : scenario.goals) g.p_WG += Eigen::Vector3d(0.3 * u(rng), 0.3 * u(rng), 0.1 * u(rng));
      scenario.goals.back().p_WG = scenario.start_tcp;  // and back to the start, as in the paper
      bool feasible = true;
      for (const auto& o : scene0.objects) {
        if (o.name != "obstacle") continue;
        const Eigen::Vector3d c = o.mesh_W.vertices.rowwise().mean() + offset;
        const Eigen::Vector3d half = 0.5 * scale * (o.mesh_W.BoundsMax() - o.mesh_W.BoundsMin());
        for (const auto& g : scenario.goals) {
          const Eigen::Vector2d outside = ((g.p_WG - c).head<2>().cwiseAbs() - half.head<2>()).cwiseMax(0.0);
          feasible = feasible && outside.norm() > 0.7;
        }
      }
      if (feasible || attempt > 50) break;
      ++redrawn;
    }
    for (auto& o : scene.objects) {
      if (o.name != "obstacle") continue;
      const Eigen::Vector3d c = o.mesh_W.vertices.rowwise().mean();
      const double zmin = o.mesh_W.vertices.row(2).minCoeff();
      for (Eigen::Index k = 0; k < o.mesh_W.vertices.cols(); ++k) {
        Eigen::Vector3d v = o.mesh_W.vertices.col(k);
        v.head<2>() = c.head<2>() + scale * (v.head<2>() - c.head<2>());
        v.z() = zmin + scale * (v.z() - zmin);  // still standing on the floor
        o.mesh_W.vertices.col(k) = v + offset;
      }
    }
    scene.scanner.X_WS.translation() += Eigen::Vector3d(0.5 * u(rng), 0.5 * u(rng), 0.2 * u(rng));
    scene.scanner.seed = seed + static_cast<uint64_t>(i);
    const std::string backend = backends[static_cast<std::size_t>(i) % backends.size()];
    if ((only >= 0 && i != only) || !opt.shard.Contains(i)) continue;
    for (std::size_t v = 0; v < variants.size(); ++v) {
      Scenario s = scenario;
      s.controller.safety_layer = variants[v].safety_layer;
      RunOptions options;
      options.record = only >= 0 && !output.empty();
      options.backend = backend;
      options.scene = &scene;
      RunResult run;
      try {
        run = RunScenario(s, options);
      } catch (const LoadError& e) {
        run.failure = e.what();  // e.g. an unreachable start in this variation
      }
      if (options.record) {
        const std::string dir = output + "/" + (variants[v].safety_layer ? "safety" : "paper_only");
        WriteLogs(run, dir);
        WriteFileAtomically(dir + "/summary.json", [&](std::ostream& out) { out << Summary(s, run).dump(2) << "\n"; });
        PlotRun(dir);
        WriteViewerRunFiles(s, run, dir);
        WriteViewerPage(dir, ViewerOptionsFromEnvironment());
      }
      SweepRecord record = RecordRun(i, variants[v].name, backend, s, run);
      record.obstacle_dx = offset.x();
      record.obstacle_dy = offset.y();
      record.obstacle_scale = scale;
      records.push_back(std::move(record));
    }
  }
  progress.Finish();
  meta.redrawn_infeasible_goals = redrawn;
  FinishSweep(meta, opt.shard, records, opt.csv, opt.records, opt.json);
}

}  // namespace craneguard::tools
