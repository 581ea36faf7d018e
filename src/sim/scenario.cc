#include "craneguard/sim/scenario.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <thread>

#include "common/input_file.h"
#include "craneguard/client/remote_world.h"

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/scanner_views.h"

namespace craneguard {

Scenario Scenario::Load(const std::string& path) {
  const auto root = internal::YamlReader::LoadFile(path);
  root.CheckKeys({"scenario", "distance", "collision", "controller", "actuators", "actuator_uncertainty", "plant", "guidance", "perception", "people"});
  const auto r = root.Child("scenario");
  r.CheckKeys({"name", "model", "scene", "environment", "start", "goals", "control_period"});
  Scenario s;
  s.file = path;
  s.name = r.String("name", std::filesystem::path(path).stem().string());
  s.model = r.ResolvePath(r.String("model"));
  if (!internal::PathExists(s.model)) throw LoadError(r.Where("model"), "no such file " + s.model);
  s.scene = r.ResolvePath(r.String("scene"));
  if (!internal::PathExists(s.scene)) throw LoadError(r.Where("scene"), "no such file " + s.scene);
  if (r.Has("environment")) {
    const auto e = r.Child("environment");
    e.CheckKeys({"file", "base_pose", "cloud", "conservative_unknown", "unknown_space", "range_noise"});
    if (e.Has("file")) s.environment = e.ResolvePath(e.String("file"));
    if (e.Has("base_pose")) {
      if (!e.Has("file")) throw LoadError(e.Where("base_pose"), "places the environment file in the crane's frame, and there is none (file:)");
      const auto b = e.Child("base_pose");
      b.CheckKeys({"xyz", "rpy"});
      const Eigen::Vector3d xyz = b.Vector3("xyz", Eigen::Vector3d::Zero()), rpy = b.Vector3("rpy", Eigen::Vector3d::Zero());
      if (!(xyz.cwiseAbs().maxCoeff() <= kMaxBasePoseCoordinate))
        throw LoadError(b.Where("xyz"), "must be within ±1e8 m (the coordinates a cloud file holds; UTM northings reach 10^7 m)");
      if (!(rpy.cwiseAbs().maxCoeff() <= 2 * M_PI)) throw LoadError(b.Where("rpy"), "must be within ±2π rad");
      s.X_FW = internal::PoseFromXyzRpy(xyz, rpy);
    }
    const std::string cloud = e.String("cloud", "scan");
    if (cloud != "scan" && cloud != "voxels") throw LoadError(e.Where("cloud"), "must be scan or voxels, got '" + cloud + "'");
    s.cloud_source = cloud == "voxels" ? EnvironmentCloudSource::kOccupiedVoxels : EnvironmentCloudSource::kFilteredScan;
    if (e.Bool("conservative_unknown", false)) {
      s.unknown_space = UnknownSpace::kAll;
      s.unknown_space_set = true;
    }
    if (e.Has("unknown_space")) {
      s.unknown_space = ParseUnknownSpace(e.String("unknown_space"), e.Where("unknown_space"));
      s.unknown_space_set = true;
    }
    if (e.Has("range_noise")) {
      s.range_noise_sigma = e.Double("range_noise", 0, 0, 1, "m");
    }
  }
  const auto start = r.Child("start");
  start.CheckKeys({"tcp", "seed"});
  s.start_tcp = start.Vector3("tcp");
  if (start.Has("seed")) s.start_seed = start.Doubles("seed");
  const auto goals = r.Child("goals");
  if (!goals.IsSequence() || goals.size() == 0) throw LoadError(goals.Where(), "expected a non-empty list of goals");
  if (goals.size() > kMaxScenarioGoals) throw LoadError(goals.Where(), "at most " + std::to_string(kMaxScenarioGoals) + " goals");
  for (std::size_t i = 0; i < goals.size(); ++i) {
    const auto g = goals[i];
    g.CheckKeys({"tcp", "time_limit"});
    ScenarioGoal goal;
    goal.p_WG = g.Vector3("tcp");
    goal.time_limit = g.Double("time_limit", goal.time_limit, 1e-3, kMaxGoalTimeLimit, "s");
    s.goals.push_back(goal);
  }
  s.control_period = r.Double("control_period", s.control_period, 1e-3, 0.1, "s");
  if (root.Has("distance")) s.distance = LoadBackendConfig(path);
  s.collision = LoadCollisionRules(path);
  s.controller = LoadApfParams(path);
  s.controller.control_period = s.control_period;
  s.actuators = LoadActuatorParams(path);
  s.actuator_uncertainty = LoadActuatorUncertainty(path, s.actuators);
  s.has_plant = root.Has("plant");
  s.plant = s.has_plant ? LoadActuatorParams(path, "plant", s.actuators) : s.actuators;
  // The valve driver is set up for the model's deadband; the plant's valves have their own.
  if (s.has_plant) s.plant.driver_deadband = s.actuators.deadband;
  s.guidance = LoadGuidanceParams(path);
  s.perception = LoadPerceptionParams(path);
  s.people = LoadPeopleParams(path);
  if (s.perception.enabled && !s.environment.empty())
    throw LoadError(r.Where("environment.file"), "a scenario with a perception section builds its map from its scanners, not from a file");
  return s;
}

namespace {

// An in-process world's status as the server's safety flags: every flag means "stop" (the ramp).
uint32_t WorldFlags(WorldStatus status) {
  if (status == WorldStatus::kOk) return 0u;
  return status == WorldStatus::kBudgetExhausted ? uint32_t{protocol::kBudgetExhausted} : uint32_t{protocol::kBackendError};
}

double Micros(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

std::string Xyz(const Eigen::Vector3d& v) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2) << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return o.str();
}

// What an environment pair's nearest point is, in the user's terms: the mapped volume's wall,
// unknown space (unobserved, or a shadow cell of one scan), or a scanned obstacle. Unknown points
// follow the scanned (or observed occupied) ones in the environment cloud, `shadow_cells` of them,
// in a built environment and in the live map's alike.
struct NearestThing {
  const char* what;
  bool unknown;
};
NearestThing WhatIsNearest(const Scenario& scenario, const EnvironmentModel& environment, const PairResult& r) {
  if (r.clearance_terms & kTermMappedBoundary) return {"the mapped volume's boundary", false};
  const std::size_t seen = environment.cloud.size() - std::min(environment.cloud.size(), environment.unknown.shadow_cells);
  if (r.index_b >= 0 && static_cast<std::size_t>(r.index_b) >= seen)
    return {scenario.perception.enabled ? "space no scanner has observed" : "unknown space (a shadow cell)", true};
  return {"a scanned obstacle", false};
}

// The goal cannot be reached when the crane cannot put its TCP there, or when the crane there
// (grabber hanging plumb) would be closer than d_safe to what it knows of its surroundings
// (obstacles, unknown space and the mapped volume's boundary alike). Why, or "" when it can.
std::string WhyGoalUnreachable(const Scenario& scenario, const RobotModel& model, const Eigen::VectorXd& q_now,
                               const Eigen::Vector3d& goal, const EnvironmentModel& environment, CollisionWorld* world,
                               bool* only_unobserved = nullptr) {
  if (only_unobserved) *only_unobserved = false;
  Eigen::VectorXd q = q_now;
  const double miss = SolveTcpPosition(model, goal, &q);
  std::ostringstream why;
  why << std::setprecision(3);
  if (miss > 0.02) {
    why << "out of reach: the TCP comes no nearer than " << miss << " m";
    return why.str();
  }
  SetPlumbPassiveAngles(model, &q);
  if (world->Update(q) != WorldStatus::kOk) return "";
  for (std::size_t i = 0; i < world->pairs().size(); ++i) {
    const PairResult& r = world->results()[i];
    if (world->pairs()[i].link_b >= 0 || !r.within_margin() || !(FilterClearance(r) < scenario.controller.d_safe)) continue;
    const NearestThing near = WhatIsNearest(scenario, environment, r);
    if (only_unobserved) *only_unobserved = near.unknown;
    why << "there, link '" << model.link(world->pairs()[i].link_a).name << "' would be " << FilterClearance(r) << " m (certified) from "
        << near.what << " at " << Xyz(r.p_WCb) << ", less than d_safe " << scenario.controller.d_safe << " m";
    return why.str();
  }
  return "";
}

// Space no scanner has observed within `within` (certified) of a watched link with the crane at
// q: the nearest such point of each link, what the crane must see before it goes there. Points
// closer than a cell to one already listed are left out.
void AddUnobservedNear(const EnvironmentModel& environment, CollisionWorld* world, const Eigen::VectorXd& q, double within,
                       double cell, std::vector<Eigen::Vector3d>* out) {
  if (world->Update(q) != WorldStatus::kOk) return;
  const std::size_t seen = environment.cloud.size() - std::min(environment.cloud.size(), environment.unknown.shadow_cells);
  for (std::size_t i = 0; i < world->pairs().size(); ++i) {
    const PairResult& r = world->results()[i];
    if (world->pairs()[i].link_b >= 0 || !r.within_margin() || !(FilterClearance(r) < within)) continue;
    if (r.index_b < 0 || static_cast<std::size_t>(r.index_b) < seen || (r.clearance_terms & kTermMappedBoundary)) continue;
    const bool listed = std::any_of(out->begin(), out->end(), [&](const Eigen::Vector3d& p) { return (p - r.p_WCb).norm() < cell; });
    if (!listed) out->push_back(r.p_WCb);
  }
}

// What blocks the way to a goal that the crane has not observed: near the crane at the goal
// (within d_safe), where the straight way first fails and where the crane stands (within the
// guidance's clearance: what holds it).
std::vector<Eigen::Vector3d> LookTargets(const Scenario& scenario, const RobotModel& model, const Eigen::VectorXd& q_now,
                                         const Eigen::Vector3d& goal, const Eigen::Vector3d* blocked_at,
                                         const EnvironmentModel& environment, CollisionWorld* world) {
  std::vector<Eigen::Vector3d> targets;
  const double cell = scenario.perception.resolution;
  const double hold = std::max(scenario.guidance.clearance, scenario.controller.d_safe);
  Eigen::VectorXd q = q_now;
  if (SolveTcpPosition(model, goal, &q) <= 0.02) {
    SetPlumbPassiveAngles(model, &q);
    AddUnobservedNear(environment, world, q, scenario.controller.d_safe, cell, &targets);
  }
  if (blocked_at) {
    q = q_now;
    if (SolveTcpPosition(model, *blocked_at, &q) <= 0.02) {
      SetPlumbPassiveAngles(model, &q);
      AddUnobservedNear(environment, world, q, hold, cell, &targets);
    }
  }
  AddUnobservedNear(environment, world, q_now, hold, cell, &targets);
  return targets;
}

// A watched link that starts outside the mapped volume has nothing known around it: refuse the
// run, naming the area to enlarge, rather than start against the wall.
void CheckStartInsideMappedVolume(const Scenario& scenario, const Scene& scene, const Eigen::VectorXd& q0, CollisionWorld* world) {
  if (world->Update(q0) == WorldStatus::kBadJointVector) return;  // the run reports it itself
  for (std::size_t i = 0; i < world->pairs().size(); ++i) {
    const PairResult& r = world->results()[i];
    if (!(r.clearance_terms & kTermMappedBoundary)) continue;
    const int link = world->pairs()[i].link_a;
    // The wall's bound is signed distance − covering radius, also for a pair out of budget.
    const double outside = -(r.clearance_lower_bound_m + world->link_cloud(link)->surface.covering_radius_m);
    if (!(outside > 0)) continue;
    const Aabb& a = world->mapped_volume();
    std::ostringstream s;
    s << "link '" << world->model().link(link).name << "' starts " << outside << " m outside the mapped volume, the working area " << Xyz(a.min) << " .. " << Xyz(a.max)
      << " m (scene '" << scene.name << "', processing.working_area): nothing is known there. Enlarge the working area "
      << "to cover every watched link's reach";
    throw LoadError(scenario.scene, s.str());
  }
}

// The start is checked as goals are: a crane that starts within d_safe (certified) of anything
// it knows — an obstacle, unobserved space, the mapped volume's wall or its own links — is
// refused, naming the link, what it is near and where, before anything moves. The filter's
// promise (never below d_safe) cannot be kept from such a start.
void CheckStartClear(const Scenario& scenario, const Eigen::VectorXd& q0, const EnvironmentModel& environment, CollisionWorld* world) {
  if (world->Update(q0) == WorldStatus::kBadJointVector) return;  // the run reports it itself
  const double d_safe = scenario.controller.d_safe;
  for (std::size_t i = 0; i < world->pairs().size(); ++i) {
    const PairResult& r = world->results()[i];
    if (!r.within_margin() || !(FilterClearance(r) < d_safe)) continue;
    const WatchedPair& p = world->pairs()[i];
    const RobotModel& model = world->model();
    std::ostringstream s;
    s << std::setprecision(3) << "link '" << model.link(p.link_a).name << "' starts " << FilterClearance(r) << " m (certified) from ";
    if (p.link_b >= 0) s << "link '" << model.link(p.link_b).name << "'";
    else s << WhatIsNearest(scenario, environment, r).what;
    s << " at " << Xyz(r.p_WCb) << ", less than controller.d_safe " << d_safe
      << " m: the safety filter cannot keep d_safe from there (start the crane in clear space: scenario.start)";
    throw LoadError(scenario.name + ": scenario.start", s.str());
  }
}

// What guidance judges a TCP position by: the crane's clearance there from what it knows (every
// link against the environment, its unknown space and the mapped volume's wall; the load hanging
// plumb), the configuration reached from the seed q by inverse kinematics. -inf: out of reach.
// With guidance.self_clearance > 0 the links' distances to each other count too, shifted onto
// the environment's scale: a position passes when every link keeps `clearance` from the
// environment and `self_clearance` from the other links.
double KnownClearance(const RobotModel& model, const GuidanceParams& guidance, CollisionWorld* world, const Eigen::Vector3d& p_WG,
                      Eigen::VectorXd* q) {
  if (SolveTcpPosition(model, p_WG, q) > 0.02) return -std::numeric_limits<double>::infinity();
  SetPlumbPassiveAngles(model, q);
  if (world->Update(*q) != WorldStatus::kOk) return -std::numeric_limits<double>::infinity();
  double clearance = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < world->pairs().size(); ++i) {
    const PairResult& r = world->results()[i];
    if (!r.within_margin()) continue;
    if (world->pairs()[i].link_b < 0) clearance = std::min(clearance, FilterClearance(r));
    else if (guidance.self_clearance > 0) clearance = std::min(clearance, FilterClearance(r) - guidance.self_clearance + guidance.clearance);
  }
  return clearance;
}

}  // namespace

