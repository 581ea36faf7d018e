// The paper's experiment in simulation, judged against the true scene geometry.

#include "craneguard/sim/scenario.h"

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "test_paths.h"

namespace craneguard {
namespace {

std::string PaperScenario() { return test::SourcePath("scenarios/paper.yaml"); }

// The safety filter's corrections stay inside the TCP acceleration limit they enforce, except on
// the cycles where braking harder is what keeps the crane safe (the filter's hard backup or a
// safety stop), and a few where no smoother command is admitted. Before the acceleration
// governor 504 of the paper run's 1145 corrected cycles broke the limit (44 %); now 72 of 1418.
void ExpectWithinTheAccelerationLimit(const RunResult& run, const std::string& what) {
  ASSERT_GT(run.filter_cycles, 0) << what;
  EXPECT_LT(run.accel_limit_breaks, run.filter_cycles / 10) << what << ": " << run.accel_limit_breaks << " of " << run.filter_cycles
                                                            << " corrected cycles over the TCP acceleration limit";
  EXPECT_LE(run.accel_limit_breaks, 2 * (run.hard_brake_cycles + run.safety_stop_cycles) + 20)
      << what << ": most breaks must be cycles the filter braked hard or stopped on";
  EXPECT_GT(run.accel_governed_cycles, 0) << what;
}

TEST(PaperScenario, ReachesBothGoalsWithoutTouchingTheObstacle) {
  const Scenario s = Scenario::Load(PaperScenario());
  RunOptions options;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  ASSERT_EQ(run.goals.size(), 2u) << run.failure;
  EXPECT_TRUE(run.goals[0].reached);
  EXPECT_TRUE(run.goals[1].reached);
  EXPECT_FALSE(run.collided);
  EXPECT_FALSE(run.judge.BelowDSafe()) << run.judge.time_below_d_safe << " s below d_safe";
  EXPECT_GT(run.judge_min_clearance, 0.0);
  ExpectWithinTheAccelerationLimit(run, "paper");
  // Guidance plans round the box at each goal's start (the straight way passes within 0.25 m of
  // it) and the crane follows the path without snaking along the face.
  ASSERT_EQ(run.guidance_events.size(), 2u);
  for (int g = 0; g < 2; ++g) {
    EXPECT_EQ(run.guidance_events[static_cast<std::size_t>(g)].goal, g);
    EXPECT_FALSE(run.guidance_events[static_cast<std::size_t>(g)].via.empty());
    EXPECT_EQ(run.goals[static_cast<std::size_t>(g)].smoothness.approach_retreat_cycles, 0) << "goal " << g;
    EXPECT_LT(run.goals[static_cast<std::size_t>(g)].smoothness.path_ratio, 1.25) << "goal " << g;
  }
}

// A start is checked as a goal is: from heights above the box that put the grabber inside it,
// against it, and clear of it, every start the run accepts has a true clearance of at least
// d_safe at its first step (the judge), and the others are refused naming the start, the link and
// d_safe, before anything moves.
TEST(PaperScenario, AStartWithinDSafeIsRefusedAndEveryAcceptedStartKeepsIt) {
  Scenario s = Scenario::Load(PaperScenario());
  RunOptions options;
  options.record = false;
  options.guidance = false;
  int refused = 0, accepted = 0;
  for (double z : {1.55, 1.75, 1.95, 2.1, 2.3, 2.6, 2.75, 2.9, 3.1}) {
    s.start_tcp = Eigen::Vector3d(3.3, 0.0, z);
    s.goals = {s.goals[0]};
    s.goals[0].p_WG = s.start_tcp;  // reached at once: only the start is judged
    try {
      const RunResult run = RunScenario(s, options);
      ++accepted;
      EXPECT_FALSE(run.judge.BelowDSafe()) << "start at z " << z << ": " << run.judge.min_clearance << " m from "
                                           << run.judge.min_clearance_pair;
      EXPECT_GE(run.judge.min_clearance, s.controller.d_safe) << "start at z " << z;
    } catch (const LoadError& e) {
      ++refused;
      EXPECT_THAT(e.what(), ::testing::AllOf(::testing::HasSubstr("scenario.start"), ::testing::HasSubstr("d_safe"),
                                             ::testing::HasSubstr("certified")))
          << "z " << z;
    }
  }
  EXPECT_GE(refused, 3) << "the grabber inside or against the box";
  EXPECT_GE(accepted, 2) << "the grabber clear above the box";
}

TEST(PaperScenario, WithoutGuidanceTheFieldSnakesAlongTheBoxsFace) {
  // The measure the issue asked for, before guidance: the same run, the paper's field and the
  // safety filter alone, approaches and retreats along the face.
  const Scenario s = Scenario::Load(PaperScenario());
  RunOptions options;
  options.record = false;
  options.guidance = false;
  const RunResult run = RunScenario(s, options);
  ASSERT_EQ(run.goals.size(), 2u) << run.failure;
  EXPECT_TRUE(run.guidance_events.empty());
  EXPECT_GE(run.goals[0].smoothness.approach_retreat_cycles + run.goals[1].smoothness.approach_retreat_cycles, 2);
  EXPECT_FALSE(run.collided);
}

TEST(PaperScenario, WithoutAvoidanceTheStraightRunCollides) {
  const Scenario s = Scenario::Load(PaperScenario());
  RunOptions options;
  options.avoidance = false;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  EXPECT_TRUE(run.collided);
  EXPECT_LT(run.judge_min_clearance, 0.0) << "the strict judge reports the penetration depth as a negative clearance";
}

// Scenes beyond the tuned one: a pole beside the box, and a third goal past its far corner whose way back
// passes the faces the scanner never saw. The strict judge (every step, signed, link–link) finds
// no contact; a goal that is missed is missed for a true reason.
void ExpectSafeAndHonest(const std::string& file) {
  const Scenario s = Scenario::Load(test::SourcePath(file));
  RunOptions options;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  EXPECT_FALSE(run.collided) << file << ": " << run.judge.deepest_penetration << " m deep, " << run.judge.deepest_penetration_pair
                             << " at " << run.judge.deepest_penetration_time << " s";
  EXPECT_GT(run.judge.min_clearance, 0.0);
  EXPECT_FALSE(run.judge.BelowDSafe()) << file << ": " << run.judge.time_below_d_safe << " s below d_safe, "
                                       << run.judge.min_clearance << " m at the deepest";
  EXPECT_GT(run.judge.steps, run.cycles * 5) << "the judge must see every simulation step";
  EXPECT_GT(run.environment.unknown.shadow_cells, 0u) << "unknown space is on by default";
  bool all = run.goals.size() == s.goals.size();
  for (const auto& g : run.goals) all = all && g.reached;
  if (!all) {
    EXPECT_NE(run.reason, FailureReason::kNone);
    EXPECT_NE(run.reason, FailureReason::kTooSlow) << run.failure;
  }
}

// The working area is the mapped volume: the area the paper scene had before (x from 2.0 m, up to
// 2.2 m) leaves the boom near the column and the grabber at the start unmapped, and the run is
// refused with the link and the key to change, instead of running blind there.
TEST(MappedVolume, ARunWhoseLinksStartOutsideTheWorkingAreaIsRefused) {
  const Scenario s = Scenario::Load(PaperScenario());
  Scene scene = LoadScene(s.scene);
  scene.processing.working_area = {Eigen::Vector3d(2.0, -1.6, -0.04), Eigen::Vector3d(4.6, 1.2, 2.2)};
  RunOptions options;
  options.record = false;
  options.scene = &scene;
  try {
    RunScenario(s, options);
    FAIL() << "the run must be refused";
  } catch (const LoadError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("outside the mapped volume"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("processing.working_area"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("scene 'paper'"));
    EXPECT_THAT(e.what(), ::testing::ContainsRegex("link '(grabber|rotator|swing_link|boom)'"));
  }
}

// A goal whose crane pose would put the grabber within d_safe of the area's +x face is refused at
// once, and the failure says what refused it.
TEST(MappedVolume, AGoalAtTheBoundaryIsUnreachableAndSaysWhy) {
  const Scenario s = Scenario::Load(PaperScenario());
  Scene scene = LoadScene(s.scene);
  scene.processing.working_area.max.x() = s.goals[0].p_WG.x() + 0.1;
  RunOptions options;
  options.record = false;
  options.scene = &scene;
  const RunResult run = RunScenario(s, options);
  ASSERT_EQ(run.goals.size(), 1u);
  EXPECT_FALSE(run.goals[0].reached);
  EXPECT_EQ(run.reason, FailureReason::kGoalUnreachable) << run.failure;
  EXPECT_THAT(run.failure, ::testing::HasSubstr("from the mapped volume's boundary"));
  EXPECT_EQ(run.cycles, 0) << "refused before the first cycle";
}

#ifndef CRANEGUARD_SANITIZED
TEST(ScenesBeyondTheTunedOne, PoleBesideTheBox) { ExpectSafeAndHonest("scenarios/pole.yaml"); }
TEST(ScenesBeyondTheTunedOne, ThirdGoalPastTheFarCorner) { ExpectSafeAndHonest("scenarios/three_goals.yaml"); }
#endif

// The second crane (a PATU 655-like forestry crane with its own link names, sizes, limits and
// hydraulics) runs through the same controller, world and judge: nothing is tied to the Hiab model.
TEST(SecondCrane, Patu655ReachesBothGoalsAroundTheLogStackWithoutTouchingIt) {
  const Scenario s = Scenario::Load(test::SourcePath("scenarios/patu655.yaml"));
  RunOptions options;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  ASSERT_EQ(run.goals.size(), 2u) << run.failure;
  EXPECT_TRUE(run.goals[0].reached) << run.failure;
  EXPECT_TRUE(run.goals[1].reached) << run.failure;
  EXPECT_FALSE(run.collided);
  EXPECT_FALSE(run.judge.BelowDSafe()) << run.judge.time_below_d_safe << " s below d_safe";
  EXPECT_GT(run.judge_min_clearance, 0.0);
  ExpectWithinTheAccelerationLimit(run, "patu655");
}

TEST(SecondCrane, Patu655WithoutAvoidanceHitsTheLogStack) {
  const Scenario s = Scenario::Load(test::SourcePath("scenarios/patu655.yaml"));
  RunOptions options;
  options.avoidance = false;
  options.record = false;
  EXPECT_TRUE(RunScenario(s, options).collided);
}

TEST(Scenario, BadFilesNameTheKey) {
  const std::string dir = test::TempDir("bad_scenarios");
  const std::string good = "scenario:\n  model: " + test::CraneUrdf() + "\n  scene: " +
                           test::SourcePath("models/scenes/paper.yaml") + "\n  start: {tcp: [2.6, 1.9, 1.6]}\n";
  struct Case {
    std::string body, key;
  };
  for (const Case& c : {Case{good, "scenario.goals"},
                        Case{good + "  goals: [{tcp: [1, 2]}]\n", "scenario.goals[0].tcp"},
                        Case{good + "  goals: [{tcp: [1, 2, 3], time_limit: -1}]\n", "time_limit"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\n  speed: 3\n", "scenario.speed"},
                        Case{"scenario:\n  model: nowhere.urdf\n", "scenario.model"},
                        // A name the file system cannot look up (std::filesystem::exists threw here).
                        Case{"scenario:\n  model: " + std::string(5000, 'x') + ".urdf\n", "scenario.model"},
                        Case{"scenario:\n  model: " + test::CraneUrdf() + "\n  scene: " + std::string(300, 'd') + "/" +
                                 std::string(300, 'e') + ".yaml\n", "scenario.scene"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\ncontroller: {mu: -2}\n", "controller.mu"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nactuators: {time_constant: 0}\n", "actuators.time_constant"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\ndistance: {backend: eobb, margin: -1}\n", "distance.margin"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\ncollision: {self_margin: 0}\n", "collision.self_margin"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\n  environment: {unknown_space: maybe}\n", "scenario.environment.unknown_space"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nactuators: {command_delay: 0.5}\n", "actuators.command_delay"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nplant: {time_constant: 0}\n", "plant.time_constant"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nplant: {stiffness: 1}\n", "plant"},
                        // The range must hold the model's own value (0.12 s by default) ...
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nactuator_uncertainty: {time_constant: [0.15, 0.3]}\n", "actuator_uncertainty.time_constant"},
                        // ... be a range ...
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nactuator_uncertainty: {command_delay: [0.02, 0.0]}\n", "actuator_uncertainty.command_delay"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nactuator_uncertainty: {deadband: 0.1}\n", "actuator_uncertainty.deadband"},
                        // ... of values the actuator model takes.
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nactuator_uncertainty: {command_delay: [0, 0.5]}\n", "actuator_uncertainty.command_delay"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nactuator_uncertainty: {viscosity: [0, 1]}\n", "actuator_uncertainty"}}) {
    std::ofstream(dir + "/s.yaml") << c.body;
    try {
      Scenario::Load(dir + "/s.yaml");
      ADD_FAILURE() << "accepted: " << c.body;
    } catch (const LoadError& e) {
      EXPECT_THAT(e.what(), ::testing::AllOf(::testing::HasSubstr("s.yaml"), ::testing::HasSubstr(c.key))) << c.body;
    }
  }
}

// `plant:` changes only the simulated crane: each key it gives, the rest the model's; the filter
// keeps `actuators:` and is told `actuator_uncertainty:`. Without `plant:` the crane is the model.
TEST(Scenario, APlantSectionChangesOnlyTheSimulatedCrane) {
  const std::string dir = test::TempDir("plant_scenarios");
  const std::string base = "scenario:\n  model: " + test::CraneUrdf() + "\n  scene: " + test::SourcePath("models/scenes/paper.yaml") +
                           "\n  start: {tcp: [2.6, 1.9, 1.6]}\n  goals: [{tcp: [1, 2, 3]}]\nactuators: {time_constant: 0.1, deadband: 0.08}\n";
  std::ofstream(dir + "/model.yaml") << base;
  const Scenario model = Scenario::Load(dir + "/model.yaml");
  EXPECT_FALSE(model.has_plant);
  EXPECT_FALSE(model.actuator_uncertainty.stated());
  EXPECT_EQ(&model.Plant(), &model.actuators);

  std::ofstream(dir + "/plant.yaml") << base << "plant: {time_constant: 0.2, deadband: 0.06}\n"
                                     << "actuator_uncertainty: {time_constant: [0.08, 0.25], deadband: [0.04, 0.1], pendulum_length: [0.5, 0.7]}\n";
  const Scenario s = Scenario::Load(dir + "/plant.yaml");
  ASSERT_TRUE(s.has_plant);
  EXPECT_EQ(s.actuators.time_constant, 0.1);
  EXPECT_EQ(s.Plant().time_constant, 0.2);
  EXPECT_EQ(s.Plant().deadband, 0.06);
  EXPECT_EQ(s.Plant().driver_deadband, 0.08) << "the valve driver is set up for the model's deadband";
  EXPECT_EQ(s.Plant().command_delay, s.actuators.command_delay) << "a key plant: does not give is the model's";
  EXPECT_EQ(s.Plant().max_acceleration_factor, s.actuators.max_acceleration_factor);
  EXPECT_EQ(s.actuator_uncertainty.time_constant.lo, 0.08);
  EXPECT_EQ(s.actuator_uncertainty.pendulum_length.hi, 0.7);
  EXPECT_FALSE(s.actuator_uncertainty.command_delay.stated());
  EXPECT_TRUE(s.actuator_uncertainty.Contains(s.actuators, s.Plant()));
  ActuatorParams outside = s.Plant();
  outside.command_delay = 0.03;  // a range not stated holds only the model's value
  EXPECT_FALSE(s.actuator_uncertainty.Contains(s.actuators, outside));
}

}  // namespace
}  // namespace craneguard
