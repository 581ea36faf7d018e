#pragma once
/// @file
/// Scene families (scenarios/families/*.yaml): a seeded generator of whole scenarios — obstacles
/// of several kinds, start poses, goals placed beside or behind obstacles, the scanner's pose and
/// defects, and the hydraulics — each drawn from a stated range around one base scenario, so a
/// campaign tests the controller on many different scenes, not one scene jittered.
/// docs/scene_families.md documents every key and its range.

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "craneguard/environment/scene.h"
#include "craneguard/model/robot_model.h"
#include "craneguard/sim/scenario.h"

namespace craneguard {

/// A closed interval a value is drawn from uniformly; lo == hi is a fixed value.
struct DrawRange {
  double lo = 0, hi = 0;
  double Draw(std::mt19937_64& rng) const;
};

/// The kinds of obstacle a family places.
enum class ObstacleKind {
  kBox,       ///< a box standing on the floor, any size and yaw
  kPole,      ///< a tall thin cylinder standing on the floor
  kWall,      ///< a wall standing on the floor, radial to the slew axis, with a gap through it
  kOverhead,  ///< a box held above boom height (a beam, a roof edge): the booms must stay under it
};

struct ObstacleSpec {
  ObstacleKind kind = ObstacleKind::kBox;
  int count_min = 1, count_max = 1;
  DrawRange size_x{0.6, 1.4}, size_y{0.6, 1.4};  ///< m (box, overhead); wall: length, thickness
  DrawRange height{0.8, 2.0};                     ///< m (box, pole, wall); overhead: thickness
  DrawRange yaw_deg{-90, 90};                     ///< box, overhead
  DrawRange radius{0.05, 0.15};                   ///< m, pole
  DrawRange gap{1.0, 1.6};                        ///< m, wall: the opening's width
  DrawRange bottom{2.8, 3.4};                     ///< m, overhead: the underside's height
};

/// People a family sends across the work: each appears at the working area's edge, walks at a
/// drawn speed to a point beyond the first goal (the goal's azimuth ± 15°, `beyond` m farther out
/// than the goal from the slew axis), stands there, and walks on out of the area; its path
/// keeps 0.35 m from every obstacle.
struct PeopleSpec {
  int count_min = 0, count_max = 0;
  DrawRange speed{0.8, 1.6};    ///< m/s, at most a person's 1.6
  DrawRange appear{0, 15};      ///< s, when they step into the area's edge
  DrawRange stand{0, 8};        ///< s, standing beyond the goal
  DrawRange beyond{1.0, 2.0};   ///< m beyond the goal's radius
};

enum class GoalPlacement {
  kBehind,  ///< beyond the first obstacle as seen along the slew from the start
  kBeside,  ///< within `distance` of the first obstacle, on any side
  kAny,     ///< anywhere in the region, clear of every obstacle by distance.lo
};

struct SceneFamily {
  std::string name;
  std::string file;
  Scenario base;  ///< the crane, controller, collision rules and nominal hydraulics
  Scene base_scene;  ///< its ground (the objects named in `ground`), scanner and processing
  /// The base scene's objects every member keeps (its floor or ground); the rest are replaced
  /// by what the family draws.
  std::vector<std::string> ground = {"floor", "ground"};
  uint64_t seed = 1;
  std::string backend;  ///< overrides the base's backend when not empty
  // Where things are drawn: radius from the slew axis (W z axis through the crane's base) and
  // TCP height; obstacles at a slew angle from the start's.
  DrawRange radius{2.6, 4.6}, tcp_height{0.8, 2.2}, obstacle_angle_deg{25, 100};
  DrawRange start_slew_deg{-180, 180};  ///< the start TCP's azimuth about the slew axis
  Aabb working_area;  ///< the members' working area (mapped volume); default the base scene's
  bool random_start = true;
  double start_clearance = 0.5;  ///< m, every link from every obstacle at the start
  std::vector<ObstacleSpec> obstacles;
  int goals_min = 1, goals_max = 1;
  GoalPlacement placement = GoalPlacement::kBehind;
  DrawRange goal_distance{0.6, 1.2};  ///< m, horizontal: goal to the first obstacle's footprint
  double goal_time_limit = 60;        ///< s
  bool return_to_start = false;       ///< a last goal back at the start TCP
  /// false: the base scene's scanner pose; true: on a mast mast_distance behind the slew axis
  /// (away from the work), mast_height up, looking at the work.
  bool scanner_on_mast = false;
  double mast_height = 4.0, mast_distance = 1.0;  ///< m
  Eigen::Vector3d scanner_offset = Eigen::Vector3d(0.5, 0.5, 0.2);  ///< ± m about the base scene's
  double scanner_heading_deg = 15;                                  ///< ± about W z
  DrawRange dropout{0, 0}, outliers{0, 0};
  PeopleSpec people;  ///< none unless the family's `people:` says so (its base needs a live map)
  DrawRange time_constant{0.12, 0.12}, deadband{0.05, 0.05}, pendulum_damping{0.5, 0.5},
      max_acceleration_factor{2.0, 2.0}, command_delay{0.01, 0.01};
  /// `hydraulics.plant_spread`: half-widths of the uncertainty around each member's drawn
  /// hydraulics (the safety filter's model). With any > 0, a member's filter is told the box
  /// [model − w, model + w] (within the valid values) and its simulated crane is drawn uniformly
  /// inside it, from a stream of its own (the layouts stay those drawn without it). All 0: the
  /// plant is the model.
  struct PlantSpread {
    double time_constant = 0, command_delay = 0, deadband = 0, max_acceleration_factor = 0, pendulum_damping = 0;
    bool stated() const { return time_constant > 0 || command_delay > 0 || deadband > 0 || max_acceleration_factor > 0 || pendulum_damping > 0; }
  };
  PlantSpread plant_spread;

  /// Loads and checks a family file. @throws LoadError naming the file and key.
  static SceneFamily Load(const std::string& path);
};

/// One member of a family: its scene and scenario, and what was drawn.
struct FamilyMember {
  Scene scene;
  Scenario scenario;
  int redraws = 0;          ///< layouts rejected before this one (start or goals infeasible)
  std::string description;  ///< one line: obstacles, goals, hydraulics, scan defects
};

/// Member `index` of the family: the same for the same family, seed and index on any machine and
/// in any shard. The start is clear of every obstacle by start_clearance, inside the working area,
/// and every goal is inside the crane's reach and clear of every obstacle by goal_distance.lo
/// (the run still refuses a goal the scan makes unreachable, with its reason).
/// @throws LoadError when no feasible layout is found in 200 draws (the family's ranges are wrong).
FamilyMember DrawFamilyMember(const SceneFamily& family, const RobotModel& model, int index);

/// Whether a scene object is one of the family's ground objects (kept from the base scene).
bool IsGroundObject(const SceneFamily& family, const SceneObject& object);

/// True when the YAML file is a family (its top key is `family:`), not a scenario.
bool IsSceneFamilyFile(const std::string& path);

}  // namespace craneguard
