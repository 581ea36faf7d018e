#pragma once
/// @file
/// Scenarios (scenarios/*.yaml): the crane, its surroundings, the backend, the controller, the
/// actuators and a sequence of TCP goals; and the closed-loop run of one.

#include <limits>
#include <string>
#include <vector>

#include "craneguard/control/actuator_uncertainty.h"
#include "craneguard/control/apf_controller.h"
#include "craneguard/control/guidance.h"
#include "craneguard/distance/backend_config.h"
#include "craneguard/environment/environment.h"
#include "craneguard/sim/crane_sim.h"
#include "craneguard/sim/failure_reason.h"
#include "craneguard/sim/judge.h"
#include "craneguard/sim/live_perception.h"
#include "craneguard/sim/people_separation.h"
#include "craneguard/sim/motion_smoothness.h"
#include "craneguard/world/collision_world.h"

namespace craneguard {

/// Valid ranges of a scenario's values (errors name the key): at most this many goals, each with
/// a time limit in (0, kMaxGoalTimeLimit] s; control_period in [0.001, 0.1] s.
inline constexpr std::size_t kMaxScenarioGoals = 100;
inline constexpr double kMaxGoalTimeLimit = 600.0;
/// The largest base_pose coordinate, m: what a cloud file's coordinates reach (io/local_origin.h).
inline constexpr double kMaxBasePoseCoordinate = 1e8;

struct ScenarioGoal {
  Eigen::Vector3d p_WG = Eigen::Vector3d::Zero();  ///< TCP target in W, m
  double time_limit = 60.0;                        ///< s to reach it
};

struct Scenario {
  std::string name;
  std::string file;
  std::string model;        ///< URDF path (resolved)
  std::string scene;        ///< scene YAML (resolved): the true world, and the scanner
  std::string environment;  ///< optional cloud/OctoMap file used instead of scanning the scene
  /// The crane's frame W in the environment file's frame F (`environment.base_pose`: where the
  /// crane's base stands in a georeferenced site). Everything else in a scenario is in W.
  Eigen::Isometry3d X_FW = Eigen::Isometry3d::Identity();
  EnvironmentCloudSource cloud_source = EnvironmentCloudSource::kFilteredScan;
  bool unknown_space_set = false;  ///< the scenario chose unknown_space (else the scene's, default shadow)
  UnknownSpace unknown_space = UnknownSpace::kShadow;
  /// For a file environment: the scanner's 1σ range noise (m; `environment: {range_noise: …}`),
  /// which its clearance bound then includes. NaN: not stated, the bound leaves it out.
  double range_noise_sigma = std::numeric_limits<double>::quiet_NaN();
  BackendConfig distance;
  CollisionRules collision;
  ApfParams controller;
  GuidanceParams guidance;  ///< the optional `guidance:` section
  /// The optional `perception:` section: scanners on the crane and the live map, where the crane
  /// moves only through space observed free (docs/perception.md). Absent: one scan before the run.
  PerceptionParams perception;
  PeopleParams people;      ///< the optional `people:` section: speed and separation, with a live map
  /// The hydraulics the safety filter predicts with (`actuators:`); the simulated crane's too
  /// unless `plant:` is given.
  ActuatorParams actuators;
  /// How far the real crane's hydraulics may differ from `actuators` (`actuator_uncertainty:`):
  /// the filter keeps d_safe for every plant inside it. Nothing stated: the crane is the model.
  ActuatorUncertainty actuator_uncertainty;
  /// The simulated crane's hydraulics when they differ from the filter's model (`plant:`, each
  /// key not given the model's value); has_plant false: the plant is `actuators`.
  bool has_plant = false;
  ActuatorParams plant;
  /// What the simulator integrates: `plant` when given, else `actuators`.
  const ActuatorParams& Plant() const { return has_plant ? plant : actuators; }
  Eigen::Vector3d start_tcp = Eigen::Vector3d::Zero();
  std::vector<double> start_seed;  ///< optional actuated joint values to start the IK from
  std::vector<ScenarioGoal> goals;
  double control_period = 0.01;  ///< s

