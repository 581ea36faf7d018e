// craneguard bench: every method on the same clouds and poses in one run, for the scanned
// environment and for environments 10× and 100× denser (or, --layout faces, as many points drawn
// exactly on the scene's faces: a floor plane and a box, the layout that breaks median splits):
// - per query: the grabber (1000 points) against the environment, margin 0.3 m, in seeded pose
//   sequences (10 cycles of 3 mm and 0.3° each, so warm starts matter as on a crane), half of
//   them starting close (0.02–0.3 m) and half far (0.3–1.5 m); plus the environment's build time;
// - per cycle: all pairs of one control cycle, cycle by cycle along the paper's path.
// - the monitor's share (--modes monitor): every Nth pair a cycle, as the server's monitor runs;
// - per environment update (--modes update): a batch of 30 000 raw returns through the live map
//   to a world answering from the new environment;
// - per merge (--modes merge, a scenario with lidars): the live map's time from a batch of returns
//   to query-ready, and beams merged per second.
// Median, p99 and max, and each method's ratio to the first method (the production backend).
// `fcl_points` is the fcl backend in its point mode; `nanoflann` a bench-only reference.

#include <chrono>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>
#include <type_traits>

#include "bench_clouds.h"
#include "bench_update.h"
#include "commands.h"
#include "data_paths.h"
#include "option_ranges.h"
#include "json_util.h"
#include "nanoflann_baseline.h"
#include "progress.h"
#include "object_loading.h"
#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/cloud_filters.h"
#include "craneguard/environment/scene.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/scenario.h"