EnvironmentOptions ScenarioEnvironmentOptions(const Scenario& scenario, const Scene& scene) {
  EnvironmentOptions options;
  options.processing = scene.processing;
  if (scenario.unknown_space_set) options.processing.unknown_space = scenario.unknown_space;
  options.cloud_source = scenario.cloud_source;
  options.range_noise.sigma_m = scenario.range_noise_sigma;
  options.X_FW = scenario.X_FW;
  return options;
}

EnvironmentModel BuildScenarioEnvironment(const Scenario& scenario, const Scene& scene) {
  const EnvironmentOptions options = ScenarioEnvironmentOptions(scenario, scene);
  return scenario.environment.empty() ? BuildEnvironment(SimulateScan(scene.CombinedMesh(), scene.scanner), options, nullptr)
                                      : LoadEnvironment(scenario.environment, options);
}

namespace {

// One merge's scans, as the scanners gave them, to a collision server that keeps the live map.
void StreamBatch(ServerClient& scanner, const LivePerception& perception, double sample_age, const PerceptionParams& params) {
  for (const Scan& batch : perception.raw_batches()) {
    if (batch.points.empty() && batch.no_return_dir_W.empty()) continue;
    const protocol::AckState state = scanner.SendScan(batch, sample_age, params.no_return_as_free ? params.map_max_range : 0.0);
    if (state != protocol::AckState::kQueued)
      throw LoadError(scanner.options().address + ":" + std::to_string(scanner.options().port),
                      std::string("the collision server did not take the scan batch (") +
                          (state == protocol::AckState::kRejected ? "rejected" : state == protocol::AckState::kBusy ? "busy" : "no answer") + ")");
  }
}

}  // namespace