  /// Loads and checks every section. @throws LoadError naming the file and key.
  static Scenario Load(const std::string& path);
};

/// How the scenario processes scans (the scene's processing with the scenario's choices).
EnvironmentOptions ScenarioEnvironmentOptions(const Scenario& scenario, const Scene& scene);

/// What the crane knows of its surroundings: the scenario's file, or a simulated scan of the
/// scene — never the scene itself. @throws LoadError.
EnvironmentModel BuildScenarioEnvironment(const Scenario& scenario, const Scene& scene);

/// All joints at the scenario's start: the IK solution for its start TCP from its seed, the
/// grabber hanging plumb. @throws LoadError when the start is out of reach.
Eigen::VectorXd ScenarioStartConfiguration(const Scenario& scenario, const RobotModel& model);

/// The separation a live-map scenario keeps from people (ResolveSeparation with the scenario's
/// merge period, its slowest lidar, control period, stop ramp and actuators).
SeparationTerms ScenarioSeparation(const Scenario& scenario);

struct RunOptions {
  bool avoidance = true;
  bool guidance = true;      ///< false: no guidance above the APF whatever the scenario says
  std::string backend;       ///< overrides the scenario's backend when set
  bool record = true;        ///< keep the per-cycle log
  /// keep the live map's history (RunResult::map_history, the viewer's); the map is the same without
  bool map_history = true;
  const Scene* scene = nullptr;  ///< use this scene instead of loading the scenario's (sweeps)
  /// Use this environment instead of building it (sweeps that vary only the crane): it must be
  /// what BuildScenarioEnvironment gives for the scenario and scene.
  const EnvironmentModel* environment = nullptr;
  /// "host:port" of a collision server serving this scenario: the distances come from it instead
  /// of an in-process world (the controller, simulator and judge stay here).
  std::string server;
  double server_timeout = 0.02;  ///< s per request before the cycle counts as lost_server
  std::string server_key;        ///< this client's key file (required with `server`; the server's config names it)
  /// a scanner client's key file: with a live-map scenario through `server`, the scans are streamed under it
  std::string server_scan_key;
  bool realtime = false;  ///< pace the loop to the control period on the wall clock
};

/// One control cycle of the log.
struct CycleLog {
  double t = 0;
  Eigen::VectorXd q, q_dot;
  Eigen::Vector3d p_WG = Eigen::Vector3d::Zero();
  int goal = 0;
  double judge_clearance = 0;   ///< m, signed: smallest over the simulation steps since the last cycle (< 0: penetration)
  double backend_min = 0;       ///< m, the backend's smallest pair distance (+inf: none in margin)
  double query_us = 0;
  double controller_us = 0;
  ApfStepInfo controller;       ///< what the controller decided
  std::vector<double> pair_distance;  ///< per world pair; +inf when beyond its margin
  /// Per world pair: the closest points on A and B in W (NaN when beyond its margin).
  std::vector<Eigen::Vector3d> pair_p_WCa, pair_p_WCb;
};

struct GoalOutcome {
  bool reached = false;
  double time_s = 0;  ///< from the start of this goal
  GoalSmoothness smoothness;  ///< of the attempt, reached or not
};

struct RunResult {
  std::string backend;
  std::vector<GoalOutcome> goals;
  bool collided = false;               ///< the judge's signed clearance reached zero at some simulation step
  double judge_min_clearance = 0;      ///< m, signed (negative: the deepest penetration)
  JudgeStats judge;                    ///< the strict judge's summary (pairs, times, depth, peaks)
  FailureReason reason = FailureReason::kNone;  ///< why the first missed goal was missed
  /// m, the controller's clearance: the smallest certified clearance lower bound (FilterClearance)
  /// of a pair within its margin over the run.
  double min_backend_clearance = std::numeric_limits<double>::infinity();
  double min_point_distance = std::numeric_limits<double>::infinity();  ///< m, the smallest point distance within a margin
  /// Cycles some link was within its margin of the mapped volume's boundary (the working area's
  /// faces, beyond which nothing was scanned), and the smallest certified clearance to it, m.
  int mapped_boundary_cycles = 0;
  double min_mapped_boundary_clearance = std::numeric_limits<double>::infinity();
  int filter_cycles = 0;               ///< cycles the safety filter changed the command
  int task_altered_cycles = 0;         ///< of them, cycles it had to change the TCP velocity
  int hard_brake_cycles = 0;           ///< cycles relying on braking at the hydraulic limit (TCP acceleration limit broken)
  int safety_stop_cycles = 0;          ///< cycles the filter dropped the task and only backed away
  int margin_brake_cycles = 0;         ///< cycles only the margin's speed bound failed: braked along the backup ramp (SafetyFilterInfo::margin_brake)
  int accel_limit_breaks = 0;          ///< cycles whose commanded TCP acceleration exceeded p_ddot_max
  int accel_governed_cycles = 0;       ///< cycles a smoother admissible command replaced the filter's (within p_ddot_max)
  double peak_commanded_tcp_acceleration = 0;  ///< m/s²
  /// The commanded TCP acceleration |J_G(u − u_last)|/T on every cycle, the stop ramps' too, and
  /// the cycles over p_ddot_max (by more than 1 %) by why. The documented exceptions are the
  /// protective stops: the filter's hard brake and safety stop (braking harder is what keeps the
  /// crane out of d_safe), the stop ramp on untrusted distances and the people separation's stop
  /// (controller.stop_ramp_time, not p_ddot_max, sets their deceleration). Any other cycle over
  /// the limit is counted in `other`: what the controller must not do.
  struct CommandedAcceleration {
    double limit = 0;               ///< m/s², p_ddot_max (0: no limit, nothing counted)
    double peak = 0;                ///< m/s², over every cycle
    double peak_outside_stops = 0;  ///< m/s², over the cycles that are no protective stop
    int hard_brake = 0, safety_stop = 0, stop_ramp = 0, protective_stop = 0;  ///< the exceptions, cycles
    int other = 0;                  ///< cycles over the limit on no protective stop
    int exceptions() const { return hard_brake + safety_stop + stop_ramp + protective_stop; }
  };
  CommandedAcceleration commanded_acceleration;
  double path_length = 0;              ///< m of TCP travel
  int cycles = 0;
  std::vector<double> query_us, controller_us;
  std::vector<std::string> pair_names;
  std::vector<WatchedPair> pairs;      ///< the world's pairs (links, margins), in pair_names' order
  std::vector<CycleLog> log;
  EnvironmentModel environment;        ///< what the backend saw
  std::string failure;                 ///< why a goal was missed, when one was
  bool stalled = false;                ///< a missed goal with the TCP at rest (any reason but too slow / oscillating)
  int stop_cycles = 0;                 ///< cycles the controller ramped down for untrusted data
  uint32_t stop_flags = 0;             ///< protocol::SafetyFlag bits seen in those cycles
  std::vector<GuidanceEvent> guidance_events;  ///< every plan guidance made or refused, in time order
  GoalSmoothness smoothness;           ///< the goals' smoothness combined (CombineSmoothness)
  PerceptionStats perception;          ///< with a `perception:` section: the live map's merges and counts
  std::vector<MapInterval> map_history;  ///< with a `perception:` section: the live map over time (the viewer's)

