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

TEST(PaperScenario, ReachesBothGoalsWithoutTouchingTheObstacle) {
  const Scenario s = Scenario::Load(PaperScenario());
  RunOptions options;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  ASSERT_EQ(run.goals.size(), 2u) << run.failure;
  EXPECT_TRUE(run.goals[0].reached);
  EXPECT_TRUE(run.goals[1].reached);
  EXPECT_FALSE(run.collided);
  EXPECT_GT(run.judge_min_clearance, 0.0);
}

TEST(PaperScenario, WithoutAvoidanceTheStraightRunCollides) {
  const Scenario s = Scenario::Load(PaperScenario());
  RunOptions options;
  options.avoidance = false;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  EXPECT_TRUE(run.collided);
  EXPECT_EQ(run.judge_min_clearance, 0.0);
}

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
  EXPECT_GT(run.judge_min_clearance, 0.0);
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
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\ncontroller: {mu: -2}\n", "controller.mu"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\nactuators: {time_constant: 0}\n", "actuators.time_constant"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\ndistance: {backend: eobb, margin: -1}\n", "distance.margin"},
                        Case{good + "  goals: [{tcp: [1, 2, 3]}]\ncollision: {self_margin: 0}\n", "collision.self_margin"}}) {
    std::ofstream(dir + "/s.yaml") << c.body;
    try {
      Scenario::Load(dir + "/s.yaml");
      ADD_FAILURE() << "accepted: " << c.body;
    } catch (const LoadError& e) {
      EXPECT_THAT(e.what(), ::testing::AllOf(::testing::HasSubstr("s.yaml"), ::testing::HasSubstr(c.key))) << c.body;
    }
  }
}

}  // namespace
}  // namespace craneguard
