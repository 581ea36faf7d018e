#include "craneguard/sim/scene_family.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "craneguard/common/error.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/judge.h"
#include "../error_of.h"
#include "../wall_scan.h"
#include "../test_paths.h"

namespace craneguard {
namespace {

std::vector<std::string> BundledFamilies() {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(test::SourcePath("scenarios/families")))
    if (e.path().extension() == ".yaml") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

bool InRange(double v, const DrawRange& r) { return v >= r.lo - 1e-12 && v <= r.hi + 1e-12; }

// Scene objects that are not the ground: what the family placed.
Scene ObstaclesOnly(const SceneFamily& family, Scene scene) {
  scene.objects.erase(
      std::remove_if(scene.objects.begin(), scene.objects.end(), [&](const SceneObject& o) { return IsGroundObject(family, o); }),
      scene.objects.end());
  return scene;
}

// Distance from a point to an object's true surface (at least the horizontal footprint distance
// the generator's goal rule bounds, for boxes and cylinders standing on the floor).
double TrueDistance(const SceneObject& o, const Eigen::Vector3d& p) { return std::abs(Judge::SignedPointDistance(o.mesh_W, p)); }

TEST(SceneFamily, EveryBundledFamilyDrawsFeasibleDeterministicMembersWithinItsRanges) {
  const auto files = BundledFamilies();
  ASSERT_GE(files.size(), 5u);
  for (const std::string& file : files) {
    SCOPED_TRACE(file);
    const SceneFamily family = SceneFamily::Load(file);
    const RobotModel model = LoadUrdf(family.base.model);
    for (int i = 0; i < 2; ++i) {
      const FamilyMember m = DrawFamilyMember(family, model, i);
      const FamilyMember again = DrawFamilyMember(family, model, i);
      EXPECT_EQ(m.description, again.description) << "member " << i << " is not deterministic";
      ASSERT_EQ(m.scene.objects.size(), again.scene.objects.size());
      for (std::size_t k = 0; k < m.scene.objects.size(); ++k)
        EXPECT_EQ(m.scene.objects[k].mesh_W.vertices, again.scene.objects[k].mesh_W.vertices);
      const ActuatorParams& a = m.scenario.actuators;
      EXPECT_TRUE(InRange(a.time_constant, family.time_constant));
      EXPECT_TRUE(InRange(a.deadband, family.deadband));
      EXPECT_TRUE(InRange(a.command_delay, family.command_delay));
      EXPECT_TRUE(InRange(a.pendulum_damping, family.pendulum_damping));
      EXPECT_TRUE(InRange(m.scene.scanner.dropout_probability, family.dropout));
      EXPECT_TRUE(InRange(m.scene.scanner.outlier_probability, family.outliers));
      ASSERT_GE(m.scenario.goals.size(), static_cast<std::size_t>(family.goals_min));
      ASSERT_LE(m.scenario.goals.size(), static_cast<std::size_t>(family.goals_max + (family.return_to_start ? 1 : 0)));

      // The start: every link clear of every obstacle by the family's clearance (true surfaces).
      const Eigen::VectorXd q0 = ScenarioStartConfiguration(m.scenario, model);
      CollisionRules links_apart = m.scenario.collision;  // only links against obstacles
      for (int a = 0; a < model.num_links(); ++a)
        for (int b = a + 1; b < model.num_links(); ++b) links_apart.allowed.push_back({model.link(a).name, model.link(b).name});
      Judge obstacles(model, ObstaclesOnly(family, m.scene), links_apart, 2.0);
      EXPECT_GE(obstacles.Evaluate(q0, 0), family.start_clearance - 1e-6) << m.description;
      EXPECT_GT(Judge(model, m.scene, m.scenario.collision, 2.0).Evaluate(q0, 0), 0.0) << m.description;

      // Each goal: no obstacle's surface nearer than the family's goal distance, and the crane
      // there (load hanging plumb) with every link's true surface ≥ d_safe + 0.15 m above the
      // floor's top (z 0 in every bundled scene), so the floor never makes a goal unreachable.
      Eigen::VectorXd q = q0;
      for (const auto& g : m.scenario.goals) {
        for (const SceneObject& o : ObstaclesOnly(family, m.scene).objects) EXPECT_GE(TrueDistance(o, g.p_WG), family.goal_distance.lo - 1e-6) << m.description;
        ASSERT_LT(SolveTcpPosition(model, g.p_WG, &q), 0.011);
        SetPlumbPassiveAngles(model, &q);
        KinematicsData kin(model);
        ComputeForwardKinematics(model, q, &kin);
        double lowest = std::numeric_limits<double>::infinity();
        for (int l = 0; l < model.num_links(); ++l)
          if (l != model.root_link() && !model.link(l).collision_mesh.empty())
            lowest = std::min(lowest, (kin.X_WL[static_cast<std::size_t>(l)] * model.link(l).collision_mesh.vertices).row(2).minCoeff());
        EXPECT_GE(lowest, m.scenario.controller.d_safe + 0.15 - 1e-6) << m.description;
      }
      // The ground stays: the PATU yard's is named "ground", the Hiab scene's "floor".
      EXPECT_EQ(m.scene.objects.size() - ObstaclesOnly(family, m.scene).objects.size(), 1u) << m.description;
      // The outlier families switch the isolated-return filter on.
      if (family.outliers.hi > 0) EXPECT_GT(m.scene.processing.outlier_radius, 0.0) << "a scanner with echoes and no filter";
    }
    EXPECT_NE(DrawFamilyMember(family, model, 0).description, DrawFamilyMember(family, model, 1).description);
  }
}

TEST(SceneFamily, TwoFamiliesWithOneSeedDrawDifferentScenes) {
  const SceneFamily boxes = SceneFamily::Load(test::SourcePath("scenarios/families/boxes.yaml"));
  const SceneFamily poles = SceneFamily::Load(test::SourcePath("scenarios/families/poles.yaml"));
  const RobotModel model = LoadUrdf(boxes.base.model);
  EXPECT_NE(DrawFamilyMember(boxes, model, 0).scenario.start_tcp, DrawFamilyMember(poles, model, 0).scenario.start_tcp);
}

std::string WriteFamily(const std::string& dir, const std::string& body) {
  const std::string path = dir + "/family.yaml";
  std::ofstream(path) << "family:\n  name: t\n  base: " << test::SourcePath("scenarios/paper.yaml") << "\n" << body;
  return path;
}

// hydraulics.plant_spread: each member's drawn hydraulics are its filter's model, its filter is
// told the box model ± the half-widths, and its simulated crane is drawn inside that box from a
// stream of its own, so the layout and the model are those drawn without it.
TEST(SceneFamily, APlantSpreadDrawsTheCraneInsideTheFiltersUncertainty) {
  const std::string dir = test::TempDir("scene_family_plant");
  const std::string body =
      "  obstacles:\n    - {kind: box}\n  hydraulics:\n    time_constant: [0.05, 0.2]\n    command_delay: [0, 0.03]\n"
      "    deadband: [0.05, 0.15]\n";
  const std::string spread = "    plant_spread: {time_constant: 0.03, command_delay: 0.01, deadband: 0.03, max_acceleration_factor: 0.3}\n";
  const std::string plain_path = WriteFamily(dir, body);
  const SceneFamily plain = SceneFamily::Load(plain_path);
  std::ofstream(dir + "/spread.yaml") << "family:\n  name: t\n  base: " << test::SourcePath("scenarios/paper.yaml") << "\n" << body << spread;
  const SceneFamily spread_family = SceneFamily::Load(dir + "/spread.yaml");
  const RobotModel model = LoadUrdf(plain.base.model);
  int differs = 0;
  for (int i = 0; i < 6; ++i) {
    const FamilyMember a = DrawFamilyMember(plain, model, i), b = DrawFamilyMember(spread_family, model, i);
    EXPECT_FALSE(a.scenario.has_plant);
    ASSERT_TRUE(b.scenario.has_plant) << i;
    EXPECT_EQ(a.scenario.start_tcp, b.scenario.start_tcp) << "member " << i << ": the layout must not change";
    EXPECT_EQ(a.scenario.actuators.time_constant, b.scenario.actuators.time_constant) << i;
    EXPECT_EQ(a.scenario.actuators.command_delay, b.scenario.actuators.command_delay) << i;
    const ActuatorUncertainty& u = b.scenario.actuator_uncertainty;
    const ActuatorParams& m = b.scenario.actuators;
    EXPECT_NO_THROW(u.Validate("t", m)) << i;
    EXPECT_TRUE(u.Contains(m, b.scenario.Plant())) << b.description;
    EXPECT_NEAR(u.time_constant.hi, m.time_constant + 0.03, 1e-12);
    EXPECT_EQ(u.command_delay.lo, std::max(0.0, m.command_delay - 0.01));
    EXPECT_FALSE(u.pendulum_damping.stated()) << "a half-width not given leaves the value known";
    EXPECT_EQ(b.scenario.Plant().pendulum_damping, m.pendulum_damping);
    EXPECT_EQ(b.scenario.Plant().driver_deadband, m.deadband) << "the driver is set up for the model's deadband";
    EXPECT_NE(b.description.find("; plant lag "), std::string::npos) << b.description;
    differs += b.scenario.Plant().time_constant != m.time_constant;
  }
  EXPECT_GT(differs, 3) << "the plants must be drawn off the model";
  const std::string bad = WriteFamily(dir, body + "    plant_spread: {time_constant: 2}\n");
  EXPECT_NE(test::ErrorOf([&] { SceneFamily::Load(bad); }).find("hydraulics.plant_spread.time_constant"), std::string::npos);
}

TEST(SceneFamily, BadValuesAreErrorsNamingTheKey) {
  const std::string dir = test::TempDir("scene_family_bad");
  const std::string obstacles = "  obstacles:\n    - {kind: box}\n";
  struct Case {
    std::string body, expected;
  };
  const std::vector<Case> cases = {
      {"  obstacles:\n    - {kind: crate}\n", "unknown obstacle kind 'crate'"},
      {"  obstacles:\n    - {kind: box, count: [3, 1]}\n", "obstacles[0].count"},
      {"  obstacles:\n    - {kind: box, height: [0.5, .nan]}\n", "obstacles[0].height"},
      {"  obstacles:\n    - {kind: wall, length: [2, 3], gap: [2.5, 2.8]}\n", "narrower than the wall"},
      {"  obstacles:\n    - {kind: box, count: 0}\n", "at least one"},
      {obstacles + "  goals: {placement: above}\n", "goals.placement"},
      {obstacles + "  scanner: {dropout: 0.9}\n", "scanner.dropout"},
      {obstacles + "  hydraulics: {time_constant: [0.1, 5]}\n", "hydraulics.time_constant"},
      // Every value a member may draw must be one the plant takes: a lag of 0 is not (its range is (0, 5] s).
      {obstacles + "  hydraulics: {time_constant: [0, 0]}\n", "hydraulics.time_constant"},
      {obstacles + "  hydraulics: {time_constant: [0, 0.2]}\n", "hydraulics.time_constant"},
      {obstacles + "  region: {radius: [3, 2]}\n", "region.radius"},
      {obstacles + "  colour: red\n", "colour"},
      {obstacles + "  processing: {outlier_radius: 2}\n", "processing.outlier_radius"},
      {obstacles + "  processing: {min_spacing: 0.1}\n", "min_spacing"},
      {obstacles + "  ground: [lawn]\n", "family.ground"},
  };
  for (const Case& c : cases) {
    const std::string path = WriteFamily(dir, c.body);
    const std::string error = test::ErrorOf([&] { SceneFamily::Load(path); });
    EXPECT_NE(error.find(path), std::string::npos) << error;
    EXPECT_NE(error.find(c.expected), std::string::npos) << "expected '" << c.expected << "' in: " << error;
  }
  // A family as its own base, or another family's file, is no scenario.
  {
    const std::string path = dir + "/self.yaml";
    std::ofstream(path) << "family:\n  name: self\n  base: self.yaml\n" << obstacles;
    const std::string error = test::ErrorOf([&] { SceneFamily::Load(path); });
    EXPECT_NE(error.find("self.yaml: family.base: " + path + ": is a scene family; a family's base is a scenario"), std::string::npos) << error;
  }
  // The name is the folder campaign --only -o writes into and a CSV field: 'a/../../x' wrote
  // outside the folder given, '"' broke the CSV, '' wrote into the folder itself.
  for (const std::string name : {"\"a/../../x\"", "\"\"", "\"a\\\"b\"", "\"..\"", "\"a|b\""}) {
    const std::string path = dir + "/named.yaml";
    std::ofstream(path) << "family:\n  name: " << name << "\n  base: " << test::SourcePath("scenarios/paper.yaml") << "\n" << obstacles;
    const std::string error = test::ErrorOf([&] { SceneFamily::Load(path); });
    EXPECT_NE(error.find(path + ": family.name"), std::string::npos) << name << ": " << error;
    EXPECT_NE(error.find("not a plain name"), std::string::npos) << name << ": " << error;
  }
}

TEST(SceneFamily, AFamilyWhoseObstaclesCannotFitSaysWhyItsDrawsFailed) {
  const std::string dir = test::TempDir("scene_family_infeasible");
  // A box 12 m on a side covers the whole region: no start is ever clear of it.
  const std::string path = WriteFamily(dir, "  obstacles:\n    - {kind: box, size_x: 12, size_y: 12}\n");
  const SceneFamily family = SceneFamily::Load(path);
  const RobotModel model = LoadUrdf(family.base.model);
  const std::string error = test::ErrorOf([&] { DrawFamilyMember(family, model, 0); });
  EXPECT_NE(error.find("no feasible layout"), std::string::npos) << error;
  EXPECT_NE(error.find("near an obstacle"), std::string::npos) << error;
}

// The people family: every member's people start outside the working area (absent at the
// start), walk no faster than a person, keep clear of every obstacle, cross beyond the first
// goal, and leave; a base without a live map is refused.
TEST(SceneFamily, PeopleCrossBeyondTheGoalFromOutsideTheAreaToOutsideIt) {
  const SceneFamily f = SceneFamily::Load(test::SourcePath("scenarios/families/people.yaml"));
  const RobotModel model = LoadUrdf(f.base.model);
  for (int i = 0; i < 16; ++i) {
    const FamilyMember m = DrawFamilyMember(f, model, i);
    // What the live map declares free at the start (start_free around the links, the whole
    // cells) holds nothing: the crane starts that far from the floor and everything else.
    const double declared = m.scenario.perception.start_free + 0.5 * std::sqrt(3.0) * m.scenario.perception.resolution;
    EXPECT_GE(Judge(model, m.scene, m.scenario.collision, 0.3).Evaluate(ScenarioStartConfiguration(m.scenario, model), 0.0), declared)
        << m.description;
    ASSERT_GE(m.scene.moving.size(), 1u) << m.description;
    ASSERT_LE(m.scene.moving.size(), 2u) << m.description;
    const Aabb& area = m.scene.processing.working_area;
    for (const MovingBody& b : m.scene.moving) {
      EXPECT_EQ(b.kind, MovingKind::kPerson);
      EXPECT_FALSE(b.PresentAt(0.0) && area.Contains(b.X_WB(0.0).translation())) << m.description;
      EXPECT_LE(b.PeakSpeed(), MaxSpeed(MovingKind::kPerson) + 1e-9) << m.description;
      EXPECT_GE(b.appear_s, 0.0);
      // Outside the area (by its half-width at least) where they appear and where they vanish.
      for (const Eigen::Vector3d& p : {b.path.front().p_W, b.path.back().p_W})
        EXPECT_FALSE(area.Inflated(0.3).Contains(p + Eigen::Vector3d(0, 0, 0.5))) << m.description;
      EXPECT_DOUBLE_EQ(b.disappear_s, b.path.back().t);
      // Clear of every obstacle along the walk (its box's vertices against the obstacles' surfaces).
      for (double t = b.appear_s; t < b.disappear_s; t += 0.2)
        for (const SceneObject& o : m.scene.objects) {
          if (IsGroundObject(f, o)) continue;
          const Eigen::Matrix3Xd v = b.X_WB(t) * b.mesh_B.vertices;
          for (Eigen::Index k = 0; k < v.cols(); ++k) EXPECT_GT(Judge::SignedPointDistance(o.mesh_W, v.col(k)), 0.0) << m.description;
        }
    }
  }
  // The same family on a base without a live map.
  const std::string dir = test::TempDir("people_family");
  std::ofstream(dir + "/people.yaml") << "family:\n  name: p\n  base: " << test::SourcePath("scenarios/paper.yaml")
                                      << "\n  obstacles:\n    - {kind: box}\n  people: {count: 1}\n";
  try {
    SceneFamily::Load(dir + "/people.yaml");
    FAIL() << "people without a live map";
  } catch (const LoadError& e) {
    EXPECT_NE(std::string(e.what()).find("people"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("perception"), std::string::npos) << e.what();
  }
}

TEST(ScannerDefects, DropoutsBecomeNoReturnsAndOutliersLieShortOfTheSurface) {
  const test::WallAhead scene = test::WallAheadOfTheScanner();
  const TriangleMesh& wall = scene.wall;
  ScannerConfig s = scene.scanner;
  const Scan clean = SimulateScan(wall, s);
  ASSERT_GT(clean.points.size(), 1000u);
  EXPECT_EQ(clean.no_return_dir_W.size(), 0u);

  s.dropout_probability = 0.2;
  const Scan dropped = SimulateScan(wall, s);
  const double lost = 1.0 - static_cast<double>(dropped.points.size()) / clean.points.size();
  EXPECT_NEAR(lost, 0.2, 0.03);
  EXPECT_EQ(dropped.points.size() + dropped.no_return_dir_W.size(), clean.points.size());  // every lost echo is a no-return beam

  s.dropout_probability = 0;
  s.outlier_probability = 0.05;
  const Scan noisy = SimulateScan(wall, s);
  ASSERT_EQ(noisy.points.size(), clean.points.size());
  int short_of_wall = 0;
  for (Eigen::Index i = 0; i < noisy.points.points.cols(); ++i) {
    const double x = noisy.points.points(0, i);
    EXPECT_LE(x, 6.0 + 1e-3);
    short_of_wall += x < 5.99;
  }
  EXPECT_NEAR(static_cast<double>(short_of_wall) / noisy.points.size(), 0.05, 0.02);
}

}  // namespace
}  // namespace craneguard

namespace craneguard {
namespace {

// The ground is where the floor is: a member whose floor near the column no scan observed kept
// the grabber d_safe above it only once the mapped volume's bottom face was the floor's top (its
// guard had been that face 4 cm below the floor, and the grabber came within 0.031 m of it).
TEST(SceneFamily, TheGrabberKeepsDSafeAboveUnobservedGroundNearTheColumn) {
  const SceneFamily family = SceneFamily::Load(test::SourcePath("scenarios/families/wall_gap.yaml"));
  const RobotModel model = LoadUrdf(family.base.model);
  const FamilyMember m = DrawFamilyMember(family, model, 110);
  RunOptions options;
  options.record = false;
  options.scene = &m.scene;
  const RunResult run = RunScenario(m.scenario, options);
  EXPECT_FALSE(run.collided);
  EXPECT_FALSE(run.judge.BelowDSafe()) << run.judge.min_clearance << " m (" << run.judge.min_clearance_pair << ")";
}

}  // namespace
}  // namespace craneguard
