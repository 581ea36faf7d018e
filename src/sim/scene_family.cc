#include "craneguard/sim/scene_family.h"

#include "craneguard/environment/moving_body.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/geometry/triangle_mesh.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/sim/judge.h"

namespace craneguard {
namespace {

using internal::YamlReader;

constexpr int kMaxDraws = 200;
constexpr double kDeg = M_PI / 180.0;

// A range key: [lo, hi] or one number; both inside [min, max].
DrawRange ReadRange(const YamlReader& r, const std::string& key, DrawRange fallback, double min, double max) {
  if (!r.Has(key)) return fallback;
  DrawRange d;
  const YAML::Node& n = r.node()[key];
  try {
    if (n.IsSequence()) {
      if (n.size() != 2) throw LoadError(r.Where(key), "expected [lo, hi] or one number");
      d.lo = n[0].as<double>();
      d.hi = n[1].as<double>();
    } else {
      d.lo = d.hi = n.as<double>();
    }
  } catch (const YAML::Exception&) {
    throw LoadError(r.Where(key), "expected [lo, hi] or one number");
  }
  if (!(std::isfinite(d.lo) && std::isfinite(d.hi) && d.lo <= d.hi))
    throw LoadError(r.Where(key), "expected finite lo ≤ hi");
  if (d.lo < min || d.hi > max) {
    std::ostringstream s;
    s << "must lie in [" << min << ", " << max << "]";
    throw LoadError(r.Where(key), s.str());
  }
  return d;
}

void ReadCount(const YamlReader& r, const std::string& key, int* lo, int* hi, int max) {
  const DrawRange d = ReadRange(r, key, {static_cast<double>(*lo), static_cast<double>(*hi)}, 0, max);
  if (d.lo != std::floor(d.lo) || d.hi != std::floor(d.hi)) throw LoadError(r.Where(key), "expected whole numbers");
  *lo = static_cast<int>(d.lo);
  *hi = static_cast<int>(d.hi);
}

int DrawCount(int lo, int hi, std::mt19937_64& rng) { return std::uniform_int_distribution<int>(lo, hi)(rng); }

ObstacleSpec ReadObstacle(const YamlReader& r) {
  ObstacleSpec o;
  const std::string kind = r.String("kind");
  if (kind == "box") {
    o.kind = ObstacleKind::kBox;
    r.CheckKeys({"kind", "count", "size_x", "size_y", "height", "yaw_deg"});
  } else if (kind == "pole") {
    o.kind = ObstacleKind::kPole;
    o.height = {2.5, 5.0};
    r.CheckKeys({"kind", "count", "radius", "height"});
  } else if (kind == "wall") {
    o.kind = ObstacleKind::kWall;
    o.size_x = {4.0, 6.0};
    o.size_y = {0.2, 0.3};
    o.height = {1.2, 2.0};
    r.CheckKeys({"kind", "count", "length", "thickness", "height", "gap"});
  } else if (kind == "overhead") {
    o.kind = ObstacleKind::kOverhead;
    o.size_x = {1.5, 3.0};
    o.size_y = {0.3, 0.8};
    o.height = {0.2, 0.4};
    r.CheckKeys({"kind", "count", "size_x", "size_y", "thickness", "bottom", "yaw_deg"});
  } else {
    throw LoadError(r.Where("kind"), "unknown obstacle kind '" + kind + "' (expected box, pole, wall or overhead)");
  }
  ReadCount(r, "count", &o.count_min, &o.count_max, 10);
  o.size_x = ReadRange(r, o.kind == ObstacleKind::kWall ? "length" : "size_x", o.size_x, 0.05, 20);
  o.size_y = ReadRange(r, o.kind == ObstacleKind::kWall ? "thickness" : "size_y", o.size_y, 0.05, 20);
  o.height = ReadRange(r, o.kind == ObstacleKind::kOverhead ? "thickness" : "height", o.height, 0.05, 10);
  o.yaw_deg = ReadRange(r, "yaw_deg", o.yaw_deg, -180, 180);
  o.radius = ReadRange(r, "radius", o.radius, 0.01, 2);
  o.gap = ReadRange(r, "gap", o.gap, 0.3, 10);
  o.bottom = ReadRange(r, "bottom", o.bottom, 0.5, 20);
  if (o.kind == ObstacleKind::kWall && o.gap.hi >= o.size_x.lo) throw LoadError(r.Where("gap"), "must be narrower than the wall's length");
  return o;
}

// What the generator knows of a placed obstacle: an oriented box (a pole's is its square).
struct Footprint {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  Eigen::Vector2d half = Eigen::Vector2d::Zero();
  double yaw = 0, zmin = 0, zmax = 0;
  bool overhead = false;