  /// Speed and separation (with a live map and `people.enabled`): the terms, the protective stops
  /// it made (each a start time, the distance and the link that caused it) and their cycles.
  bool separation_kept = false;        ///< the monitor ran
  SeparationTerms separation;
  struct ProtectiveStop {
    double t = 0;                      ///< s, when it began
    double distance = 0;               ///< m, from the link's box to the cell
    std::string link;
    /// why the cell could hold a person: unobserved space wide enough to hide one (true), or
    /// something arrived where a scan had seen it empty (false)
    bool hidden = false;
    Eigen::Vector3d cell_W = Eigen::Vector3d::Zero();
    double duration = 0;               ///< s, until the crane moved again (to the end of the goal if it did not)
  };
  std::vector<ProtectiveStop> protective_stops;
  /// Joints that arrived at an end stop faster than the cushioning is for (CraneSim): a failure.
  CraneSim::EndStopImpacts end_stops;
  std::string end_stop_joint;  ///< the joint of the worst, when any
  int protective_stop_cycles = 0;
};

/// Builds the environment (scan or file), the world, the controller and the simulator, and runs
/// the goals in order. Not real-time as a whole; the loop inside calls only RT-safe steps.
RunResult RunScenario(const Scenario& scenario, const RunOptions& options);

}  // namespace craneguard
