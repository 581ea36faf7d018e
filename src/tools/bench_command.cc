// craneguard bench: the paper's workload for every backend: all pairs of one control cycle,
// cycle by cycle along the paper's path, with warm-up and percentiles, for the scanned
// environment and for environments 10× and 100× denser.

#include <chrono>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>

#include "commands.h"
#include "json_util.h"
#include "progress.h"
#include "object_loading.h"
#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/scenario.h"

namespace craneguard::tools {
namespace {

struct BenchArgs {
  std::string scenario = "scenarios/paper.yaml";
  std::string backends = "eobb,eobb_refined,brute,fcl";
  std::string densities = "1,10,100";
  int cycles = 400;
  int warmup = 20;
  double budget = 10.0;
  bool json = false;
};

template <typename T>
std::vector<T> SplitList(const std::string& s) {
  std::vector<T> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    if (item.empty()) continue;
    std::istringstream in(item);
    T v;
    if (!(in >> v)) throw ArgumentError("cannot read '" + item + "' in the list '" + s + "'");
    out.push_back(v);
  }
  return out;
}

// The cloud with k − 1 jittered copies of every point (σ 1 cm): k× the density, same surfaces.
PointCloud Denser(const PointCloud& cloud, int k, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> g(0.0f, 0.01f);
  PointCloud out;
  out.points.resize(3, cloud.points.cols() * k);
  for (int c = 0; c < k; ++c)
    for (Eigen::Index i = 0; i < cloud.points.cols(); ++i)
      out.points.col(c * cloud.points.cols() + i) =
          cloud.points.col(i) + (c == 0 ? Eigen::Vector3f::Zero() : Eigen::Vector3f(g(rng), g(rng), g(rng)));
  return out;
}

void Run(const BenchArgs& args) {
  if (args.cycles < 1 || args.warmup < 0) throw ArgumentError("--cycles must be ≥ 1 and --warmup ≥ 0");
  const Scenario scenario = Scenario::Load(args.scenario);
  // The path: the scenario's own closed-loop run (avoidance on), every cycle's joint vector.
  RunOptions options;
  const RunResult reference = RunScenario(scenario, options);
  std::vector<Eigen::VectorXd> path;
  const std::size_t stride = std::max<std::size_t>(1, reference.log.size() / static_cast<std::size_t>(args.cycles));
  for (std::size_t i = 0; i < reference.log.size(); i += stride) path.push_back(reference.log[i].q);
  const RobotModel model = LoadUrdf(scenario.model);

  nlohmann::json results = nlohmann::json::array();
  if (!args.json)
    std::cout << "the paper's workload: " << scenario.name << ", " << path.size() << " cycles along its path (every "
              << stride << "th of " << reference.log.size() << "), " << args.warmup << " warm-up cycles, budget "
              << args.budget << " s per cell\n\n"
              << std::left << std::setw(14) << "backend" << std::right << std::setw(10) << "env ×" << std::setw(10)
              << "points" << std::setw(8) << "pairs" << std::setw(9) << "cycles" << std::setw(12) << "median us"
              << std::setw(12) << "p99 us" << std::setw(12) << "max us" << std::setw(12) << "mean us" << "\n";
  for (int k : SplitList<int>(args.densities)) {
    if (k < 1) throw ArgumentError("--densities must be ≥ 1");
    const PointCloud env = Denser(reference.environment.cloud, k, 7);
    for (const auto& name : SplitList<std::string>(args.backends)) {
      BackendConfig config = scenario.distance;
      if (config.backend != name) config.options.clear();
      config.backend = name;
      CollisionWorld world(model, scenario.collision, {"environment", env, nullptr, reference.environment.octree}, CreateBackend(config));
      std::vector<double> us;
      const auto started = std::chrono::steady_clock::now();
      for (int w = 0; w < args.warmup; ++w) world.Update(path[static_cast<std::size_t>(w) % path.size()]);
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
      results.push_back({{"backend", name}, {"density", k}, {"environment_points", env.size()}, {"pairs", world.pairs().size()},
                         {"cycles", us.size()}, {"cycle_us", {{"median", t.median}, {"p99", t.p99}, {"max", t.max}, {"mean", t.mean}}}});
      if (!args.json)
        std::cout << std::left << std::setw(14) << name << std::right << std::setw(10) << k << std::setw(10) << env.size()
                  << std::setw(8) << world.pairs().size() << std::setw(9) << us.size() << std::fixed << std::setprecision(1)
                  << std::setw(12) << t.median << std::setw(12) << t.p99 << std::setw(12) << t.max << std::setw(12) << t.mean << "\n";
    }
  }
  if (args.json) std::cout << nlohmann::json{{"scenario", scenario.name}, {"results", results}}.dump(2) << "\n";
  else std::cout << "\n(the paper: 1.0 ms mean, 1.7 ms std per cycle on a 2017 laptop i7; the fcl backend uses the OctoMap, "
                    "whose voxels do not change with the point density)\n";
}

}  // namespace

void AddBenchCommand(CLI::App* app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = app->add_subcommand("bench", "Time every backend on the paper's workload, per control cycle");
  cmd->add_option("--scenario", args->scenario, "Scenario whose path and environment to use")->capture_default_str();
  cmd->add_option("--backends", args->backends, "Comma-separated backends")->capture_default_str();
  cmd->add_option("--densities", args->densities, "Environment density factors")->capture_default_str();
  cmd->add_option("--cycles", args->cycles, "Cycles along the path")->capture_default_str();
  cmd->add_option("--warmup", args->warmup, "Untimed cycles first")->capture_default_str();
  cmd->add_option("--budget", args->budget, "Seconds at most per backend and density")->capture_default_str();
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