  // Horizontal distance from p to the footprint, 0 inside.
  double Horizontal(const Eigen::Vector3d& p) const {
    const Eigen::Vector2d d = Eigen::Rotation2Dd(-yaw) * (p.head<2>() - c);
    return (d.cwiseAbs() - half).cwiseMax(0.0).norm();
  }
  // 3D distance from p to the box, 0 inside.
  double Spatial(const Eigen::Vector3d& p) const {
    const double h = Horizontal(p), v = std::max({zmin - p.z(), p.z() - zmax, 0.0});
    return std::hypot(h, v);
  }
  // What a hanging load at TCP p clears: overhead objects in 3D, standing ones by footprint.
  double From(const Eigen::Vector3d& p) const { return overhead ? Spatial(p) : Horizontal(p); }
};

void AddBox(Scene* scene, std::vector<Footprint>* prints, const std::string& name, const Eigen::Vector2d& c, double yaw,
            const Eigen::Vector3d& size, double zmin, bool overhead) {
  SceneObject o;
  o.name = name;
  o.type = "box";
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  X_WO.translation() = Eigen::Vector3d(c.x(), c.y(), zmin + 0.5 * size.z());
  X_WO.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  o.mesh_W.Append(MakeBoxMesh(size), X_WO);
  scene->objects.push_back(std::move(o));
  prints->push_back({c, 0.5 * size.head<2>(), yaw, zmin, zmin + size.z(), overhead});
}

Eigen::Vector2d Polar(double r, double theta, const Eigen::Vector2d& axis) { return axis + r * Eigen::Vector2d(std::cos(theta), std::sin(theta)); }

// Every vertex of every link's mesh inside the working area shrunk by `inset` (the base excepted:
// it stands on the floor).
bool LinksInside(const RobotModel& model, const KinematicsData& kin, const Aabb& area, double inset) {
  const Eigen::Vector3d lo = area.min + Eigen::Vector3d::Constant(inset), hi = area.max - Eigen::Vector3d::Constant(inset);
  for (int l = 0; l < model.num_links(); ++l) {
    if (l == model.root_link() || model.link(l).collision_mesh.empty()) continue;
    const Eigen::Matrix3Xd v = kin.X_WL[static_cast<std::size_t>(l)] * model.link(l).collision_mesh.vertices;
    for (Eigen::Index i = 0; i < v.cols(); ++i)
      if ((v.col(i).array() < lo.array()).any() || (v.col(i).array() > hi.array()).any()) return false;
  }
  return true;
}

const char* KindName(ObstacleKind k) {
  switch (k) {
    case ObstacleKind::kBox: return "box";
    case ObstacleKind::kPole: return "pole";
    case ObstacleKind::kWall: return "wall";
    case ObstacleKind::kOverhead: return "overhead";
  }
  return "?";
}

// The lowest point of any link's surface points at the poses in kin, m (W z).
double LowestLinkPoint(const RobotModel& model, const KinematicsData& kin, const std::vector<Eigen::Matrix3Xd>& link_points_L) {
  double lowest = std::numeric_limits<double>::infinity();
  for (int l = 0; l < model.num_links(); ++l) {
    const Eigen::Matrix3Xd& P = link_points_L[static_cast<std::size_t>(l)];
    if (P.cols() == 0) continue;
    lowest = std::min(lowest, (kin.X_WL[static_cast<std::size_t>(l)] * P).row(2).minCoeff());
  }
  return lowest;
}

}  // namespace

double DrawRange::Draw(std::mt19937_64& rng) const {
  return lo == hi ? lo : std::uniform_real_distribution<double>(lo, hi)(rng);
}

bool IsGroundObject(const SceneFamily& family, const SceneObject& object) {
  return std::find(family.ground.begin(), family.ground.end(), object.name) != family.ground.end();
}

bool IsSceneFamilyFile(const std::string& path) {
  try {
    const YAML::Node n = YAML::Load(internal::ReadInputFile(path, internal::kMaxYamlBytes, "a scenario (.yaml)"));
    return n.IsMap() && n["family"];
  } catch (const YAML::Exception&) {
    return false;  // the scenario loader reports the file's own error
  }
}

SceneFamily SceneFamily::Load(const std::string& path) {
  const auto root = YamlReader::LoadFile(path);
  root.CheckKeys({"family"});
  const auto r = root.Child("family");
  r.CheckKeys({"name", "base", "backend", "seed", "ground", "region", "start", "obstacles", "goals", "scanner", "processing", "hydraulics", "people"});
  SceneFamily f;
  f.file = path;
  f.name = r.String("name");
  // The name is a folder (campaign --only K -o DIR writes DIR/NAME), a CSV field and a table
  // row: 'a/../../x' wrote outside DIR, and a quote or '|' broke the CSV or the table.
  const bool plain = !f.name.empty() && f.name.size() <= 64 && f.name.front() != '.' &&
                     std::all_of(f.name.begin(), f.name.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'; });
  if (!plain)
    throw LoadError(r.Where("name"), "'" + f.name + "' is not a plain name: 1 to 64 letters, digits, '_', '-' or '.', not starting with '.'");
  const std::string base = r.ResolvePath(r.String("base"));
  try {
    // A family as the base (itself too) read as a scenario said only "family: unknown key".
    if (IsSceneFamilyFile(base)) throw LoadError(base, "is a scene family; a family's base is a scenario (scenarios/*.yaml)");
    f.base = Scenario::Load(base);
    f.base_scene = LoadScene(f.base.scene);
  } catch (const LoadError& e) {
    throw LoadError(r.Where("base"), e.what());
  }
  f.backend = r.String("backend", "");
  if (r.Has("ground")) {
    const auto list = r.Child("ground");
    if (!list.IsSequence() || list.size() == 0) throw LoadError(list.Where(), "expected a list of the base scene's object names");
    f.ground.clear();
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (!list[i].node().IsScalar()) throw LoadError(list[i].Where(), "expected an object name");
      f.ground.push_back(list[i].node().as<std::string>());
    }
  }
  {
    bool found = false;
    for (const SceneObject& o : f.base_scene.objects) found = found || IsGroundObject(f, o);
    if (!found) throw LoadError(r.Where("ground"), "no object of the base scene " + f.base.scene + " is named as ground (floor, ground by default)");
  }
  f.seed = static_cast<uint64_t>(r.Int("seed", 1, 0, 1 << 30));
  if (r.Has("region")) {
    const auto g = r.Child("region");
    g.CheckKeys({"radius", "tcp_height", "start_slew_deg", "obstacle_angle_deg", "working_area"});
    f.radius = ReadRange(g, "radius", f.radius, 0.5, 50);
    f.tcp_height = ReadRange(g, "tcp_height", f.tcp_height, 0, 30);
    f.obstacle_angle_deg = ReadRange(g, "obstacle_angle_deg", f.obstacle_angle_deg, 0, 180);
    f.start_slew_deg = ReadRange(g, "start_slew_deg", f.start_slew_deg, -360, 360);
  }
  f.working_area = f.base_scene.processing.working_area;
  if (r.Has("region") && r.Child("region").Has("working_area")) {
    const auto w = r.Child("region").Child("working_area");
    w.CheckKeys({"min", "max"});
    f.working_area = Aabb{w.Vector3("min"), w.Vector3("max")};
    if (!((f.working_area.max - f.working_area.min).array() > 0.5).all() || !f.working_area.min.allFinite() || !f.working_area.max.allFinite())
      throw LoadError(w.Where(), "max must exceed min by more than 0.5 m on every axis");
  }
  if (r.Has("start")) {
    const auto s = r.Child("start");
    s.CheckKeys({"random", "clearance"});
    f.random_start = s.Bool("random", f.random_start);
    f.start_clearance = s.Double("clearance", f.start_clearance, 0, 5, "m");
  }
  const auto obstacles = r.Child("obstacles");
  if (!obstacles.IsSequence() || obstacles.size() == 0 || obstacles.size() > 8)
    throw LoadError(obstacles.Where(), "expected a list of 1 to 8 obstacle kinds");
  for (std::size_t i = 0; i < obstacles.size(); ++i) f.obstacles.push_back(ReadObstacle(obstacles[i]));
  if (f.obstacles.front().count_min < 1) throw LoadError(obstacles[0].Where("count"), "the first obstacle kind places at least one (goals are placed by it)");
  if (r.Has("goals")) {
    const auto g = r.Child("goals");
    g.CheckKeys({"count", "placement", "distance", "time_limit", "return_to_start"});
    ReadCount(g, "count", &f.goals_min, &f.goals_max, 10);
    if (f.goals_min < 1) throw LoadError(g.Where("count"), "at least one goal");
    const std::string p = g.String("placement", "behind");
    if (p == "behind") f.placement = GoalPlacement::kBehind;
    else if (p == "beside") f.placement = GoalPlacement::kBeside;
    else if (p == "any") f.placement = GoalPlacement::kAny;
    else throw LoadError(g.Where("placement"), "must be behind, beside or any, got '" + p + "'");
    f.goal_distance = ReadRange(g, "distance", f.goal_distance, 0.1, 20);
    f.goal_time_limit = g.Double("time_limit", f.goal_time_limit, 1, kMaxGoalTimeLimit, "s");
    f.return_to_start = g.Bool("return_to_start", f.return_to_start);
  }
  if (r.Has("people")) {
    const auto p = r.Child("people");
    p.CheckKeys({"count", "speed", "appear", "stand", "beyond"});
    ReadCount(p, "count", &f.people.count_min, &f.people.count_max, 8);
    f.people.speed = ReadRange(p, "speed", f.people.speed, 0.1, MaxSpeed(MovingKind::kPerson));
    f.people.appear = ReadRange(p, "appear", f.people.appear, 0, 1e4);
    f.people.stand = ReadRange(p, "stand", f.people.stand, 0, 1e4);
    f.people.beyond = ReadRange(p, "beyond", f.people.beyond, 0, 20);
    if (f.people.count_max > 0 && (!f.base.perception.enabled || f.base.perception.scanners.empty()))
      throw LoadError(p.Where(), "people are seen only by a live map: the base scenario needs a perception section with scanners");
  }
  if (r.Has("scanner")) {
    const auto s = r.Child("scanner");
    s.CheckKeys({"mount", "mast_height", "mast_distance", "offset", "heading_deg", "dropout", "outliers"});
    const std::string mount = s.String("mount", "scene");
    if (mount != "scene" && mount != "mast") throw LoadError(s.Where("mount"), "must be scene or mast, got '" + mount + "'");
    f.scanner_on_mast = mount == "mast";
    f.mast_height = s.Double("mast_height", f.mast_height, 0.5, 30, "m");
    f.mast_distance = s.Double("mast_distance", f.mast_distance, 0, 30, "m");
    f.scanner_offset = s.Vector3("offset", f.scanner_offset);
    if (!((f.scanner_offset.array() >= 0).all() && (f.scanner_offset.array() <= 10).all()))
      throw LoadError(s.Where("offset"), "each component must lie in [0, 10] m");
    f.scanner_heading_deg = s.Double("heading_deg", f.scanner_heading_deg, 0, 180, "deg");
    f.dropout = ReadRange(s, "dropout", f.dropout, 0, 0.5);
    f.outliers = ReadRange(s, "outliers", f.outliers, 0, 0.1);
  }
  if (r.Has("processing")) {
    // The members' scan filtering where it differs from the base scene's (a scanner with
    // spurious echoes wants the isolated-return filter).
    const auto p = r.Child("processing");
    p.CheckKeys({"outlier_radius", "outlier_min_neighbours"});
    f.base_scene.processing.outlier_radius = p.Double("outlier_radius", f.base_scene.processing.outlier_radius, 0, 1, "m");
    f.base_scene.processing.outlier_min_neighbours =
        p.Int("outlier_min_neighbours", f.base_scene.processing.outlier_min_neighbours, 1, 100);
  }
  if (r.Has("hydraulics")) {
    const auto h = r.Child("hydraulics");
    h.CheckKeys({"time_constant", "deadband", "pendulum_damping", "max_acceleration_factor", "command_delay", "plant_spread"});
    const ActuatorParams& a = f.base.actuators;
    // From the plant's 1 ms step: every value a member may draw must be one the actuator model
    // takes (its time constant is (0, 5] s; a lag shorter than the step is not resolved).
    f.time_constant = ReadRange(h, "time_constant", {a.time_constant, a.time_constant}, 0.001, 1.0);
    f.deadband = ReadRange(h, "deadband", {a.deadband, a.deadband}, 0.0, 0.3);
    f.pendulum_damping = ReadRange(h, "pendulum_damping", {a.pendulum_damping, a.pendulum_damping}, 0.0, 2.0);
    f.max_acceleration_factor = ReadRange(h, "max_acceleration_factor", {a.max_acceleration_factor, a.max_acceleration_factor}, 0.5, 20);
    f.command_delay = ReadRange(h, "command_delay", {a.command_delay, a.command_delay}, 0.0, 0.2);
    if (h.Has("plant_spread")) {
      const auto w = h.Child("plant_spread");
      w.CheckKeys({"time_constant", "command_delay", "deadband", "max_acceleration_factor", "pendulum_damping"});
      f.plant_spread.time_constant = w.Double("time_constant", 0, 0, 0.5, "s");
      f.plant_spread.command_delay = w.Double("command_delay", 0, 0, 0.1, "s");
      f.plant_spread.deadband = w.Double("deadband", 0, 0, 0.2);
      f.plant_spread.max_acceleration_factor = w.Double("max_acceleration_factor", 0, 0, 10, "1/s");
      f.plant_spread.pendulum_damping = w.Double("pendulum_damping", 0, 0, 1);
    }
  } else {
    const ActuatorParams& a = f.base.actuators;
    f.time_constant = {a.time_constant, a.time_constant};
    f.deadband = {a.deadband, a.deadband};
    f.pendulum_damping = {a.pendulum_damping, a.pendulum_damping};
    f.max_acceleration_factor = {a.max_acceleration_factor, a.max_acceleration_factor};
    f.command_delay = {a.command_delay, a.command_delay};
  }
  return f;
}

namespace {

// The filter's uncertainty around the member's model (the half-widths, within the values the
// family may draw) and the plant inside it, from the member's own plant stream.
void DrawPlant(const SceneFamily& f, int index, Scenario* s) {
  uint32_t name_hash = 2166136261u;
  for (const char c : f.name) name_hash = (name_hash ^ static_cast<uint8_t>(c)) * 16777619u;
  std::seed_seq seq{static_cast<uint32_t>(f.seed), static_cast<uint32_t>(f.seed >> 32), static_cast<uint32_t>(index), name_hash, 0x706c616eu};
  std::mt19937_64 rng(seq);
  const ActuatorParams& a = s->actuators;
  ActuatorUncertainty& u = s->actuator_uncertainty;
  u = ActuatorUncertainty{};
  ActuatorParams plant = a;
  auto spread = [&rng](double model, double half_width, double lo, double hi, ParamRange* range, double* value) {
    if (!(half_width > 0)) return;
    *range = ParamRange{std::max(lo, model - half_width), std::min(hi, model + half_width)};
    *value = DrawRange{range->lo, range->hi}.Draw(rng);
  };
  const SceneFamily::PlantSpread& w = f.plant_spread;
  spread(a.time_constant, w.time_constant, 0.001, 1.0, &u.time_constant, &plant.time_constant);
  spread(a.command_delay, w.command_delay, 0.0, 0.2, &u.command_delay, &plant.command_delay);
  spread(a.deadband, w.deadband, 0.0, 0.3, &u.deadband, &plant.deadband);
  spread(a.max_acceleration_factor, w.max_acceleration_factor, 0.5, 20, &u.max_acceleration_factor, &plant.max_acceleration_factor);
  spread(a.pendulum_damping, w.pendulum_damping, 0.0, 2.0, &u.pendulum_damping, &plant.pendulum_damping);
  plant.driver_deadband = a.deadband;  // the valve driver is set up for the model's deadband
  s->plant = plant;
  s->has_plant = true;
}

}  // namespace

FamilyMember DrawFamilyMember(const SceneFamily& f, const RobotModel& model, int index) {
  // Member i's own stream: the same wherever and in whatever order members are drawn.
  // The family's name is in it too, so two families with one seed do not draw alike.
  uint32_t name_hash = 2166136261u;  // FNV-1a: stable across platforms, unlike std::hash
  for (const char c : f.name) name_hash = (name_hash ^ static_cast<uint8_t>(c)) * 16777619u;
  std::seed_seq seq{static_cast<uint32_t>(f.seed), static_cast<uint32_t>(f.seed >> 32), static_cast<uint32_t>(index), name_hash};
  std::mt19937_64 rng(seq);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Aabb& area = f.working_area;

  KinematicsData kin(model);
  Eigen::VectorXd q_zero = Eigen::VectorXd::Zero(model.num_positions());
  ComputeForwardKinematics(model, q_zero, &kin);
  const Eigen::Vector2d axis = kin.X_WL[static_cast<std::size_t>(model.root_link())].translation().head<2>();
  const Eigen::VectorXd lower = model.lower_limits(), upper = model.upper_limits();

  // Each link's surface as points (vertices and samples): the cheap test of a start's clearance
  // before the judge's exact one. Long booms have few vertices, so vertices alone would miss a
  // corner near a face.
  std::vector<Eigen::Matrix3Xd> link_points_L(static_cast<std::size_t>(model.num_links()));
  for (int l = 0; l < model.num_links(); ++l) {
    const TriangleMesh& mesh = model.link(l).collision_mesh;
    if (l == model.root_link() || mesh.empty()) continue;
    SamplerOptions o;
    o.num_points = 400;
    const Eigen::Matrix3Xf sampled = SampleSurface(mesh, o).cloud.points;
    Eigen::Matrix3Xd& P = link_points_L[static_cast<std::size_t>(l)];
    P.resize(3, mesh.vertices.cols() + sampled.cols());
    P << mesh.vertices, sampled.cast<double>();
  }
  constexpr double kSampleSlack = 0.1;  // m: the samples are this dense on every bundled link
  // A goal's lowest link point (the hanging load's) stays this far above d_safe over the floor,
  // so the floor's scanned points and the clouds' sampling do not make the goal unreachable.
  constexpr double kGoalFloorSlack = 0.15;
  double floor_top = -std::numeric_limits<double>::infinity();
  for (const SceneObject& o : f.base_scene.objects)
    if (IsGroundObject(f, o) && o.mesh_W.vertices.cols() > 0) floor_top = std::max(floor_top, o.mesh_W.vertices.row(2).maxCoeff());

  FamilyMember m;
  std::map<std::string, int> rejected;  // why draws failed, for the error
  auto reject = [&](const char* why) { ++rejected[why]; };
  for (int draw = 0; draw < kMaxDraws; ++draw, ++m.redraws) {
    Scenario s = f.base;
    if (!f.backend.empty() && f.backend != s.distance.backend) {
      s.distance.backend = f.backend;
      s.distance.options.clear();
    }
    s.name = f.name;
    Scene scene = f.base_scene;
    scene.name = f.name;
    scene.processing.working_area = f.working_area;
    scene.objects.erase(std::remove_if(scene.objects.begin(), scene.objects.end(), [&](const SceneObject& o) { return !IsGroundObject(f, o); }),
                        scene.objects.end());

    // The start: a TCP drawn in the region, reached from joints drawn within their limits (10 %
    // inside each end), so the configuration (elbow, telescope) varies too; the grabber plumb.
    Eigen::VectorXd q0 = ScenarioStartConfiguration(s, model);
    if (f.random_start) {
      for (const Joint& j : model.joints()) {
        if (j.actuated_index < 0) continue;
        const double lo = std::isfinite(j.lower) ? j.lower : -M_PI, hi = std::isfinite(j.upper) ? j.upper : M_PI;
        q0[j.q_index] = lo + (0.1 + 0.8 * unit(rng)) * (hi - lo);
      }
      const Eigen::Vector2d xy = Polar(f.radius.Draw(rng), f.start_slew_deg.Draw(rng) * kDeg, axis);
      if (SolveTcpPosition(model, Eigen::Vector3d(xy.x(), xy.y(), f.tcp_height.Draw(rng)), &q0) > 0.01) {
        reject("start out of reach");
        continue;
      }
      SetPlumbPassiveAngles(model, &q0);
    }
    ComputeForwardKinematics(model, q0, &kin);
    const Eigen::Vector3d p_start = TcpPosition(model, kin);
    if (!LinksInside(model, kin, area, 0.05)) {
      reject("start links outside the working area");
      continue;
    }
    const double theta_start = std::atan2(p_start.y() - axis.y(), p_start.x() - axis.x());
    const double side = unit(rng) < 0.5 ? -1.0 : 1.0;  // which way the crane slews to its goals

    // The obstacles, each at a slew angle beyond the start.
    std::vector<Footprint> prints;
    std::ostringstream what;
    int n = 0;
    for (const ObstacleSpec& spec : f.obstacles) {
      const int count = DrawCount(spec.count_min, spec.count_max, rng);
      for (int k = 0; k < count; ++k, ++n) {
        const double theta = theta_start + side * f.obstacle_angle_deg.Draw(rng) * kDeg;
        const double r = f.radius.Draw(rng);
        const Eigen::Vector2d c = Polar(r, theta, axis);
        const std::string name = std::string(KindName(spec.kind)) + std::to_string(n);
        if (spec.kind == ObstacleKind::kBox) {
          const Eigen::Vector3d size(spec.size_x.Draw(rng), spec.size_y.Draw(rng), spec.height.Draw(rng));
          const double yaw = spec.yaw_deg.Draw(rng) * kDeg;
          AddBox(&scene, &prints, name, c, yaw, size, 0.0, false);
          what << " " << name << " " << size.x() << "x" << size.y() << "x" << size.z() << "@(" << c.x() << "," << c.y() << ")";
        } else if (spec.kind == ObstacleKind::kPole) {
          const double radius = spec.radius.Draw(rng), height = spec.height.Draw(rng);
          SceneObject o;
          o.name = name;
          o.type = "cylinder";
          Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
          X_WO.translation() = Eigen::Vector3d(c.x(), c.y(), 0.5 * height);
          o.mesh_W.Append(MakeCylinderMesh(radius, height, 24), X_WO);
          scene.objects.push_back(std::move(o));
          prints.push_back({c, Eigen::Vector2d::Constant(radius), 0.0, 0.0, height, false});
          what << " " << name << " r" << radius << " h" << height;
        } else if (spec.kind == ObstacleKind::kWall) {
          // Radial, so the slew must cross it: through the gap (at a radius within reach) or over.
          const double length = spec.size_x.Draw(rng), thick = spec.size_y.Draw(rng), height = spec.height.Draw(rng);
          const double gap = spec.gap.Draw(rng);
          const double r_gap = f.radius.lo + unit(rng) * (f.radius.hi - f.radius.lo);
          const double r_in = std::max(0.5, r_gap - unit(rng) * (length - gap));
          const double r_out = r_in + length;
          const double a = r_gap - 0.5 * gap, b = r_gap + 0.5 * gap;
          if (a - r_in > 0.05)
            AddBox(&scene, &prints, name + "a", Polar(0.5 * (r_in + a), theta, axis), theta, Eigen::Vector3d(a - r_in, thick, height), 0.0, false);
          if (r_out - b > 0.05)
            AddBox(&scene, &prints, name + "b", Polar(0.5 * (b + r_out), theta, axis), theta, Eigen::Vector3d(r_out - b, thick, height), 0.0, false);
          what << " " << name << " h" << height << " gap " << gap << "@" << r_gap;
        } else {
          const Eigen::Vector3d size(spec.size_x.Draw(rng), spec.size_y.Draw(rng), spec.height.Draw(rng));
          const double yaw = spec.yaw_deg.Draw(rng) * kDeg, bottom = spec.bottom.Draw(rng);
          AddBox(&scene, &prints, name, c, yaw, size, bottom, true);
          what << " " << name << " at " << bottom << " m";
        }
      }
    }
    if (prints.empty()) continue;
    const Footprint& main = prints.front();
    const double theta_main = std::atan2(main.c.y() - axis.y(), main.c.x() - axis.x());
    auto clear_of_all = [&](const Eigen::Vector3d& p, double d) {
      for (const Footprint& fp : prints)
        if (fp.From(p) < d) return false;
      return true;
    };
    if (!clear_of_all(p_start, f.start_clearance)) {
      reject("start TCP near an obstacle");
      continue;
    }

    // The scanner: moved and turned about the base scene's, clear of every obstacle.
    const Eigen::Vector3d offset(f.scanner_offset.x() * (2 * unit(rng) - 1), f.scanner_offset.y() * (2 * unit(rng) - 1),
                                 f.scanner_offset.z() * (2 * unit(rng) - 1));
    if (f.scanner_on_mast) {
      // On a mast behind the slew axis, looking over the crane at the work: from there the
      // obstacles' shadows fall away from the crane, radially, not over the goals beside them.
      const double theta_work = theta_start + side * 0.5 * (f.obstacle_angle_deg.lo + f.obstacle_angle_deg.hi) * kDeg;
      const Eigen::Vector2d xy = Polar(-f.mast_distance, theta_work, axis);
      scene.scanner.X_WS = Eigen::Isometry3d::Identity();
      scene.scanner.X_WS.translation() = Eigen::Vector3d(xy.x(), xy.y(), f.mast_height);
      scene.scanner.X_WS.linear() = Eigen::AngleAxisd(theta_work, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    }
    scene.scanner.X_WS.translation() += offset;
    scene.scanner.X_WS.linear() = Eigen::AngleAxisd(f.scanner_heading_deg * (2 * unit(rng) - 1) * kDeg, Eigen::Vector3d::UnitZ()) *
                                  scene.scanner.X_WS.linear();
    scene.scanner.seed = f.seed * 1000003u + static_cast<uint64_t>(index);
    scene.scanner.dropout_probability = f.dropout.Draw(rng);
    scene.scanner.outlier_probability = f.outliers.Draw(rng);
    if (!clear_of_all(scene.scanner.X_WS.translation(), 0.5)) {
      reject("scanner near an obstacle");
      continue;
    }

    // The hydraulics.
    s.actuators.time_constant = f.time_constant.Draw(rng);
    s.actuators.deadband = f.deadband.Draw(rng);
    s.actuators.pendulum_damping = f.pendulum_damping.Draw(rng);
    s.actuators.max_acceleration_factor = f.max_acceleration_factor.Draw(rng);
    s.actuators.command_delay = f.command_delay.Draw(rng);
    if (f.plant_spread.stated()) DrawPlant(f, index, &s);

    // The start's links clear of every obstacle (surface points against the obstacles' boxes:
    // cheap, and the judge below checks the surfaces). kin still holds the start's poses.
    {
      double nearest = std::numeric_limits<double>::infinity();
      for (int l = 0; l < model.num_links(); ++l) {
        if (link_points_L[static_cast<std::size_t>(l)].size() == 0) continue;
        const Eigen::Matrix3Xd v = kin.X_WL[static_cast<std::size_t>(l)] * link_points_L[static_cast<std::size_t>(l)];
        for (const Footprint& fp : prints)
          for (Eigen::Index i = 0; i < v.cols(); ++i) nearest = std::min(nearest, fp.Spatial(v.col(i)));
      }
      if (!(nearest >= f.start_clearance + kSampleSlack)) {
        reject("start links near an obstacle");
        continue;
      }
    }
    s.start_tcp = p_start;
    s.start_seed.clear();
    for (const Joint& j : model.joints())
      if (j.actuated_index >= 0) {
        if (static_cast<int>(s.start_seed.size()) <= j.actuated_index) s.start_seed.resize(static_cast<std::size_t>(j.actuated_index) + 1);
        s.start_seed[static_cast<std::size_t>(j.actuated_index)] = q0[j.q_index];
      }

    // The goals, placed by the first obstacle; each reachable from the last.
    s.goals.clear();
    const int goals = DrawCount(f.goals_min, f.goals_max, rng);
    Eigen::VectorXd q = q0;
    bool placed = true;
    for (int g = 0; g < goals && placed; ++g) {
      placed = false;
      for (int attempt = 0; attempt < 400 && !placed; ++attempt) {
        const double offset_main = std::remainder(theta_main - theta_start, 2 * M_PI) * side;  // > 0
        double theta = 0;
        if (f.placement == GoalPlacement::kBehind) theta = theta_start + side * (offset_main + (0.05 + unit(rng)) * 60 * kDeg);
        else if (f.placement == GoalPlacement::kBeside) theta = theta_main + (2 * unit(rng) - 1) * 60 * kDeg;
        else theta = theta_start + side * unit(rng) * 180 * kDeg;
        const Eigen::Vector2d xy = Polar(f.radius.Draw(rng), theta, axis);
        const Eigen::Vector3d p(xy.x(), xy.y(), f.tcp_height.Draw(rng));
        if (!clear_of_all(p, f.goal_distance.lo)) {
          reject("goal candidate near an obstacle");
          continue;
        }
        if (f.placement != GoalPlacement::kAny && main.From(p) > f.goal_distance.hi) {
          reject("goal candidate far from the first obstacle");
          continue;
        }
        if ((p - (s.goals.empty() ? p_start : s.goals.back().p_WG)).norm() < 1.0) {
          reject("goal candidate within 1 m of the last");
          continue;
        }
        Eigen::VectorXd q_goal = q;
        if (SolveTcpPosition(model, p, &q_goal) > 0.01) {
          reject("goal candidate out of reach");
          continue;
        }
        SetPlumbPassiveAngles(model, &q_goal);
        ComputeForwardKinematics(model, q_goal, &kin);
        if (!LinksInside(model, kin, area, 0.05)) {
          reject("goal candidate's links outside the working area");
          continue;
        }
        if (LowestLinkPoint(model, kin, link_points_L) < floor_top + s.controller.d_safe + kGoalFloorSlack) {
          reject("goal candidate's load near the floor");
          continue;
        }
        s.goals.push_back({p, f.goal_time_limit});
        q = q_goal;
        placed = true;
      }
    }
    if (!placed) {
      reject("no goal fits");
      continue;
    }
    if (f.return_to_start) s.goals.push_back({p_start, f.goal_time_limit});

    // The true clearances at the start (surfaces): every link from every obstacle by
    // start_clearance, and from the floor and each other by min(start_clearance, 0.2 m).
    {
      Scene obstacles_only = scene;
      obstacles_only.objects.erase(std::remove_if(obstacles_only.objects.begin(), obstacles_only.objects.end(),
                                                  [&](const SceneObject& o) { return IsGroundObject(f, o); }),
                                   obstacles_only.objects.end());
      CollisionRules links_apart = s.collision;  // the judge pairs links unless allowed: allow every pair
      for (int a = 0; a < model.num_links(); ++a)
        for (int b = a + 1; b < model.num_links(); ++b) links_apart.allowed.push_back({model.link(a).name, model.link(b).name});
      if (!(Judge(model, obstacles_only, links_apart, f.start_clearance + 0.1).Evaluate(q0, 0.0) >= f.start_clearance)) {
        reject("start link surfaces near an obstacle");
        continue;
      }
      // With a live map the space within perception.start_free of the links is declared free at
      // the start, which is only true when nothing lies in it: the floor neither (a start whose
      // grabber hangs lower made the member fail at its start).
      const double near_floor = s.perception.enabled ? s.perception.start_free + 0.5 * std::sqrt(3.0) * s.perception.resolution : 0.0;
      if (!(Judge(model, scene, s.collision, std::max(0.3, near_floor + 0.05)).Evaluate(q0, 0.0) >=
            std::max(std::min(f.start_clearance, 0.2), near_floor))) {
        reject("start links near the floor or each other");
        continue;
      }
    }
    // The people, each across the work beyond the first goal.
    std::ostringstream who;
    who.precision(3);
    {
      const int count = DrawCount(f.people.count_min, f.people.count_max, rng);
      const Eigen::Vector2d g = s.goals.front().p_WG.head<2>();
      const double r_goal = (g - axis).norm(), theta_goal = std::atan2(g.y() - axis.y(), g.x() - axis.x());
      // How far from p along d (unit, horizontal) the working area's edge lies, with the area
      // grown by 0.6 m: a person there stands wholly outside it.
      const auto to_edge = [&area](const Eigen::Vector2d& p, const Eigen::Vector2d& d) {
        double t = std::numeric_limits<double>::infinity();
        for (int a = 0; a < 2; ++a)
          if (std::abs(d[a]) > 1e-9) t = std::min(t, ((d[a] > 0 ? area.max[a] + 0.6 : area.min[a] - 0.6) - p[a]) / d[a]);
        return t;
      };
      int placed_people = 0;
      for (int attempt = 0; attempt < 60 && placed_people < count; ++attempt) {
        const double theta = theta_goal + (2 * unit(rng) - 1) * 15 * kDeg;
        const Eigen::Vector2d P = Polar(r_goal + f.people.beyond.Draw(rng), theta, axis);
        const Eigen::Vector2d dir = (unit(rng) < 0.5 ? 1.0 : -1.0) * Eigen::Vector2d(-std::sin(theta), std::cos(theta));
        const double speed = f.people.speed.Draw(rng), appear = f.people.appear.Draw(rng), stand = f.people.stand.Draw(rng);
        if (!(P.x() > area.min.x() + 0.4 && P.x() < area.max.x() - 0.4 && P.y() > area.min.y() + 0.4 && P.y() < area.max.y() - 0.4)) continue;
        const double back = to_edge(P, -dir), ahead = to_edge(P, dir);  // from outside the area to outside it
        bool clear = true;
        for (double u = -back; u <= ahead && clear; u += 0.1)
          clear = clear_of_all(Eigen::Vector3d(P.x() + u * dir.x(), P.y() + u * dir.y(), area.min.z() + 0.9), 0.35 + 0.3);
        if (!clear) continue;
        MovingBody b;
        b.name = "person" + std::to_string(placed_people);
        b.kind = MovingKind::kPerson;
        b.yaw = std::atan2(dir.y(), dir.x());
        const double z = area.min.z();
        const Eigen::Vector3d E(P.x() - back * dir.x(), P.y() - back * dir.y(), z), C(P.x(), P.y(), z),
            X(P.x() + ahead * dir.x(), P.y() + ahead * dir.y(), z);
        const double t_at = appear + back / speed;
        b.path.push_back({appear, E});
        b.path.push_back({t_at, C});
        if (stand > 1e-3) b.path.push_back({t_at + stand, C});
        b.path.push_back({t_at + stand + ahead / speed, X});
        b.appear_s = appear;
        b.disappear_s = b.path.back().t;
        b.mesh_B = MovingBodyMesh(b.size);
        who << "; " << b.name << " " << speed << " m/s from " << appear << " s, stands " << stand << " s at (" << P.x() << ", " << P.y() << ")";
        scene.moving.push_back(std::move(b));
        ++placed_people;
      }
      if (placed_people < count) {
        reject("no path for a person");
        continue;
      }
    }
    std::ostringstream d;
    d.precision(3);
    d << f.name << " #" << index << ":" << what.str() << who.str() << "; start " << p_start.transpose() << "; goals";
    for (const auto& g : s.goals) d << " (" << g.p_WG.transpose() << ")";
    d << "; lag " << s.actuators.time_constant << " s, deadband " << s.actuators.deadband << ", delay " << s.actuators.command_delay
      << " s, damping " << s.actuators.pendulum_damping << ", accel x" << s.actuators.max_acceleration_factor;
    if (s.has_plant)
      d << "; plant lag " << s.plant.time_constant << " s, deadband " << s.plant.deadband << ", delay " << s.plant.command_delay
        << " s, damping " << s.plant.pendulum_damping << ", accel x" << s.plant.max_acceleration_factor;
    d << "; dropout "
      << scene.scanner.dropout_probability << ", outliers " << scene.scanner.outlier_probability;
    m.scene = std::move(scene);
    m.scenario = std::move(s);
    m.description = d.str();
    return m;
  }
  std::ostringstream why;
  for (const auto& [what, count] : rejected) why << (why.tellp() > 0 ? ", " : "") << what << " " << count;
  throw LoadError(f.file, "member " + std::to_string(index) + ": no feasible layout in " + std::to_string(kMaxDraws) +
                              " draws (" + why.str() + "): widen region or shrink the obstacles");
}

}  // namespace craneguard