SeparationTerms ScenarioSeparation(const Scenario& scenario) {
  double slowest_revolution = 0;
  for (const MountedLidar& m : scenario.perception.scanners) slowest_revolution = std::max(slowest_revolution, 1.0 / m.lidar.rotation_rate_hz);
  return ResolveSeparation(scenario.people, scenario.perception.merge_period, slowest_revolution, scenario.control_period,
                           scenario.controller.stop_ramp_time, scenario.actuator_uncertainty.MaxCommandDelay(scenario.actuators),
                           scenario.actuator_uncertainty.MaxTimeConstant(scenario.actuators),
                           scenario.controller.p_dot_max);
}

Eigen::VectorXd ScenarioStartConfiguration(const Scenario& scenario, const RobotModel& model) {
  // The TCP at its start point with the grabber hanging still.
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(model.num_positions());
  // One value per actuated joint: a shorter seed left the others at 0 and a longer one was cut,
  // a posture other than the one the file asks for.
  if (!scenario.start_seed.empty() && scenario.start_seed.size() != static_cast<std::size_t>(model.num_actuated()))
    throw LoadError(scenario.file + ": scenario.start.seed", "has " + std::to_string(scenario.start_seed.size()) +
                                                                 " values; the crane has " + std::to_string(model.num_actuated()) +
                                                                 " actuated joints, one value each");
  for (const Joint& j : model.joints())
    if (j.actuated_index >= 0 && j.actuated_index < static_cast<int>(scenario.start_seed.size()))
      q0[j.q_index] = scenario.start_seed[static_cast<std::size_t>(j.actuated_index)];
  if (SolveTcpPosition(model, scenario.start_tcp, &q0) > 0.01)
    throw LoadError(scenario.file + ": scenario.start.tcp", "the crane cannot reach the start point");
  SetPlumbPassiveAngles(model, &q0);
  return q0;
}