namespace craneguard::tools {
namespace {

struct BenchArgs {
  std::string scenario = DefaultDataPath("scenarios/paper.yaml");
  std::string backends = "dualtree,eobb,eobb_refined,brute,fcl_points,nanoflann";
  std::string cycle_backends = "";  // empty: the same as backends
  std::string densities = "1,10,100";
  std::string modes = "query,cycle";
  std::string layout = "scan";
  int cycles = 400;
  int queries = 1000;
  int warmup = 20;
  int monitor_every = 13;  // the shipped server configuration's monitor period
  int batch_points = 30000;
  int batches = 40;
  double budget = 4.0;
  uint64_t seed = 1;
  bool json = false;
};

template <typename T>
std::vector<T> SplitList(const std::string& s, const std::string& option = "") {
  std::vector<T> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    if (item.empty()) continue;
    std::istringstream in(item);
    T v;
    // The whole item: "1.5" or "1e9" read as an integer stopped at the '.' or the 'e' (1).
    if (!(in >> v) || !(in >> std::ws).eof())
      throw ArgumentError((option.empty() ? "" : option + ": ") + "cannot read '" + item + "' in the list '" + s + "'" +
                          (std::is_integral_v<T> ? " (each a whole number)" : ""));
    out.push_back(v);
  }
  return out;
}

// A method name as a backend configuration: `fcl_points` is fcl's point mode; a scenario's own
// backend keeps its options.
BackendConfig MethodConfig(const BackendConfig& scenario_config, const std::string& method) {
  BackendConfig config = scenario_config;
  const std::string backend = method == "fcl_points" ? "fcl" : method;
  if (config.backend != backend) config.options.clear();
  config.backend = backend;
  if (method == "fcl_points") config.options["mode"] = "points";
  return config;
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

struct QueryPose {
  Eigen::Isometry3d X_WA;
  bool close;  // the sequence started at 0.02–0.3 m clearance
};

// Seeded pose sequences of the link near the environment: each starts with the link's extreme
// point at a drawn clearance above or beside a random environment point, then moves 3 mm and
// 0.3° a cycle for 10 cycles.
std::vector<QueryPose> QueryPoses(const PointCloud& link, const PointCloud& env, int count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_int_distribution<Eigen::Index> pick(0, env.points.cols() - 1);
  const Eigen::Vector3d centroid = link.points.cast<double>().rowwise().mean();
  std::vector<QueryPose> poses;
  for (int s = 0; static_cast<int>(poses.size()) < count; ++s) {
    const bool close = s % 2 == 0;
    const double clearance = close ? std::uniform_real_distribution<double>(0.02, 0.3)(rng)
                                   : std::uniform_real_distribution<double>(0.3, 1.5)(rng);
    Eigen::Vector3d n(g(rng), g(rng), std::abs(g(rng)));
    n.normalize();
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = Eigen::Quaterniond(Eigen::Vector4d(g(rng), g(rng), g(rng), g(rng)).normalized()).toRotationMatrix();
    double support = 0;
    for (Eigen::Index i = 0; i < link.points.cols(); ++i)
      support = std::max(support, -(X.linear() * (link.points.col(i).cast<double>() - centroid)).dot(n));
    const Eigen::Vector3d e = env.points.col(pick(rng)).cast<double>();
    X.translation() = e + n * (clearance + support) - X.linear() * centroid;
    const Eigen::Vector3d step = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized() * 0.003;
    const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    for (int c = 0; c < 10 && static_cast<int>(poses.size()) < count; ++c) {
      poses.push_back({X, close});
      X.translation() += step;
      X.linear() = Eigen::AngleAxisd(0.3 * M_PI / 180.0, axis).toRotationMatrix() * X.linear();
    }
  }
  return poses;
}

nlohmann::json StatsJson(const TimeStats& t) {
  return {{"median", t.median}, {"p99", t.p99}, {"max", t.max}, {"mean", t.mean}};
}

std::string Ratio(double value, double reference) {
  if (!(reference > 0)) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(value / reference < 10 ? 2 : 0) << value / reference << "x";
  return s.str();
}

// Per query: the grabber against the whole environment, for every method, same poses.
nlohmann::json RunQueries(const BenchArgs& args, const BackendConfig& scenario_config, const PointCloud& link,
                          const PointCloud& env, int density) {
  const std::vector<QueryPose> poses = QueryPoses(link, env, args.queries, args.seed + static_cast<uint64_t>(density));
  const double margin = 0.3;
  nlohmann::json rows = nlohmann::json::array();
  struct Row {
    std::string method;
    double build_ms;
    TimeStats all, close, far;
    std::size_t done, within, exhausted;
  };
  std::vector<Row> table;
  for (const auto& method : SplitList<std::string>(args.backends)) {
    BackendConfig config = MethodConfig(scenario_config, method);
    config.margin = margin;
    auto backend = CreateBackend(config);
    backend->AddObject({"grabber", link, nullptr, nullptr, {}});
    const auto b0 = std::chrono::steady_clock::now();
    backend->AddObject({"environment", env, nullptr, nullptr, {}});
    const double build_ms = 1e3 * Seconds(b0);
    backend->AddPair(0, 1);
    std::vector<double> all, close, far;
    std::size_t within = 0, exhausted = 0;
    const auto started = std::chrono::steady_clock::now();
    PairResult r;
    for (const auto& pose : poses) {
      const auto t0 = std::chrono::steady_clock::now();
      backend->ComputeDistance(0, pose.X_WA, Eigen::Isometry3d::Identity(), margin, &r);
      const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
      all.push_back(us);
      (pose.close ? close : far).push_back(us);
      within += r.within_margin();
      exhausted += r.status == DistanceStatus::kBudgetExhausted;
      if (Seconds(started) > args.budget) break;
    }
    table.push_back({method, build_ms, Summarize(all), Summarize(close), Summarize(far), all.size(), within, exhausted});
  }
  const Row& ref = table.front();
  if (!args.json) {
    std::cout << "\nper query, environment ×" << density << (args.layout == "faces" ? " on the scene's faces" : "") << " (" << env.size() << " points), grabber " << link.size()
              << " points, " << poses.size() << " poses (half starting at 0.02–0.3 m, half at 0.3–1.5 m), margin "
              << margin << " m; ratios are to " << ref.method << "\n"
              << std::left << std::setw(12) << "method" << std::right << std::setw(10) << "build ms" << std::setw(8)
              << "queries" << std::setw(8) << "within" << std::setw(11) << "median us" << std::setw(10) << "p99 us"
              << std::setw(10) << "max us" << std::setw(12) << "close p99" << std::setw(11) << "far p99" << std::setw(10)
              << "×median" << std::setw(9) << "×p99" << std::setw(9) << "×max" << "\n";
  }
  for (const Row& row : table) {
    rows.push_back({{"method", row.method}, {"layout", args.layout}, {"density", density}, {"environment_points", env.size()},
                    {"build_ms", row.build_ms}, {"queries", row.done}, {"within_margin", row.within},
                    {"budget_exhausted", row.exhausted}, {"query_us", StatsJson(row.all)},
                    {"close_us", StatsJson(row.close)}, {"far_us", StatsJson(row.far)},
                    {"ratio_to_" + ref.method, {{"median", row.all.median / ref.all.median},
                                                 {"p99", row.all.p99 / ref.all.p99}, {"max", row.all.max / ref.all.max}}}});
    if (args.json) continue;
    std::cout << std::left << std::setw(12) << row.method << std::right << std::fixed << std::setprecision(2)
              << std::setw(10) << row.build_ms << std::setw(8) << row.done << std::setw(8) << row.within
              << std::setprecision(1) << std::setw(11) << row.all.median << std::setw(10) << row.all.p99 << std::setw(10)
              << row.all.max << std::setw(12) << row.close.p99 << std::setw(11) << row.far.p99 << std::setw(10)
              << Ratio(row.all.median, ref.all.median) << std::setw(9) << Ratio(row.all.p99, ref.all.p99) << std::setw(9)
              << Ratio(row.all.max, ref.all.max) << "\n";
  }
  return rows;
}

// Per merge of the live map: the scenario's closed-loop run with its lidars, once per backend.
// A batch (one merge period of every lidar's returns) is query-ready when the map has taken it,
// the environment cloud is rebuilt and the backend has the new environment: that time per merge,
// and the beams merged per second of merging, on one core.
nlohmann::json RunMerges(const BenchArgs& args, const Scenario& base) {
  if (!base.perception.enabled || base.perception.scanners.empty())
    throw ArgumentError("--modes merge needs a scenario whose perception section mounts lidars (e.g. scenarios/paper_lidar.yaml), not " +
                        args.scenario);
  const std::vector<std::string> names =
      args.cycle_backends.empty() ? std::vector<std::string>{base.distance.backend} : SplitList<std::string>(args.cycle_backends);
  nlohmann::json rows = nlohmann::json::array();
  if (!args.json)
    std::cout << "\nper merge: the live map of " << base.name << " (" << base.perception.scanners.size() << " lidars, a merge every "
              << base.perception.merge_period << " s, cell " << base.perception.resolution << " m), its closed-loop run\n\n"
              << std::left << std::setw(14) << "backend" << std::right << std::setw(9) << "merges" << std::setw(14) << "beams/merge"
              << std::setw(14) << "Mbeams/s" << std::setw(13) << "ready med ms" << std::setw(13) << "ready p99 ms" << std::setw(13)
              << "ready max ms" << std::setw(13) << "map med ms" << std::setw(15) << "backend med ms" << std::setw(10) << "env pts" << "\n";
  for (const std::string& name : names) {
    Scenario s = base;
    s.distance = MethodConfig(base.distance, name);
    RunOptions options;
    options.record = false;
    const RunResult run = RunScenario(s, options);
    const PerceptionStats& p = run.perception;
    std::vector<double> ready_ms, map_ms, backend_ms;
    double merging = 0;
    for (std::size_t i = 0; i < p.merge_seconds.size(); ++i) {
      const double b = i < p.backend_update_seconds.size() ? p.backend_update_seconds[i] : 0.0;
      ready_ms.push_back(1e3 * (p.merge_seconds[i] + b));
      map_ms.push_back(1e3 * p.merge_seconds[i]);
      backend_ms.push_back(1e3 * b);
      merging += p.merge_seconds[i];
    }
    if (ready_ms.empty()) throw LoadError(args.scenario, "the run merged nothing (it ended before its first merge period)");
    const TimeStats ready = Summarize(ready_ms), map = Summarize(map_ms), backend = Summarize(backend_ms);
    const double beams_per_merge = static_cast<double>(p.beams_traced) / static_cast<double>(p.merges);
    const double beams_per_s = merging > 0 ? static_cast<double>(p.beams_traced) / merging : 0.0;
    rows.push_back({{"backend", name}, {"merges", p.merges}, {"beams_traced", p.beams_traced}, {"cells_crossed", p.cells_crossed},
                    {"beams_per_second", beams_per_s}, {"ready_ms", StatsJson(ready)}, {"map_ms", StatsJson(map)},
                    {"backend_ms", StatsJson(backend)}, {"environment_points", run.environment.cloud.size()},
                    {"collided", run.collided}, {"below_d_safe", run.judge.BelowDSafe()}});
    if (!args.json)
      std::cout << std::left << std::setw(14) << name << std::right << std::setw(9) << p.merges << std::fixed << std::setprecision(0)
                << std::setw(14) << beams_per_merge << std::setprecision(2) << std::setw(14) << beams_per_s / 1e6 << std::setprecision(1)
                << std::setw(13) << ready.median << std::setw(13) << ready.p99 << std::setw(13) << ready.max << std::setw(13) << map.median
                << std::setw(15) << backend.median << std::setw(10) << run.environment.cloud.size() << "\n";
  }
  if (!args.json)
    std::cout << "\n(ready: the map merging the batch, the environment cloud rebuilt and the backend holding it; the lidars' "
                 "batch period is the budget)\n";
  return rows;
}

void Run(const BenchArgs& args) {
  if (args.cycles < 1 || args.warmup < 0) throw ArgumentError("--cycles must be ≥ 1 and --warmup ≥ 0");
  if (args.queries < 1) throw ArgumentError("--queries must be ≥ 1");
  if (!(args.budget > 0)) throw ArgumentError("--budget must be > 0 s");
  bool do_query = false, do_cycle = false, do_merge = false, do_monitor = false, do_update = false;
  for (const auto& m : SplitList<std::string>(args.modes)) {
    if (m == "query") do_query = true;
    else if (m == "cycle") do_cycle = true;
    else if (m == "merge") do_merge = true;
    else if (m == "monitor") do_monitor = true;
    else if (m == "update") do_update = true;
    else throw ArgumentError("--modes takes query, cycle, monitor, update and/or merge, got '" + m + "'");
  }
  if (SplitList<std::string>(args.backends).empty()) throw ArgumentError("--backends is empty");
  if (args.layout != "scan" && args.layout != "faces") throw ArgumentError("--layout takes scan or faces, got '" + args.layout + "'");
  RegisterNanoflannBaseline();
  const Scenario scenario = Scenario::Load(args.scenario);
  nlohmann::json merge_results = nlohmann::json::array();
  if (do_merge) merge_results = RunMerges(args, scenario);
  if (!do_query && !do_cycle && !do_monitor && !do_update) {
    if (args.json) std::cout << nlohmann::json{{"scenario", scenario.name}, {"merge_results", merge_results}}.dump(2) << "\n";
    return;
  }
  // The path: the scenario's own closed-loop run (avoidance on), every cycle's joint vector.
  RunOptions options;
  const RunResult reference = RunScenario(scenario, options);
  std::vector<Eigen::VectorXd> path;
  const std::size_t stride = std::max<std::size_t>(1, reference.log.size() / static_cast<std::size_t>(args.cycles));
  for (std::size_t i = 0; i < reference.log.size(); i += stride) path.push_back(reference.log[i].q);
  if (path.empty())
    throw LoadError(args.scenario, "its closed-loop run has no control cycle to bench along" +
                                       (reference.failure.empty() ? std::string() : " (" + reference.failure + ")"));
  const RobotModel model = LoadUrdf(scenario.model);

  nlohmann::json results = nlohmann::json::array();
  nlohmann::json query_results = nlohmann::json::array();
  // The grabber's cloud exactly as the world samples it.
  const PointCloud grabber = [&] {
    const CollisionWorld world(model, scenario.collision, {"environment", reference.environment.cloud, nullptr, nullptr, reference.environment.bound.Total()},
                               CreateBackend(MethodConfig(scenario.distance, "brute")));
    const LinkCloud* c = world.link_cloud(model.FindLink("grabber"));
    if (c == nullptr) throw LoadError(scenario.model, "the per-query table needs a link named 'grabber'");
    return c->surface.cloud;
  }();
  // The environment at density k: the scan with k − 1 jittered copies, or as many points on the
  // scene's axis-aligned faces, each exactly on its plane (the working area's part of them).
  const TriangleMesh faces_W = args.layout == "faces" ? LoadScene(scenario.scene).CombinedMesh() : TriangleMesh();
  const Aabb area_W = reference.environment.mapped_volume_W.empty() ? UnboundedBox() : reference.environment.mapped_volume_W;
  const auto environment = [&](int k) {
    if (k < 1 || k > 1000) throw ArgumentError("--densities: each factor must be in [1, 1000]");
    if (args.layout == "faces")
      return SampleAxisAlignedFaces(faces_W, area_W, reference.environment.cloud.size() * static_cast<std::size_t>(k), 7 + static_cast<uint64_t>(k));
    return Denser(reference.environment.cloud, k, 7);
  };
  if (do_query) {
    for (int k : SplitList<int>(args.densities, "--densities")) {
      for (auto& row : RunQueries(args, scenario.distance, grabber, environment(k), k))
        query_results.push_back(row);
    }
  }
  const std::string cycle_list = args.cycle_backends.empty() ? args.backends : args.cycle_backends;
  if (!args.json && do_cycle)
    std::cout << "\nper cycle: the paper's workload: " << scenario.name << ", " << path.size() << " cycles along its path (every "
              << stride << "th of " << reference.log.size() << "), " << args.warmup << " warm-up cycles, budget "
              << args.budget << " s per cell\n\n"
              << std::left << std::setw(14) << "backend" << std::right << std::setw(10) << "env ×" << std::setw(10)
              << "points" << std::setw(8) << "pairs" << std::setw(9) << "cycles" << std::setw(12) << "median us"
              << std::setw(12) << "p99 us" << std::setw(12) << "max us" << std::setw(12) << "mean us" << std::setw(10)
              << "×median" << std::setw(9) << "×p99" << "\n";
  for (int k : SplitList<int>(do_cycle ? args.densities : std::string(), "--densities")) {
    const PointCloud env = environment(k);
    double ref_median = 0, ref_p99 = 0;
    for (const auto& name : SplitList<std::string>(cycle_list)) {
      const BackendConfig config = MethodConfig(scenario.distance, name);
      CollisionWorld world(model, scenario.collision, {"environment", env, nullptr, reference.environment.octree, reference.environment.bound.Total()}, CreateBackend(config));
      world.SetMappedVolume(reference.environment.mapped_volume_W);  // the cycle as the scenario runs it
      std::vector<double> us;
      const auto started = std::chrono::steady_clock::now();
      for (int w = 0; w < args.warmup && Seconds(started) < 0.25 * args.budget; ++w)
        world.Update(path[static_cast<std::size_t>(w) % path.size()]);
      Progress progress("bench " + name + " x" + std::to_string(k), path.size(), args.json);
      for (const auto& q : path) {
        progress.Update(us.size());
        const auto t0 = std::chrono::steady_clock::now();
        world.Update(q);
        us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() > args.budget) break;
      }
      progress.Finish();
      const TimeStats t = Summarize(us);
      if (ref_median == 0) {
        ref_median = t.median;
        ref_p99 = t.p99;
      }
      results.push_back({{"backend", name}, {"layout", args.layout}, {"density", k}, {"environment_points", env.size()}, {"pairs", world.pairs().size()},
                         {"cycles", us.size()}, {"cycle_us", StatsJson(t)},
                         {"ratio_to_first", {{"median", t.median / ref_median}, {"p99", t.p99 / ref_p99}}}});
      if (!args.json)
        std::cout << std::left << std::setw(14) << name << std::right << std::setw(10) << k << std::setw(10) << env.size()
                  << std::setw(8) << world.pairs().size() << std::setw(9) << us.size() << std::fixed << std::setprecision(1)
                  << std::setw(12) << t.median << std::setw(12) << t.p99 << std::setw(12) << t.max << std::setw(12) << t.mean
                  << std::setw(10) << Ratio(t.median, ref_median) << std::setw(9) << Ratio(t.p99, ref_p99) << "\n";
    }
  }
  // The server's monitor: a second backend on the pairs i with i % every == cycle % every, cycle by
  // cycle along the same path (CollisionWorld::UpdateSubset, as the service calls it).
  nlohmann::json monitor_results = nlohmann::json::array();
  if (!args.json && do_monitor)
    std::cout << "\nper cycle, the monitor's share: every " << args.monitor_every << "th pair a cycle (each pair once in "
              << args.monitor_every << " cycles), " << path.size() << " cycles along the path of " << scenario.name << "\n\n"
              << std::left << std::setw(16) << "backend" << std::right << std::setw(8) << "env ×" << std::setw(10) << "points"
              << std::setw(9) << "cycles" << std::setw(12) << "median us" << std::setw(12) << "p99 us" << std::setw(12)
              << "max us" << std::setw(12) << "mean us" << std::setw(10) << "×median" << std::setw(9) << "×p99" << "\n";
  for (int k : SplitList<int>(do_monitor ? args.densities : std::string(), "--densities")) {
    const PointCloud env = environment(k);
    double ref_median = 0, ref_p99 = 0;
    for (const auto& name : SplitList<std::string>(cycle_list)) {
      CollisionWorld world(model, scenario.collision, {"environment", env, nullptr, reference.environment.octree, reference.environment.bound.Total()},
                           CreateBackend(MethodConfig(scenario.distance, name)));
      world.SetMappedVolume(reference.environment.mapped_volume_W);
      const int every = args.monitor_every;
      std::vector<double> us;
      const auto started = std::chrono::steady_clock::now();
      std::size_t cycle = 0;
      for (int w = 0; w < args.warmup && Seconds(started) < 0.25 * args.budget; ++w, ++cycle)
        world.UpdateSubset(path[cycle % path.size()], static_cast<int>(cycle % static_cast<std::size_t>(every)), every);
      Progress progress("bench monitor " + name + " x" + std::to_string(k), path.size(), args.json);
      for (const auto& q : path) {
        progress.Update(us.size());
        const auto t0 = std::chrono::steady_clock::now();
        world.UpdateSubset(q, static_cast<int>(cycle++ % static_cast<std::size_t>(every)), every);
        us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
        if (Seconds(started) > args.budget) break;
      }
      progress.Finish();
      const TimeStats t = Summarize(us);
      if (ref_median == 0) {
        ref_median = t.median;
        ref_p99 = t.p99;
      }
      monitor_results.push_back({{"backend", name}, {"layout", args.layout}, {"density", k}, {"environment_points", env.size()},
                                 {"every", every}, {"cycles", us.size()}, {"cycle_us", StatsJson(t)}});
      if (!args.json)
        std::cout << std::left << std::setw(16) << name << std::right << std::setw(8) << k << std::setw(10) << env.size()
                  << std::setw(9) << us.size() << std::fixed << std::setprecision(1) << std::setw(12) << t.median << std::setw(12)
                  << t.p99 << std::setw(12) << t.max << std::setw(12) << t.mean << std::setw(10) << Ratio(t.median, ref_median)
                  << std::setw(9) << Ratio(t.p99, ref_p99) << "\n";
    }
  }
  nlohmann::json update_results = nlohmann::json::array();
  if (do_update) {
    UpdateBenchOptions o;
    for (const auto& name : SplitList<std::string>(cycle_list)) o.backends.emplace_back(name, MethodConfig(scenario.distance, name));
    o.batch_points = static_cast<std::size_t>(args.batch_points);
    o.batches = args.batches;
    o.budget = args.budget;
    o.json = args.json;
    update_results = RunEnvironmentUpdates(scenario, model, reference.environment, path.front(), o);
  }
  if (args.json)
    std::cout << nlohmann::json{{"scenario", scenario.name}, {"query_results", query_results}, {"results", results},
                                {"monitor_results", monitor_results}, {"update_results", update_results},
                                {"merge_results", merge_results}}.dump(2)
              << "\n";
  else std::cout << "\n(the paper: 1.0 ms mean, 1.7 ms std per cycle on a 2017 laptop i7; the fcl backend uses the OctoMap, "
                    "whose voxels do not change with the point density)\n";
}

}  // namespace

