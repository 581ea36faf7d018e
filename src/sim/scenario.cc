#include "craneguard/sim/scenario.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>

#include "craneguard/client/remote_world.h"

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard {

Scenario Scenario::Load(const std::string& path) {
  const auto root = internal::YamlReader::LoadFile(path);
  root.CheckKeys({"scenario", "distance", "collision", "controller", "actuators"});
  const auto r = root.Child("scenario");
  r.CheckKeys({"name", "model", "scene", "environment", "start", "goals", "control_period"});
  Scenario s;
  s.file = path;
  s.name = r.String("name", std::filesystem::path(path).stem().string());
  s.model = r.ResolvePath(r.String("model"));
  if (!std::filesystem::exists(s.model)) throw LoadError(r.Where("model"), "no such file " + s.model);
  s.scene = r.ResolvePath(r.String("scene"));
  if (!std::filesystem::exists(s.scene)) throw LoadError(r.Where("scene"), "no such file " + s.scene);
  if (r.Has("environment")) {
    const auto e = r.Child("environment");
    e.CheckKeys({"file", "cloud", "conservative_unknown", "range_noise"});
    if (e.Has("file")) s.environment = e.ResolvePath(e.String("file"));
    const std::string cloud = e.String("cloud", "scan");
    if (cloud != "scan" && cloud != "voxels") throw LoadError(e.Where("cloud"), "must be scan or voxels, got '" + cloud + "'");
    s.cloud_source = cloud == "voxels" ? EnvironmentCloudSource::kOccupiedVoxels : EnvironmentCloudSource::kFilteredScan;
    s.conservative_unknown = e.Bool("conservative_unknown", false);
    if (e.Has("range_noise")) {
      s.range_noise_sigma = e.Double("range_noise");
      if (!(s.range_noise_sigma >= 0) || !std::isfinite(s.range_noise_sigma))
        throw LoadError(e.Where("range_noise"), "must be a finite number ≥ 0 m");
    }
  }
  const auto start = r.Child("start");
  start.CheckKeys({"tcp", "seed"});
  s.start_tcp = start.Vector3("tcp");
  if (start.Has("seed")) s.start_seed = start.Doubles("seed");
  const auto goals = r.Child("goals");
  if (!goals.IsSequence() || goals.size() == 0) throw LoadError(goals.Where(), "expected a non-empty list of goals");
  for (std::size_t i = 0; i < goals.size(); ++i) {
    const auto g = goals[i];
    g.CheckKeys({"tcp", "time_limit"});
    ScenarioGoal goal;
    goal.p_WG = g.Vector3("tcp");
    goal.time_limit = g.Double("time_limit", goal.time_limit);
    if (!(goal.time_limit > 0)) throw LoadError(g.Where("time_limit"), "must be > 0 s");
    s.goals.push_back(goal);
  }
  s.control_period = r.Double("control_period", s.control_period);
  if (!(s.control_period > 0 && s.control_period <= 0.1)) throw LoadError(r.Where("control_period"), "must be in (0, 0.1] s");
  if (root.Has("distance")) s.distance = LoadBackendConfig(path);
  s.collision = LoadCollisionRules(path);
  s.controller = LoadApfParams(path);
  s.controller.control_period = s.control_period;
  s.actuators = LoadActuatorParams(path);
  return s;
}

namespace {

double Micros(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

}  // namespace

EnvironmentOptions ScenarioEnvironmentOptions(const Scenario& scenario, const Scene& scene) {
  EnvironmentOptions options;
  options.processing = scene.processing;
  options.processing.conservative_unknown = scenario.conservative_unknown;
  options.cloud_source = scenario.cloud_source;
  options.range_noise.sigma_m = scenario.range_noise_sigma;
  return options;
}

EnvironmentModel BuildScenarioEnvironment(const Scenario& scenario, const Scene& scene) {
  const EnvironmentOptions options = ScenarioEnvironmentOptions(scenario, scene);
  return scenario.environment.empty() ? BuildEnvironment(SimulateScan(scene.CombinedMesh(), scene.scanner), options, nullptr)
                                      : LoadEnvironment(scenario.environment, options);
}

Eigen::VectorXd ScenarioStartConfiguration(const Scenario& scenario, const RobotModel& model) {
  // The TCP at its start point with the grabber hanging still.
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model.num_positions());
  for (const Joint& j : model.joints())
    if (j.actuated_index >= 0 && j.actuated_index < static_cast<int>(scenario.start_seed.size()))
      q0[j.q_index] = scenario.start_seed[static_cast<std::size_t>(j.actuated_index)];
  if (SolveTcpPosition(model, scenario.start_tcp, &q0) > 0.01)
    throw LoadError(scenario.file + ": scenario.start.tcp", "the crane cannot reach the start point");
  SetPlumbPassiveAngles(model, &q0);
  return q0;
}

RunResult RunScenario(const Scenario& scenario, const RunOptions& options) {
  RunResult run;
  const RobotModel model = LoadUrdf(scenario.model);
  const Scene scene = options.scene ? *options.scene : LoadScene(scenario.scene);

  // The distances: an in-process world, or a collision server serving the same scenario.
  std::unique_ptr<CollisionWorld> world;
  std::unique_ptr<ServerClient> client;
  std::unique_ptr<RemoteWorld> remote;
  if (options.server.empty()) {
    run.environment = BuildScenarioEnvironment(scenario, scene);
    BackendConfig distance = scenario.distance;
    if (!options.backend.empty() && options.backend != distance.backend) {
      distance.backend = options.backend;
      distance.options.clear();  // the scenario's options belong to its own backend
    }
    world = std::make_unique<CollisionWorld>(model, scenario.collision,
                                             ObjectGeometry{"environment", run.environment.cloud, nullptr, run.environment.octree, run.environment.bound.Total()},
                                             CreateBackend(distance));
    run.backend = world->backend().name();
  } else {
    ClientOptions client_options = ParseServerAddress(options.server);
    client_options.timeout = options.server_timeout;
    client = std::make_unique<ServerClient>(client_options);
    remote = std::make_unique<RemoteWorld>(model, client.get());
    run.backend = remote->backend_name();
  }
  const std::vector<WatchedPair>& pairs = world ? world->pairs() : remote->pairs();
  const std::vector<PairResult>& results = world ? world->results() : remote->results();
  const KinematicsData& kinematics = world ? world->kinematics() : remote->kinematics();
  for (const auto& p : pairs) run.pair_names.push_back(p.name);
  run.pairs = pairs;

  // The judge: FCL between the true link meshes and the true scene surfaces.
  BackendConfig judge_config;
  judge_config.backend = "fcl";
  judge_config.margin = 1e3;
  auto judge = CreateBackend(judge_config);
  const ObjectId scene_object = judge->AddObject({"scene", {}, std::make_shared<TriangleMesh>(scene.CombinedMesh()), nullptr});
  std::vector<std::pair<int, PairId>> judged;  // link, judge pair
  for (int l = 0; l < model.num_links(); ++l) {
    if (l == model.root_link() || model.link(l).collision_mesh.empty()) continue;  // the base stands on the floor
    const ObjectId o = judge->AddObject({model.link(l).name, {}, std::make_shared<TriangleMesh>(model.link(l).collision_mesh), nullptr});
    judged.emplace_back(l, judge->AddPair(o, scene_object));
  }

  const Eigen::VectorXd q0 = ScenarioStartConfiguration(scenario, model);
  CraneSim sim(model, q0, scenario.actuators);
  ApfController controller(model, scenario.controller);

  Eigen::VectorXd u = Eigen::VectorXd::Zero(model.num_actuated());
  run.judge_min_clearance = std::numeric_limits<double>::infinity();
  KinematicsData judge_kin(model);
  Eigen::Vector3d last_tcp = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const auto wall_start = std::chrono::steady_clock::now();
  for (std::size_t g = 0; g < scenario.goals.size(); ++g) {
    const ScenarioGoal& goal = scenario.goals[g];
    GoalOutcome outcome;
    const double goal_start = sim.time();
    std::vector<Eigen::Vector3d> each_second;  // TCP once a second, to tell a stall from slow progress
    while (sim.time() - goal_start < goal.time_limit) {
      const Eigen::VectorXd& q = sim.q();
      if (options.realtime) std::this_thread::sleep_until(wall_start + std::chrono::duration<double>(run.cycles * scenario.control_period));
      const auto t0 = std::chrono::steady_clock::now();
      const uint32_t flags = world ? (world->Update(q) == WorldStatus::kOk ? 0u : uint32_t{protocol::kBackendError}) : remote->Update(q);
      const auto t1 = std::chrono::steady_clock::now();
      ApfStepInfo info;
      if (flags != 0) {
        // Untrusted distances: ramp the command down, never jump it to zero.
        controller.StopStep(u);
        ++run.stop_cycles;
        run.stop_flags |= flags;
      } else {
        controller.Step(kinematics, pairs, results, q, goal.p_WG, options.avoidance, u, &info);
      }
      const auto t2 = std::chrono::steady_clock::now();
      run.query_us.push_back(Micros(t0, t1));
      run.controller_us.push_back(Micros(t1, t2));

      // The judge looks at the crane as it is now.
      ComputeForwardKinematics(model, q, &judge_kin);
      double clearance = std::numeric_limits<double>::infinity();
      for (const auto& [link, pair] : judged) {
        PairResult jr;
        judge->ComputeDistance(pair, judge_kin.X_WL[static_cast<std::size_t>(link)], Eigen::Isometry3d::Identity(), 1e3, &jr);
        clearance = std::min(clearance, jr.distance);
      }
      run.judge_min_clearance = std::min(run.judge_min_clearance, clearance);
      if (clearance <= 0) run.collided = true;

      const Eigen::Vector3d p_WG = TcpPosition(model, judge_kin);
      if (run.cycles % static_cast<int>(std::lround(1.0 / scenario.control_period)) == 0) each_second.push_back(p_WG);
      if (last_tcp.allFinite()) run.path_length += (p_WG - last_tcp).norm();
      last_tcp = p_WG;
      if (options.record) {
        CycleLog c;
        c.t = sim.time();
        c.q = q;
        c.q_dot = sim.q_dot();
        c.p_WG = p_WG;
        c.goal = static_cast<int>(g);
        c.judge_clearance = clearance;
        c.backend_min = MinDistanceWithinMargin(results);
        c.query_us = run.query_us.back();
        c.controller_us = run.controller_us.back();
        c.controller = info;
        for (const auto& r : results) c.pair_distance.push_back(r.within_margin() ? r.distance : std::numeric_limits<double>::infinity());
        for (const auto& r : results) {
          const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
          c.pair_p_WCa.push_back(r.within_margin() ? r.p_WCa : nan);
          c.pair_p_WCb.push_back(r.within_margin() ? r.p_WCb : nan);
        }
        run.log.push_back(std::move(c));
      }
      ++run.cycles;
      if ((p_WG - goal.p_WG).norm() < scenario.controller.goal_tolerance) {
        outcome.reached = true;
        break;
      }
      sim.Advance(u, scenario.control_period);
    }
    outcome.time_s = sim.time() - goal_start;
    run.goals.push_back(outcome);
    if (!outcome.reached) {
      run.stalled = each_second.size() > 3 && (each_second.back() - each_second[each_second.size() - 4]).norm() < 0.05;
      run.failure = "goal " + std::to_string(g) + " not reached in " + std::to_string(goal.time_limit) + " s (" +
                    (run.stalled ? "stalled: a local minimum" : "still moving: too slow") + ")";
      break;
    }
  }
  return run;
}

}  // namespace craneguard