// What the scanners see when they first look is taken as the site's structure (only what arrives
// later where a scan saw nothing is kept at the people separation), so the crane starts with
// nobody in its working area. A simulation knows where everybody is: it refuses a scene that
// breaks this.
void CheckNobodyInTheWorkingAreaAtTheStart(const Scene& scene) {
  for (const MovingBody& b : scene.moving) {
    if (b.kind != MovingKind::kPerson || !b.PresentAt(0.0)) continue;
    const Aabb box = Aabb::Of((b.X_WB(0.0) * b.mesh_B.vertices).cast<float>());
    if (!box.Intersection(scene.processing.working_area).empty())
      throw LoadError(scene.file + ": moving." + b.name,
                      "a person stands in the working area at the start; the crane takes what its first scans see as the site's "
                      "structure, so start them outside it or have them appear later");
  }
}

RunResult RunScenario(const Scenario& scenario, const RunOptions& options) {
  RunResult run;
  const RobotModel model = LoadUrdf(scenario.model);
  const Scene scene = options.scene ? *options.scene : LoadScene(scenario.scene);
  CheckNobodyInTheWorkingAreaAtTheStart(scene);
  // Moving bodies are seen only by scanners that keep looking: one scan before the start would
  // leave a person where they stood, and every place they walk to free.
  if (!scene.moving.empty() && (!scenario.perception.enabled || scenario.perception.scanners.empty()))
    throw LoadError(scenario.file + ": perception.scanners",
                    "the scene '" + scene.file + "' has moving bodies ('" + scene.moving.front().name +
                        "'): the crane sees them only through a live map fed by scanners on the crane (add a perception: section with scanners)");

  // The distances: an in-process world, or a collision server serving the same scenario.
  std::unique_ptr<CollisionWorld> world;
  std::unique_ptr<ServerClient> client;
  std::unique_ptr<RemoteWorld> remote;
  std::unique_ptr<LivePerception> perception;
  std::unique_ptr<PeopleSeparation> people;
  std::unique_ptr<ServerClient> scanner;     // through a server with a live map: streams the scans
  std::vector<LinkCloud> server_clouds;      // then the perception's self-filter model
  const Eigen::VectorXd q0 = ScenarioStartConfiguration(scenario, model);
  if (options.server.empty()) {
    const bool live = scenario.perception.enabled;
    if (live) {
      // The live map needs the world's link clouds for its self-filter, and the world needs an
      // environment: it starts with a single point far outside the working area, replaced by
      // the map's first version before any query.
      run.environment = EnvironmentModel{};
      run.environment.cloud.points = (scene.processing.working_area.max.array() + 1e3).cast<float>().matrix();
      run.environment.mapped_volume_W = scene.processing.working_area;
    } else {
      run.environment = options.environment ? *options.environment : BuildScenarioEnvironment(scenario, scene);
    }
    BackendConfig distance = scenario.distance;
    if (!options.backend.empty() && options.backend != distance.backend) {
      distance.backend = options.backend;
      distance.options.clear();  // the scenario's options belong to its own backend
    }
    world = std::make_unique<CollisionWorld>(model, scenario.collision,
                                             EnvironmentGeometry(run.environment),
                                             CreateBackend(distance));
    if (live) {
      std::vector<const LinkCloud*> clouds;
      for (int l = 0; l < model.num_links(); ++l) clouds.push_back(world->link_cloud(l));
      std::vector<int> watched;
      for (const WatchedPair& p : world->pairs())
        if (p.link_b < 0) watched.push_back(p.link_a);
      perception = std::make_unique<LivePerception>(scenario.perception, model, scene, clouds, watched, q0, /*keep_raw_batches=*/false,
                                                    /*keep_history=*/options.map_history);
      run.environment = perception->Environment();
      if (scenario.people.enabled) {
        run.separation = ScenarioSeparation(scenario);
        run.separation_kept = true;
        people = std::make_unique<PeopleSeparation>(model, watched, scene.people_zones);
        people->SetFromMap(perception->map(), scenario.people);
      }
      world->ReplaceEnvironment(EnvironmentGeometry(run.environment));
    }
    world->SetMappedVolume(run.environment.mapped_volume_W);
    run.backend = world->backend().name();
  } else {
    ClientOptions client_options = ParseServerAddress(options.server);
    client_options.timeout = options.server_timeout;
    if (options.server_key.empty()) throw LoadError(options.server, "a collision server needs this client's key file (--server-key)");
    client_options.key = LoadKeyFile(options.server_key);
    client = std::make_unique<ServerClient>(client_options);
    remote = std::make_unique<RemoteWorld>(model, client.get(), &scenario.collision);
    run.backend = remote->backend_name();
    if (scenario.perception.enabled) {
      // The scanners stream to the server, which keeps its own live map of them (the same
      // LiveMap, the same self-filter) and reports the separation; this side only fires them.
      if (!options.server_scan_key.empty()) {
        ClientOptions scanner_options = client_options;
        scanner_options.key = LoadKeyFile(options.server_scan_key);
        scanner = std::make_unique<ServerClient>(scanner_options);
      }
      if (!scanner)
        throw LoadError(scenario.file + ": perception",
                        "a live map through a collision server needs a scanner client's key (--server-scan-key) to stream the scans");
      SamplerOptions sampling;
      sampling.num_points = scenario.collision.points_per_link;
      sampling.seed = scenario.collision.seed;
      server_clouds = SampleRobot(model, sampling);
      std::vector<const LinkCloud*> clouds;
      for (const LinkCloud& c : server_clouds) clouds.push_back(&c);
      std::vector<int> watched;
      for (const WatchedPair& p : remote->pairs())
        if (p.link_b < 0) watched.push_back(p.link_a);
      perception = std::make_unique<LivePerception>(scenario.perception, model, scene, clouds, watched, q0, /*keep_raw_batches=*/true,
                                                    /*keep_history=*/options.map_history);
      if (scenario.people.enabled) {
        run.separation = ScenarioSeparation(scenario);
        run.separation_kept = true;
      }
      // The crane stands at q0 when the first scans reach the server (its start_free is declared around it there).
      remote->Update(q0);
      StreamBatch(*scanner, *perception, 0.0, scenario.perception);
    }
  }
  const std::vector<WatchedPair>& pairs = world ? world->pairs() : remote->pairs();
  const std::vector<PairResult>& results = world ? world->results() : remote->results();
  const KinematicsData& kinematics = world ? world->kinematics() : remote->kinematics();
  for (const auto& p : pairs) run.pair_names.push_back(p.name);
  run.pairs = pairs;

  // The strict judge: signed clearance of the true link meshes against the true scene and each
  // other, at every simulation step.
  Judge judge(model, scene, scenario.collision, std::max(0.3, scenario.controller.d_safe + 0.1));
  judge.MeasureBelow(scenario.controller.d_safe);  // the filter's promise, kept or broken
  // No moving link within the intrusion allowance of a person: what the separation keeps.
  if (run.separation_kept) judge.MeasureSeparation(std::min(run.separation.intrusion, Judge::kPersonExactWithin - 0.01));
  bool protective_stop = false;
  double clear_since = 0;  // s, when every link was last found clear of the separation
  int cycles_below_d_safe = 0;
  const ActuatorParams& plant = scenario.Plant();
  const double deadband_speed_fraction = plant.deadband_compensation ? 0.0 : plant.deadband;  // 0: no deadband to be held by
  std::vector<double> v_max;
  Eigen::Matrix3Xd J_tcp(3, model.num_actuated());
  Eigen::VectorXd flow = Eigen::VectorXd::Zero(model.num_actuated());
  std::vector<int> actuated_q_index(static_cast<std::size_t>(model.num_actuated()), 0);
  for (const Joint& j : model.joints())
    if (j.actuated_index >= 0) {
      v_max.push_back(std::isfinite(j.max_velocity) ? j.max_velocity : 1.0);
      actuated_q_index[static_cast<std::size_t>(j.actuated_index)] = j.q_index;
    }
  SmoothnessMeter smoothness(v_max, scenario.collision.environment_margin);
  Eigen::VectorXd q_dot_actuated = Eigen::VectorXd::Zero(model.num_actuated());

  if (world) {
    CheckStartInsideMappedVolume(scenario, scene, q0, world.get());
    CheckStartClear(scenario, q0, run.environment, world.get());
  }
  CraneSim sim(model, q0, plant);
  ApfController controller(model, scenario.controller, scenario.actuators, scenario.actuator_uncertainty);
  // Guidance above the APF: in process only, since it reads the environment cloud.
  std::unique_ptr<Guidance> guidance;
  if (world && options.avoidance && options.guidance && scenario.guidance.enabled) {
    CollisionWorld* w = world.get();
    guidance = std::make_unique<Guidance>(scenario.guidance, scenario.control_period, run.environment.mapped_volume_W,
                                          scenario.controller.d_safe,
                                          [&model, &scenario, w](const Eigen::Vector3d& p, Eigen::VectorXd* q) {
                                            return KnownClearance(model, scenario.guidance, w, p, q);
                                          });
  }

  // Looking before entering: what the crane's own lidars would see from where guidance could take it.
  std::unique_ptr<ScannerViews> views;
  double look_dwell = 0;  // s at a viewpoint: a revolution of the slowest lidar, then its merge
  if (guidance && perception && !scanner && !scenario.perception.scanners.empty() && scenario.guidance.max_looks > 0) {
    views = std::make_unique<ScannerViews>(model, scenario.perception.scanners);
    for (const MountedLidar& l : scenario.perception.scanners) look_dwell = std::max(look_dwell, 1.0 / l.lidar.rotation_rate_hz);
    look_dwell += 2 * scenario.perception.merge_period;
  }

  Eigen::VectorXd u = Eigen::VectorXd::Zero(model.num_actuated());
  Eigen::VectorXd u_last = u;  // the last cycle's command: the commanded TCP acceleration's reference
  RunResult::CommandedAcceleration& accel = run.commanded_acceleration;
  accel.limit = scenario.controller.p_ddot_max;
  run.judge_min_clearance = std::numeric_limits<double>::infinity();
  KinematicsData judge_kin(model);
  judge.Evaluate(sim.q(), sim.time());
  const auto wall_start = std::chrono::steady_clock::now();
  for (std::size_t g = 0; g < scenario.goals.size(); ++g) {
    const ScenarioGoal& goal = scenario.goals[g];
    GoalOutcome outcome;
    const double goal_start = sim.time();
    std::vector<MotionSample> motion;  // this attempt, for the failure reason
    FailureContext failure_context;
    failure_context.goal = goal.p_WG;
    failure_context.control_period = scenario.control_period;
    bool only_unobserved = false;
    std::string unreachable =
        world ? WhyGoalUnreachable(scenario, model, sim.q(), goal.p_WG, run.environment, world.get(), &only_unobserved) : "";
    // With scanners on the crane, a goal in space not yet observed is not refused: the crane
    // approaches through observed-free space, and its scanners look there on the way.
    const bool deferred = !unreachable.empty() && only_unobserved && perception && !scenario.perception.scanners.empty();
    if (deferred) unreachable.clear();
    failure_context.goal_unreachable = !unreachable.empty();
    ComputeForwardKinematics(model, sim.q(), &judge_kin);
    if (guidance && !failure_context.goal_unreachable)
      guidance->Start(goal.p_WG, static_cast<int>(g), TcpPosition(model, judge_kin), sim.q(), sim.time());
    smoothness.Start(TcpPosition(model, judge_kin), goal.p_WG);
    int looks = 0;
    bool looking = false, look_refused = false;
    double look_arrived = -1;  // s, when the crane came to the viewpoint (-1: not yet)
    std::vector<Eigen::Vector3d> looked_from;  // this goal's viewpoints
    std::string last_look_why;                 // why the last look found no viewpoint ("": it found one)
    const double look_reach = std::max(2 * scenario.controller.goal_tolerance, 0.1);
    // A goal the crane cannot reach (out of reach, or where the crane would be inside what it
    // knows of its surroundings) is refused at once rather than tried for its time limit.
    while (!failure_context.goal_unreachable && sim.time() - goal_start < goal.time_limit) {
      const Eigen::VectorXd& q = sim.q();
      if (options.realtime) std::this_thread::sleep_until(wall_start + std::chrono::duration<double>(run.cycles * scenario.control_period));
      const auto t0 = std::chrono::steady_clock::now();
      uint32_t flags = world ? WorldFlags(world->Update(q)) : remote->Update(q);
      if (remote && (flags & protocol::kProtectiveStop)) {
        // The server keeps the separation: its flag is this side's protective stop.
        flags &= ~static_cast<uint32_t>(protocol::kProtectiveStop);
        if (!protective_stop) {
          RunResult::ProtectiveStop stop;
          stop.t = sim.time();
          stop.distance = remote->report().nearest_arrival;
          stop.link = "(server)";
          stop.cell_W = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
          run.protective_stops.push_back(stop);
        }
        protective_stop = true;
      } else if (remote && protective_stop) {
        protective_stop = false;
        run.protective_stops.back().duration = sim.time() - run.protective_stops.back().t;
      }
      if (people) {
        // Speed and separation: stop while a link is within S of anything that arrived where a
        // scan saw nothing; move again once clear of it for resume_after.
        int link = -1;
        Eigen::Vector3f cell = Eigen::Vector3f::Zero();
        bool hidden = false;
        const double d = people->Nearest(kinematics, &link, &cell, &hidden);
        if (d < run.separation.separation) {
          if (!protective_stop) {
            RunResult::ProtectiveStop stop;
            stop.t = sim.time();
            stop.distance = d;
            stop.hidden = hidden;
            stop.link = model.link(link).name;
            stop.cell_W = cell.cast<double>();
            run.protective_stops.push_back(stop);
          }
          protective_stop = true;
          clear_since = sim.time();
        } else if (protective_stop && sim.time() - clear_since >= scenario.people.resume_after) {
          protective_stop = false;
          run.protective_stops.back().duration = sim.time() - run.protective_stops.back().t;
        }
      }
      const auto t1 = std::chrono::steady_clock::now();
      ApfStepInfo info;
      if (protective_stop && flags == 0) {
        controller.StopStep(u);
        ++run.protective_stop_cycles;
      } else if (flags != 0) {
        // Untrusted distances: ramp the command down, never jump it to zero.
        controller.StopStep(u);
        ++run.stop_cycles;
        run.stop_flags |= flags;
      } else {
        controller.Step(kinematics, pairs, results, q, guidance ? guidance->target() : goal.p_WG, options.avoidance, u, &info);
      }
      const auto t2 = std::chrono::steady_clock::now();
      run.query_us.push_back(Micros(t0, t1));
      run.controller_us.push_back(Micros(t1, t2));

      // The judge saw every simulation step since the last cycle.
      ComputeForwardKinematics(model, q, &judge_kin);
      const double clearance = judge.TakeCycleMin();
      if (clearance < scenario.controller.d_safe) ++cycles_below_d_safe;
      run.min_point_distance = std::min(run.min_point_distance, MinDistanceWithinMargin(results));
      bool at_boundary = false;
      for (const PairResult& r : results) {
        if (!r.within_margin()) continue;
        run.min_backend_clearance = std::min(run.min_backend_clearance, FilterClearance(r));
        if (r.clearance_terms & kTermMappedBoundary) {
          at_boundary = true;
          run.min_mapped_boundary_clearance = std::min(run.min_mapped_boundary_clearance, FilterClearance(r));
        }
      }
      run.mapped_boundary_cycles += at_boundary;
      {
        // Every cycle's commanded TCP acceleration, and why it went over the limit.
        ComputeTcpJacobian(model, judge_kin, J_tcp);
        const double a = (J_tcp * (u - u_last)).norm() / scenario.control_period;
        u_last = u;
        accel.peak = std::max(accel.peak, a);
        const bool filter_stop = flags == 0 && !(protective_stop && flags == 0) && (info.filter.hard_brake || info.filter.safety_stop);
        const bool ramp = flags != 0, people_stop = protective_stop && flags == 0;
        if (!filter_stop && !ramp && !people_stop) accel.peak_outside_stops = std::max(accel.peak_outside_stops, a);
        if (accel.limit > 0 && a > 1.01 * accel.limit) {
          if (people_stop) ++accel.protective_stop;
          else if (ramp) ++accel.stop_ramp;
          else if (info.filter.safety_stop) ++accel.safety_stop;
          else if (info.filter.hard_brake) ++accel.hard_brake;
          else ++accel.other;
        }
      }
      if (flags == 0) {
        run.filter_cycles += info.filter.changed;
        run.task_altered_cycles += info.filter.task_altered;
        run.accel_governed_cycles += info.acceleration_governed;
        run.hard_brake_cycles += info.filter.hard_brake;
        run.safety_stop_cycles += info.filter.safety_stop;
        run.margin_brake_cycles += info.filter.margin_brake;
        run.peak_commanded_tcp_acceleration = std::max(run.peak_commanded_tcp_acceleration, info.commanded_tcp_acceleration);
        if (scenario.controller.p_ddot_max > 0 && info.commanded_tcp_acceleration > 1.01 * scenario.controller.p_ddot_max)
          ++run.accel_limit_breaks;
      }
      const Eigen::Vector3d p_WG = TcpPosition(model, judge_kin);
      MotionSample sample;
      sample.p_WG = p_WG;
      sample.filter_changed = info.filter.changed;
      sample.filter_stop = info.filter.safety_stop;
      sample.untrusted = flags != 0;
      sample.protective_stop = protective_stop && flags == 0;
      if (deadband_speed_fraction > 0) {
        // Held by the deadband: the valves turn most of the commanded TCP motion into nothing.
        ComputeTcpJacobian(model, judge_kin, J_tcp);
        for (int j = 0; j < u.size(); ++j) flow[j] = ValveFlow(u[j], v_max[static_cast<std::size_t>(j)], plant);
        const double asked = (J_tcp * u).norm(), got = (J_tcp * flow).norm();
        sample.in_deadband = asked > 0.005 && got < 0.5 * asked;
      }
      motion.push_back(sample);
      for (std::size_t j = 0; j < actuated_q_index.size(); ++j)
        q_dot_actuated[static_cast<Eigen::Index>(j)] = sim.q_dot()[actuated_q_index[j]];
      smoothness.Observe(sim.time(), q_dot_actuated, p_WG, clearance);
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
      if (guidance) {
        const bool stalled = guidance->Observe(p_WG);
        if (looking) {
          // At the viewpoint (or as near as the crane gets): wait for the lidars, then plan again.
          if (look_arrived < 0 && (stalled || (p_WG - guidance->path().back()).norm() < look_reach)) look_arrived = sim.time();
          if (look_arrived >= 0 && sim.time() - look_arrived >= look_dwell) {
            looking = false;
            look_arrived = -1;
            bool still_unobserved = false;
            const std::string why = WhyGoalUnreachable(scenario, model, sim.q(), goal.p_WG, run.environment, world.get(), &still_unobserved);
            if (!why.empty() && !still_unobserved) {
              // What the look saw makes the goal one the crane cannot reach (an obstacle there).
              unreachable = why;
              failure_context.goal_unreachable = look_refused = true;
            } else {
              guidance->Start(goal.p_WG, static_cast<int>(g), p_WG, sim.q(), sim.time());
            }
          }
        } else if (stalled && !guidance->Plan(p_WG, sim.q(), sim.time(), "stalled") && views && looks < scenario.guidance.max_looks) {
          Eigen::Vector3d blocked = goal.p_WG;
          const bool straight = guidance->StraightWayClear(p_WG, sim.q(), &blocked);
          const std::vector<Eigen::Vector3d> targets =
              LookTargets(scenario, model, sim.q(), goal.p_WG, straight ? nullptr : &blocked, run.environment, world.get());
          if (!targets.empty()) {
            ++looks;
            const ObservedSpace& space = perception->map();
            const ScannerViews& v = *views;
            const double near = 0.5 * scenario.guidance.cell;
            const ViewScore score = [&v, &targets, &space, &looked_from, near](const Eigen::Vector3d& p, const Eigen::VectorXd& q_view) {
              // A place the crane has looked from already did not show what was predicted there.
              for (const Eigen::Vector3d& f : looked_from)
                if ((p - f).norm() < near) return 0;
              return v.Seen(q_view, targets, space);
            };
            std::ostringstream what;
            what << "stalled before " << targets.size() << " unobserved point" << (targets.size() == 1 ? "" : "s") << ":";
            for (std::size_t i = 0; i < targets.size() && i < 6; ++i) what << " " << Xyz(targets[i]);
            if (targets.size() > 6) what << " …";
            last_look_why.clear();
            const TcpViewpointResult view = guidance->Look(p_WG, sim.q(), sim.time(), score, static_cast<int>(targets.size()), what.str());
            if (view.found) {
              looking = true;
              looked_from.push_back(view.path_W.back());
            } else {
              // Nothing to look from now; the fixed scanner's sweeps and what moves may still
              // open a way, so the goal keeps its time, and its refusal says why.
              std::ostringstream why;
              why << "space no scanner has observed at " << Xyz(targets.front()) << " blocks the way, and " << view.why;
              last_look_why = why.str();
            }
          }
        }
      }
      const double t_a = sim.time();
      const Eigen::VectorXd q_a = sim.q();
      sim.Advance(u, scenario.control_period, &judge);
      if (perception && scanner) {
        if (perception->Advance(t_a, sim.time(), q_a, sim.q())) StreamBatch(*scanner, *perception, sim.time() - perception->raw_batch_time(), scenario.perception);
      } else if (perception && perception->Advance(t_a, sim.time(), q_a, sim.q())) {
        const double started = SteadySeconds();
        run.environment = perception->Environment();
        world->ReplaceEnvironment(EnvironmentGeometry(run.environment));
        perception->RecordBackendUpdate(SteadySeconds() - started);
        if (people) people->SetFromMap(perception->map(), scenario.people);
      }
    }
    if (!outcome.reached && deferred && world && !look_refused) {
      // Still not reached: refused if what blocks it is still unobserved (or now seen occupied),
      // with why no look could see it when that was the last look's answer.
      bool still_unobserved = false;
      unreachable = WhyGoalUnreachable(scenario, model, sim.q(), goal.p_WG, run.environment, world.get(), &still_unobserved);
      failure_context.goal_unreachable = !unreachable.empty();
      if (failure_context.goal_unreachable && still_unobserved && !last_look_why.empty()) unreachable += "; " + last_look_why;
    }
    outcome.time_s = sim.time() - goal_start;
    outcome.smoothness = smoothness.goal();
    run.goals.push_back(outcome);
    if (!outcome.reached) {
      run.reason = ClassifyFailure(motion, failure_context);
      run.stalled = run.reason != FailureReason::kTooSlow && run.reason != FailureReason::kOscillating;
      std::ostringstream failure;
      failure << "goal " << g << " not reached in " << goal.time_limit << " s: " << ToString(run.reason);
      if (run.reason == FailureReason::kGoalUnreachable) failure << ": " << unreachable;
      run.failure = failure.str();
      break;
    }
  }
  if (protective_stop) run.protective_stops.back().duration = sim.time() - run.protective_stops.back().t;
  if (guidance) run.guidance_events = guidance->events();
  if (perception) {
    run.perception = perception->stats();
    run.map_history = perception->history();
  }
  std::vector<GoalSmoothness> goal_smoothness;
  for (const GoalOutcome& g : run.goals) goal_smoothness.push_back(g.smoothness);
  run.smoothness = CombineSmoothness(goal_smoothness);
  run.path_length = run.smoothness.path_length;
  run.judge = judge.stats();
  run.end_stops = sim.end_stop_impacts();
  if (run.end_stops.worst_joint >= 0) run.end_stop_joint = model.joint(run.end_stops.worst_joint).name;
  run.judge.cycles_below_d_safe = cycles_below_d_safe;
  run.judge_min_clearance = run.judge.min_clearance;
  run.collided = run.judge.min_clearance <= 0;
  return run;
}

}  // namespace craneguard