void AddBenchCommand(CLI::App* app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app->add_subcommand("bench", "Time every method on the same clouds and poses, per query and per control cycle");
  cmd->add_option("--scenario", args->scenario, "Scenario whose path and environment to use")->capture_default_str();
  cmd->add_option("--backends", args->backends,
                  "Comma-separated methods, the first is the reference of the ratios (fcl_points: fcl's point mode; "
                  "nanoflann: a bench-only bounded-search baseline)")
      ->capture_default_str();
  cmd->add_option("--cycle-backends", args->cycle_backends, "Methods for the per-cycle table (default: --backends)");
  cmd->add_option("--modes", args->modes,
                  "query (grabber vs environment), cycle (all pairs), monitor (the server monitor's share of the pairs "
                  "a cycle, --cycle-backends), update (a batch of raw returns through the live map to a query-ready world, "
                  "--cycle-backends) and/or merge (the live map's merges in a scenario with lidars)")
      ->capture_default_str();
  cmd->add_option("--queries", args->queries, "Poses per density in the per-query table")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the per-query poses")->capture_default_str();
  cmd->add_option("--densities", args->densities, "Environment density factors, each in [1, 1000]")->capture_default_str();
  cmd->add_option("--layout", args->layout,
                  "scan: the scenario's scan, k× denser by jittered copies (σ 1 cm); faces: as many points drawn on the "
                  "scene's axis-aligned faces in the working area, each exactly on its plane (a floor and a box)")
      ->capture_default_str();
  cmd->add_option("--cycles", args->cycles, "Cycles along the path")->capture_default_str()->check(Within(1, 10'000'000));
  cmd->add_option("--monitor-every", args->monitor_every, "--modes monitor: cycles per monitor period (the server's monitor.every)")
      ->capture_default_str()->check(Within(1, 1'000'000));
  cmd->add_option("--batch-points", args->batch_points, "--modes update: raw returns a batch")
      ->capture_default_str()->check(Within(1, 10'000'000));
  cmd->add_option("--batches", args->batches, "--modes update: timed batches per backend")->capture_default_str()->check(Within(1, 100'000));
  cmd->add_option("--warmup", args->warmup, "Untimed cycles first")->capture_default_str()->check(Within(0, 1'000'000));
  cmd->add_option("--budget", args->budget, "Seconds at most per method, density and table (slow methods stop early)")
      ->capture_default_str()->check(Within(0.001, 3600));
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
