// The collision world, the APF controller, the simulated crane, scenarios and simulate().

#include <memory>

#include "backend_holder.h"
#include "bindings.h"
#include "conversions.h"
#include "environment_holder.h"
#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/server/protocol.h"
#include "craneguard/sim/scenario.h"
#include "tools/time_stats.h"

namespace craneguard::python {

namespace {

// A CollisionWorld and what it points to (its model), kept alive together.
struct World {
  std::shared_ptr<const RobotModel> model;
  std::unique_ptr<CollisionWorld> world;
  Environment environment;  // the environment it was built from, when it was given one
};

// One update's results as arrays, one row per pair (World.pair_names).
struct WorldReport {
  std::string status;
  py::array_t<uint8_t> pair_status;
  py::array_t<double> distance, margin, p_WCa, p_WCb, nhat_BA_W;
  double min_distance = 0;
  double min_clearance_lower_bound = 0;
  py::array_t<double> clearance_lower_bound_m;
  py::array_t<uint32_t> clearance_terms;
};

struct Controller {
  std::shared_ptr<const RobotModel> model;
  std::unique_ptr<ApfController> controller;
};

struct Sim {
  std::shared_ptr<const RobotModel> model;
  std::unique_ptr<CraneSim> sim;
};

const char* WorldStatusName(WorldStatus s) {
  switch (s) {
    case WorldStatus::kOk: return "ok";
    case WorldStatus::kBadJointVector: return "bad_joint_vector";
    case WorldStatus::kBudgetExhausted: return "budget_exhausted";
    case WorldStatus::kBackendError: break;
  }
  return "backend_error";
}

// q checked the way the C API checks it: the right size, every entry finite.
Eigen::VectorXd JointVector(const RobotModel& model, const py::handle& q_object) {
  Eigen::VectorXd q = VectorFromPython(q_object, "q");
  if (q.size() != model.num_positions())
    throw ArgumentError("q: expected " + std::to_string(model.num_positions()) + " joint positions (model.position_names), got " +
                        std::to_string(q.size()));
  if (!q.allFinite()) throw ArgumentError("q: every joint position must be finite");
  return q;
}

template <typename Get>
py::array_t<double> PairRows(const std::vector<PairResult>& results, Get get) {
  py::array_t<double> a({static_cast<py::ssize_t>(results.size()), py::ssize_t{3}});
  for (std::size_t i = 0; i < results.size(); ++i)
    for (int c = 0; c < 3; ++c) a.mutable_at(static_cast<py::ssize_t>(i), c) = get(results[i])[c];
  return a;
}

WorldReport MakeReport(const World& w, WorldStatus status) {
  const auto& results = w.world->results();
  const auto& pairs = w.world->pairs();
  const auto n = static_cast<py::ssize_t>(results.size());
  WorldReport r;
  r.status = WorldStatusName(status);
  r.pair_status = py::array_t<uint8_t>(n);
  r.distance = py::array_t<double>(n);
  r.margin = py::array_t<double>(n);
  for (py::ssize_t i = 0; i < n; ++i) {
    r.pair_status.mutable_at(i) = static_cast<uint8_t>(results[static_cast<std::size_t>(i)].status);
    r.distance.mutable_at(i) = results[static_cast<std::size_t>(i)].distance;
    r.margin.mutable_at(i) = pairs[static_cast<std::size_t>(i)].margin;
  }
  r.p_WCa = PairRows(results, [](const PairResult& p) { return p.p_WCa; });
  r.p_WCb = PairRows(results, [](const PairResult& p) { return p.p_WCb; });
  r.nhat_BA_W = PairRows(results, [](const PairResult& p) { return p.nhat_BA_W; });
  r.min_distance = w.world->MinDistance();
  r.min_clearance_lower_bound = w.world->MinClearanceLowerBound();
  r.clearance_lower_bound_m = py::array_t<double>(n);
  r.clearance_terms = py::array_t<uint32_t>(n);
  for (py::ssize_t i = 0; i < n; ++i) {
    r.clearance_lower_bound_m.mutable_at(i) = results[static_cast<std::size_t>(i)].clearance_lower_bound_m;
    r.clearance_terms.mutable_at(i) = results[static_cast<std::size_t>(i)].clearance_terms;
  }
  return r;
}

std::unique_ptr<DistanceBackend> TakeBackend(const py::handle& backend) {
  if (py::isinstance<Backend>(backend)) {
    Backend& b = backend.cast<Backend&>();
    b.get();  // throws when already taken
    return std::move(b.backend);
  }
  return CreateBackend(BackendConfigFromPython(backend));
}

Scenario ScenarioFromPython(const py::handle& scenario) {
  if (py::isinstance<Scenario>(scenario)) return scenario.cast<Scenario>();
  return Scenario::Load(py::str(scenario).cast<std::string>());
}

py::dict SmoothnessDict(const GoalSmoothness& g) {
  py::dict d;
  d["joint_speed_reversals"] = g.joint_speed_reversals;
  d["joint_speed_reversals_total"] = g.total_joint_speed_reversals();
  d["peak_joint_acceleration"] = g.peak_joint_acceleration;
  d["path_ratio"] = g.path_ratio;
  d["height_overshoot_m"] = g.height_overshoot;
  d["approach_retreat_cycles"] = g.approach_retreat_cycles;
  return d;
}

// The summary `craneguard simulate --json` prints (src/tools/run_output.cc), as a dict.
py::dict Summary(const Scenario& s, const RunResult& run, bool avoidance) {
  py::dict j;
  j["scenario"] = s.name;
  j["backend"] = run.backend;
  py::list goals;
  bool all = run.goals.size() == s.goals.size();
  for (const auto& g : run.goals) {
    goals.append(py::dict(py::arg("reached") = g.reached, py::arg("time_s") = g.time_s, py::arg("smoothness") = SmoothnessDict(g.smoothness)));
    all = all && g.reached;
  }
  for (std::size_t g = run.goals.size(); g < s.goals.size(); ++g) goals.append(py::dict(py::arg("reached") = false, py::arg("time_s") = py::none()));
  j["goals"] = goals;
  j["all_goals_reached"] = all;
  j["collided"] = run.collided;
  j["judge_min_clearance_m"] = run.judge_min_clearance;
  j["path_length_m"] = run.path_length;
  py::dict smoothness = SmoothnessDict(run.smoothness);
  smoothness["peak_tcp_acceleration_m_s2"] = run.judge.peak_tcp_acceleration;
  smoothness["peak_swing_rad"] = run.judge.peak_swing;
  j["smoothness"] = smoothness;
  j["cycles"] = run.cycles;
  j["environment_points"] = run.environment.cloud.size();
  const tools::TimeStats q = tools::Summarize(run.query_us), c = tools::Summarize(run.controller_us);
  j["query_us"] = py::dict(py::arg("median") = q.median, py::arg("p99") = q.p99, py::arg("max") = q.max, py::arg("mean") = q.mean);
  j["controller_us"] = py::dict(py::arg("median") = c.median, py::arg("p99") = c.p99, py::arg("max") = c.max, py::arg("mean") = c.mean);
  j["failure"] = run.failure.empty() ? py::object(py::none()) : py::object(py::str(run.failure));
  j["stop_cycles"] = run.stop_cycles;
  char flags[160];
  protocol::FlagsToString(run.stop_flags, flags, sizeof flags);
  j["stop_flags"] = std::string(flags);
  j["avoidance"] = avoidance;
  j["safety_layer"] = s.controller.safety_layer;
  return j;
}

// The per-cycle log as arrays, one row per cycle (the columns of trajectory.csv and pairs.csv).
py::dict Trajectory(const RunResult& run) {
  const auto n = static_cast<py::ssize_t>(run.log.size());
  const py::ssize_t nq = n ? run.log[0].q.size() : 0, nu = n ? run.log[0].q_dot.size() : 0;
  const auto np = static_cast<py::ssize_t>(run.pair_names.size());
  py::array_t<double> t(n), judge(n), backend_min(n), query_us(n), controller_us(n), swing(n);
  py::array_t<int32_t> goal(n), damped(n), ee(n), body(n);
  py::array_t<double> q({n, nq}), q_dot({n, nu}), tcp({n, py::ssize_t{3}}), pair_distance({n, np});
  for (py::ssize_t i = 0; i < n; ++i) {
    const CycleLog& c = run.log[static_cast<std::size_t>(i)];
    t.mutable_at(i) = c.t;
    goal.mutable_at(i) = c.goal;
    judge.mutable_at(i) = c.judge_clearance;
    backend_min.mutable_at(i) = c.backend_min;
    query_us.mutable_at(i) = c.query_us;
    controller_us.mutable_at(i) = c.controller_us;
    swing.mutable_at(i) = c.controller.swing_amplitude;
    damped.mutable_at(i) = c.controller.damped_points;
    ee.mutable_at(i) = c.controller.end_effector_points;
    body.mutable_at(i) = c.controller.body_points;
    for (py::ssize_t k = 0; k < nq; ++k) q.mutable_at(i, k) = c.q[k];
    for (py::ssize_t k = 0; k < nu; ++k) q_dot.mutable_at(i, k) = c.q_dot[k];
    for (int k = 0; k < 3; ++k) tcp.mutable_at(i, k) = c.p_WG[k];
    for (py::ssize_t k = 0; k < np; ++k)
      pair_distance.mutable_at(i, k) = k < static_cast<py::ssize_t>(c.pair_distance.size()) ? c.pair_distance[static_cast<std::size_t>(k)]
                                                                                            : std::numeric_limits<double>::quiet_NaN();
  }
  py::dict d;
  d["t"] = t;
  d["goal"] = goal;
  d["q"] = q;
  d["q_dot"] = q_dot;
  d["tcp"] = tcp;
  d["judge_clearance"] = judge;
  d["backend_min"] = backend_min;
  d["query_us"] = query_us;
  d["controller_us"] = controller_us;
  d["swing_rad"] = swing;
  d["damped_points"] = damped;
  d["ee_points"] = ee;
  d["body_points"] = body;
  d["pair_distance"] = pair_distance;
  d["pair_names"] = run.pair_names;
  d["environment"] = run.environment.cloud;
  return d;
}

void BindRulesAndScenario(py::module_& m) {
  py::class_<CollisionRules>(m, "CollisionRules", "Which pairs are watched, and with what margin (a `collision:` section). Meters.")
      .def(py::init<>(), "The defaults (the header's values); set fields by attribute.")
      .def_readwrite("environment_links", &CollisionRules::environment_links, "Links checked against the environment; empty: every link with geometry except the root.")
      .def_readwrite("self_collision", &CollisionRules::self_collision, "Check non-adjacent link pairs.")
      .def_readwrite("allowed", &CollisionRules::allowed, "Link pairs never checked, as (name, name).")
      .def_readwrite("environment_margin", &CollisionRules::environment_margin)
      .def_readwrite("self_margin", &CollisionRules::self_margin)
      .def_readwrite("pair_margins", &CollisionRules::pair_margins, "Per-pair margins: ('a/b', m), 'grabber/environment' for the environment.")
      .def_readwrite("points_per_link", &CollisionRules::points_per_link)
      .def_readwrite("seed", &CollisionRules::seed);
  m.def("load_collision_rules", &LoadCollisionRules, py::arg("path"), py::arg("section") = "collision",
        "Reads a `collision:` section. Raises LoadError naming the file and key.");

  py::class_<ApfParams>(m, "ApfParams", "The controller's parameters (paper eqs. 3–11 and the safety layer); see apf_controller.h for units.")
      .def(py::init<>(), "The defaults (the header's values); set fields by attribute.")
      .def_readwrite("k_v", &ApfParams::k_v, "1/s, eq. (3) position gain.")
      .def_readwrite("mu", &ApfParams::mu, "m³/s, eq. (4)–(5) repulsion coefficient.")
      .def_readwrite("rho_o", &ApfParams::rho_o, "m, eq. (4) influence limit.")
      .def_readwrite("p_dot_max", &ApfParams::p_dot_max, "m/s, eq. (7) TCP speed bound.")
      .def_readwrite("damping", &ApfParams::damping, "Damped pseudo-inverse λ, m.")
      .def_readwrite("goal_tolerance", &ApfParams::goal_tolerance, "m.")
      .def_readwrite("safety_layer", &ApfParams::safety_layer, "The safety filter derived from the actuators (not in the paper; docs/safety_filter.md).")
      .def_readwrite("d_safe", &ApfParams::d_safe, "m.")
      .def_readwrite("control_period", &ApfParams::control_period, "s.")
      .def_readwrite("p_ddot_max", &ApfParams::p_ddot_max, "m/s², TCP acceleration limit; 0 disables it.")
      .def_readwrite("max_recovery_speed", &ApfParams::max_recovery_speed, "m/s.")
      .def_readwrite("stop_ramp_time", &ApfParams::stop_ramp_time, "s.")
      .def_readwrite("goal_fade", &ApfParams::goal_fade, "m: within it of the target the end-effector repulsion fades (not in the paper); 0 is the paper's field.")
      .def_readwrite("joint_limit_gain", &ApfParams::joint_limit_gain, "1/s: joints within joint_limit_band of a limit are pushed back in the null space of the TCP task (not in the paper); 0 leaves it out.")
      .def_readwrite("joint_limit_band", &ApfParams::joint_limit_band, "fraction of each joint's range, in (0, 0.5)")
      .def("validate", &ApfParams::Validate, py::arg("where") = "controller", "Raises LoadError naming `where` and the key for bad values.");
  m.def("load_apf_params", &LoadApfParams, py::arg("path"), py::arg("section") = "controller",
        "Reads a `controller:` section. Raises LoadError naming the file and key.");

  py::class_<ActuatorParams>(m, "ActuatorParams", "The simulated hydraulics (s, fractions, m).")
      .def(py::init<>(), "The defaults (the header's values); set fields by attribute.")
      .def_readwrite("time_constant", &ActuatorParams::time_constant)
      .def_readwrite("deadband", &ActuatorParams::deadband)
      .def_readwrite("deadband_compensation", &ActuatorParams::deadband_compensation)
      .def_readwrite("max_acceleration_factor", &ActuatorParams::max_acceleration_factor)
      .def_readwrite("command_delay", &ActuatorParams::command_delay)
      .def_readwrite("step", &ActuatorParams::step)
      .def_readwrite("pendulum_length", &ActuatorParams::pendulum_length)
      .def_readwrite("pendulum_damping", &ActuatorParams::pendulum_damping)
      .def("validate", &ActuatorParams::Validate, py::arg("where") = "actuators", "Raises LoadError naming `where` and the key for bad values.");
  m.def("load_actuator_params", py::overload_cast<const std::string&, const std::string&>(&LoadActuatorParams), py::arg("path"),
        py::arg("section") = "actuators",
        "Reads an `actuators:` section. Raises LoadError naming the file and key.");

  py::class_<ScenarioGoal>(m, "ScenarioGoal", "A TCP target in W (m) and the time to reach it (s).")
      .def_property_readonly("p_WG", [](const ScenarioGoal& g) { return Vector3ToNumpy(g.p_WG); })
      .def_readonly("time_limit", &ScenarioGoal::time_limit);
  py::class_<Scenario>(m, "Scenario", "A scenario file (scenarios/*.yaml): crane, scene, backend, controller, actuators and TCP goals.")
      .def_readonly("name", &Scenario::name)
      .def_readonly("file", &Scenario::file)
      .def_readonly("model", &Scenario::model, "URDF path (resolved).")
      .def_readonly("scene", &Scenario::scene, "Scene YAML (resolved).")
      .def_readonly("environment", &Scenario::environment, "Optional cloud/OctoMap file used instead of scanning the scene.")
      .def_readwrite("distance", &Scenario::distance, "BackendConfig.")
      .def_readwrite("collision", &Scenario::collision, "CollisionRules.")
      .def_readwrite("controller", &Scenario::controller, "ApfParams.")
      .def_readwrite("actuators", &Scenario::actuators, "ActuatorParams.")
      .def_property_readonly("start_tcp", [](const Scenario& s) { return Vector3ToNumpy(s.start_tcp); })
      .def_readonly("goals", &Scenario::goals)
      .def_readonly("control_period", &Scenario::control_period, "s.")
      .def("__repr__", [](const Scenario& s) { return "<craneguard.Scenario '" + s.name + "' from " + s.file + ">"; });
  m.def("load_scenario", &Scenario::Load, py::arg("path"), "Loads and checks every section of a scenario. Raises LoadError naming the file and key.");
  m.def("scenario_start_configuration", [](const py::handle& scenario, const RobotModel& model) {
          return VectorToNumpy(ScenarioStartConfiguration(ScenarioFromPython(scenario), model));
        }, py::arg("scenario"), py::arg("model"), "All joints at the scenario's start (IK of its start TCP, grabber plumb). Raises LoadError when out of reach.");
  m.def("scenario_environment", [](const py::handle& scenario) {
          const Scenario s = ScenarioFromPython(scenario);
          Environment e;
          e.model = BuildScenarioEnvironment(s, LoadScene(s.scene));
          return e;
        }, py::arg("scenario"), "What the crane of a scenario knows of its surroundings: the scenario's file, or a simulated scan of its scene.");
}

void BindCollisionWorld(py::module_& m) {
  py::class_<WatchedPair>(m, "WatchedPair", "One watched pair; A is always a crane link.")
      .def_readonly("name", &WatchedPair::name, "'grabber/environment', 'grabber/boom', …")
      .def_readonly("link_a", &WatchedPair::link_a)
      .def_readonly("link_b", &WatchedPair::link_b, "-1 for the environment.")
      .def_readonly("margin", &WatchedPair::margin, "m.");

  py::class_<WorldReport>(m, "WorldReport", "One CollisionWorld update, one row per pair (CollisionWorld.pair_names). NaN: unset; +inf: beyond the margin.")
      .def_readonly("status", &WorldReport::status, "'ok', 'bad_joint_vector' or 'backend_error'.")
      .def_readonly("pair_status", &WorldReport::pair_status, "(P,) uint8 DistanceStatus values.")
      .def_readonly("distance", &WorldReport::distance, "(P,) m.")
      .def_readonly("margin", &WorldReport::margin, "(P,) m.")
      .def_readonly("p_WCa", &WorldReport::p_WCa, "(P, 3) closest points on the links, W.")
      .def_readonly("p_WCb", &WorldReport::p_WCb, "(P, 3) closest points on the other objects, W.")
      .def_readonly("nhat_BA_W", &WorldReport::nhat_BA_W, "(P, 3) unit vectors from Cb to Ca.")
      .def_readonly("min_distance", &WorldReport::min_distance, "Smallest distance within a margin (+inf when none).")
      .def_readonly("clearance_lower_bound_m", &WorldReport::clearance_lower_bound_m,
                    "(P,) each pair's certified lower bound on the true clearance, m (PairResult.clearance_lower_bound_m).")
      .def_readonly("clearance_terms", &WorldReport::clearance_terms, "(P,) uint32 ClearanceTerm bits of each pair's bound.")
      .def_readonly("min_clearance_lower_bound_m", &WorldReport::min_clearance_lower_bound,
                    "Smallest clearance lower bound over the pairs (+inf when none; NaN when some pair has none).");

  py::class_<World>(m, "CollisionWorld", R"doc(
The crane's link clouds and the environment, every watched pair, and one update per control
cycle that poses the links from q and answers every pair with the backend.)doc")
      .def(py::init([](std::shared_ptr<RobotModel> model, std::optional<CollisionRules> rules, const py::handle& environment, const py::handle& backend) {
             World w;
             w.model = model;
             ObjectGeometry env;
             if (py::isinstance<Environment>(environment)) {
               w.environment = environment.cast<Environment>();
               env = w.environment.Geometry();
             } else if (py::isinstance<ObjectGeometry>(environment)) {
               env = environment.cast<ObjectGeometry>();
             } else {
               env.name = "environment";
               env.points = CloudFromPython(environment, "environment");
               w.environment.model.cloud = env.points;
             }
             w.world = std::make_unique<CollisionWorld>(*w.model, rules ? *rules : CollisionRules{}, env, TakeBackend(backend));
             w.world->SetMappedVolume(w.environment.model.mapped_volume_W);  // empty unless an Environment was given
             return w;
           }), py::arg("model"), py::arg("rules") = std::nullopt, py::arg("environment"), py::arg("backend") = py::none(),
           "Samples each link, adds the links and the environment (an Environment, ObjectGeometry, PointCloud or (N, 3) array, in W) to the backend (a Backend, which the world then owns, or a config for create_backend).")
      .def_static("from_scenario", [](const py::handle& scenario, const py::handle& backend) {
             const Scenario s = ScenarioFromPython(scenario);
             World w;
             w.model = std::make_shared<const RobotModel>(LoadUrdf(s.model));
             w.environment.model = BuildScenarioEnvironment(s, LoadScene(s.scene));
             std::unique_ptr<DistanceBackend> b = backend.is_none() ? CreateBackend(s.distance) : TakeBackend(backend);
             w.world = std::make_unique<CollisionWorld>(*w.model, s.collision, w.environment.Geometry(), std::move(b));
             w.world->SetMappedVolume(w.environment.model.mapped_volume_W);
             return w;
           }, py::arg("scenario"), py::arg("backend") = py::none(),
           "The world of a scenario (path or Scenario) as the C API and `simulate` build it: its model, environment, rules and backend (or `backend`).")
      .def("update", [](World& w, const py::handle& q) { return MakeReport(w, w.world->Update(JointVector(*w.model, q))); }, py::arg("q"),
           "Poses every link for the full joint vector q (model.position_names) and queries every pair: a WorldReport. Raises ArgumentError for a wrong size or non-finite q.")
      .def("report", [](const World& w) { return MakeReport(w, WorldStatus::kOk); }, "The last update's results as a WorldReport (status 'ok').")
      .def_property_readonly("model", [](const World& w) { return std::const_pointer_cast<RobotModel>(w.model); })
      .def_property_readonly("environment", [](const World& w) { return w.environment; }, "The Environment it was built from (a copy).")
      .def_property_readonly("backend_name", [](const World& w) { return w.world->backend().name(); })
      .def_property_readonly("pairs", [](const World& w) { return w.world->pairs(); })
      .def_property_readonly("pair_names", [](const World& w) {
        std::vector<std::string> n;
        for (const auto& p : w.world->pairs()) n.push_back(p.name);
        return n;
      })
      .def_property_readonly("results", [](const World& w) { return w.world->results(); }, "The last update's PairResult per pair (copies).")
      .def("result", [](const World& w, const py::handle& pair) {
             const auto& pairs = w.world->pairs();
             if (py::isinstance<py::str>(pair)) {
               const std::string name = pair.cast<std::string>();
               for (std::size_t i = 0; i < pairs.size(); ++i)
                 if (pairs[i].name == name) return w.world->results()[i];
               throw ArgumentError("pair '" + name + "': not watched by this world (see pair_names)");
             }
             const int i = pair.cast<int>();
             if (i < 0 || i >= static_cast<int>(pairs.size()))
               throw ArgumentError("pair " + std::to_string(i) + ": out of range [0, " + std::to_string(pairs.size()) + ")");
             return w.world->results()[static_cast<std::size_t>(i)];
           }, py::arg("pair"), "The last PairResult of a pair, by name or index.")
      .def("min_distance", [](const World& w) { return w.world->MinDistance(); }, "Smallest distance over pairs within their margins (+inf when none is).")
      .def_property_readonly("link_poses", [](const World& w) {
        const auto& X = w.world->kinematics().X_WL;
        py::array_t<double> poses({static_cast<py::ssize_t>(X.size()), py::ssize_t{4}, py::ssize_t{4}});
        for (std::size_t i = 0; i < X.size(); ++i)
          Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(poses.mutable_data(static_cast<py::ssize_t>(i))) = X[i].matrix();
        return poses;
      }, "X_WL of every link at the last update, (num_links, 4, 4).")
      .def_property_readonly("tcp_position", [](const World& w) { return Vector3ToNumpy(TcpPosition(*w.model, w.world->kinematics())); })
      .def("link_cloud", [](const World& w, const std::string& link) -> py::object {
             const int i = w.model->FindLink(link);
             if (i < 0) throw ArgumentError("link '" + link + "': not a link of " + w.model->name());
             const LinkCloud* c = w.world->link_cloud(i);
             return c ? py::cast(*c) : py::none();
           }, py::arg("link"), "The sampled cloud of a link (a LinkCloud copy, in L), or None when it has no geometry.");
}

void BindControlAndSim(py::module_& m) {
  py::class_<ApfStepInfo>(m, "ApfStepInfo", "What one controller step decided.")
      .def_property_readonly("p_dot_goal", [](const ApfStepInfo& i) { return Vector3ToNumpy(i.p_dot_goal); }, "eq. (3), m/s.")
      .def_property_readonly("p_dot_repulse", [](const ApfStepInfo& i) { return Vector3ToNumpy(i.p_dot_repulse); }, "Σ eq. (5), m/s.")
      .def_property_readonly("p_dot", [](const ApfStepInfo& i) { return Vector3ToNumpy(i.p_dot); }, "eq. (6) after the bound (7), m/s.")
      .def_readonly("end_effector_points", &ApfStepInfo::end_effector_points)
      .def_readonly("body_points", &ApfStepInfo::body_points)
      .def_readonly("damped_points", &ApfStepInfo::damped_points)
      .def_readonly("swing_amplitude", &ApfStepInfo::swing_amplitude, "rad.")
      .def_readonly("velocity_scaled", &ApfStepInfo::velocity_scaled)
      .def_readonly("safety_stop", &ApfStepInfo::safety_stop);

  py::class_<Controller>(m, "ApfController", "The paper's redundancy-resolution controller (eqs. 3–11) plus the optional safety layer.")
      .def(py::init([](std::shared_ptr<RobotModel> model, std::optional<ApfParams> params) {
             Controller c;
             c.model = model;
             c.controller = std::make_unique<ApfController>(*c.model, params ? *params : ApfParams{});
             return c;
           }), py::arg("model"), py::arg("params") = std::nullopt, "A controller for the model (kept alive with it); params: ApfParams, default values when None.")
      .def("step", [](Controller& c, const World& w, const py::handle& q_object, const py::handle& goal, bool avoidance) {
             if (w.model->num_positions() != c.model->num_positions() || w.model->num_actuated() != c.model->num_actuated())
               throw ArgumentError("world: its model is not the controller's model");
             const Eigen::VectorXd q = JointVector(*c.model, q_object);
             Eigen::VectorXd q_dot = Eigen::VectorXd::Zero(c.model->num_actuated());
             ApfStepInfo info;
             c.controller->Step(*w.world, q, Vector3FromPython(goal, "goal"), avoidance, q_dot, &info);
             return py::make_tuple(VectorToNumpy(q_dot), info);
           }, py::arg("world"), py::arg("q"), py::arg("goal"), py::arg("avoidance") = true,
           "One control step from the world's last update at q towards the TCP goal p_WGd (m): (q_dot command (num_actuated,), ApfStepInfo).")
      .def("stop_step", [](Controller& c) {
             Eigen::VectorXd q_dot = Eigen::VectorXd::Zero(c.model->num_actuated());
             const bool stopped = c.controller->StopStep(q_dot);
             return py::make_tuple(VectorToNumpy(q_dot), stopped);
           }, "A cycle without trustworthy distances: the command ramps towards zero. Returns (q_dot, stopped).")
      .def("reset", [](Controller& c) { c.controller->Reset(); }, "Forgets the ramp's state.")
      .def_property_readonly("params", [](const Controller& c) { return c.controller->params(); })
      .def("is_end_effector_link", [](const Controller& c, const std::string& link) {
             const int i = c.model->FindLink(link);
             if (i < 0) throw ArgumentError("link '" + link + "': not a link of " + c.model->name());
             return c.controller->is_end_effector_link(i);
           }, py::arg("link"), "True for links at or below the TCP (end-effector avoidance points, eq. 6).");

  py::class_<Sim>(m, "CraneSim", "A simulated hydraulic crane: valve commands through deadband, lag and limits; the grabber a damped pendulum.")
      .def(py::init([](std::shared_ptr<RobotModel> model, const py::handle& q0, std::optional<ActuatorParams> params) {
             Sim s;
             s.model = model;
             s.sim = std::make_unique<CraneSim>(*s.model, JointVector(*s.model, q0), params ? *params : ActuatorParams{});
             return s;
           }), py::arg("model"), py::arg("q0"), py::arg("params") = std::nullopt, "Starts at rest at q0 (passive angles hang plumb).")
      .def("advance", [](Sim& s, const py::handle& u_object, double duration) {
             const Eigen::VectorXd u = VectorFromPython(u_object, "u");
             if (u.size() != s.model->num_actuated() || !u.allFinite())
               throw ArgumentError("u: expected " + std::to_string(s.model->num_actuated()) + " finite joint speeds (model.actuated_names)");
             CG_THROW_UNLESS(duration >= 0 && duration <= 3600, "duration: must be in [0, 3600] s, got ", duration);
             s.sim->Advance(u, duration);
           }, py::arg("u"), py::arg("duration"), "Advances by `duration` s with valve command u (actuated joint speeds, rad/s or m/s).")
      .def_property_readonly("q", [](const Sim& s) { return VectorToNumpy(s.sim->q()); }, "Sensor readings: all joints.")
      .def_property_readonly("q_dot", [](const Sim& s) { return VectorToNumpy(s.sim->q_dot()); }, "Actual actuated joint speeds.")
      .def_property_readonly("time", [](const Sim& s) { return s.sim->time(); }, "s.")
      .def_property_readonly("swing_pitch", [](const Sim& s) { return s.sim->swing_pitch(); }, "rad.")
      .def_property_readonly("swing_roll", [](const Sim& s) { return s.sim->swing_roll(); }, "rad.");

  m.def("simulate", [](const py::handle& scenario_object, std::optional<std::string> backend, bool avoidance, std::optional<bool> safety_layer,
                       bool record) {
          Scenario s = ScenarioFromPython(scenario_object);
          if (safety_layer) s.controller.safety_layer = *safety_layer;
          RunOptions o;
          o.avoidance = avoidance;
          o.backend = backend.value_or("");
          o.record = record;
          RunResult run;
          {
            py::gil_scoped_release release;  // the run takes seconds; let other Python threads go on
            run = RunScenario(s, o);
          }
          return py::make_tuple(Summary(s, run, avoidance), Trajectory(run));
        }, py::arg("scenario"), py::kw_only(), py::arg("backend") = std::nullopt, py::arg("avoidance") = true,
        py::arg("safety_layer") = std::nullopt, py::arg("record") = true,
        R"doc(Runs a scenario (path or Scenario) in closed loop — environment, world, controller, simulated crane,
judge — as `craneguard simulate` does. Returns (summary, trajectory): summary is the dict
`craneguard simulate --json` prints; trajectory a dict of per-cycle arrays (t, goal, q, q_dot,
tcp, judge_clearance, backend_min, query_us, controller_us, swing_rad, damped_points, ee_points,
body_points, pair_distance (cycles × pairs, +inf beyond the margin), pair_names, environment).)doc");
}

}  // namespace

void BindWorld(py::module_& m) {
  BindRulesAndScenario(m);
  BindCollisionWorld(m);
  BindControlAndSim(m);
}

}  // namespace craneguard::python
