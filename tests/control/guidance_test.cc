// Guidance above the APF: the height it plans over a known obstacle, what counts as a stall
// (at rest or oscillating, not creeping along a face), the plan's targets in order, refusals
// logged with their reason, and the scenario section's checked ranges.

#include "craneguard/control/guidance.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"

namespace craneguard {
namespace {

using ::testing::HasSubstr;

// The paper's scene as a crane knows it: a floor (z 0) and a 1 × 1 × 1.5 m box at (3.3, 0).
Eigen::Matrix3Xd FloorAndBox() {
  std::vector<Eigen::Vector3d> p;
  for (double x = 1.0; x <= 5.0; x += 0.1)
    for (double y = -2.0; y <= 2.0; y += 0.1) p.emplace_back(x, y, 0.0);
  for (double x = 2.8; x <= 3.8; x += 0.05)
    for (double y = -0.5; y <= 0.5; y += 0.05) p.emplace_back(x, y, 1.5);
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(p.size()));
  for (std::size_t i = 0; i < p.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = p[i];
  return m;
}

constexpr double kPeriod = 0.01;

GuidanceParams On() {
  GuidanceParams p;
  p.enabled = true;
  return p;
}

TEST(Guidance, PlansOverTheHighestKnownPointInTheStripWithTheLoadBelow) {
  GuidanceParams params = On();
  Guidance g(params, FloorAndBox(), 0.9, kPeriod);
  double highest = 0;
  // Across the box: its top counts.
  EXPECT_NEAR(g.OverHeight({2.6, 1.9, 1.6}, {4.4, -0.4, 1.6}, &highest), 1.5 + params.over_clearance + 0.9, 1e-12);
  EXPECT_DOUBLE_EQ(highest, 1.5);
  // Beside it, farther than the corridor: only the floor.
  EXPECT_NEAR(g.OverHeight({2.0, 1.5, 1.6}, {4.5, 1.5, 1.6}, &highest), 0.0 + params.over_clearance + 0.9, 1e-12);
  EXPECT_DOUBLE_EQ(highest, 0.0);
}

// Feeds a motion until Observe reports a stall; returns the time it did, or -1.
template <typename Motion>
double FirstStall(Guidance* g, Motion&& p_of_t, double t_end) {
  for (double t = 0; t < t_end; t += kPeriod)
    if (g->Observe(p_of_t(t))) return t;
  return -1;
}

TEST(Guidance, AStallIsRestOrOscillationWithoutProgressNotACreepAlongAFace) {
  GuidanceParams params = On();
  const Eigen::Vector3d goal(4.4, -0.4, 1.6);
  {
    Guidance g(params, FloorAndBox(), 0.9, kPeriod);
    g.Start(goal, 0);
    const double t = FirstStall(&g, [](double) { return Eigen::Vector3d(3.0, 0.9, 1.6); }, 20);
    EXPECT_NEAR(t, params.stall_window, 0.02) << "at rest: a stall once the window is full";
  }
  {
    Guidance g(params, FloorAndBox(), 0.9, kPeriod);
    g.Start(goal, 0);
    // Back and forth along y by ±0.2 m every 2 s, no nearer to the goal.
    const double t = FirstStall(&g, [](double t) { return Eigen::Vector3d(3.0, 0.9 + 0.2 * std::sin(M_PI * t), 1.6); }, 20);
    EXPECT_GT(t, 0) << "oscillating is a stall";
  }
  {
    Guidance g(params, FloorAndBox(), 0.9, kPeriod);
    g.Start(goal, 0);
    // Sliding along the box's +y face at 5 cm/s, at a constant distance from a goal straight
    // below the path's middle: no progress, but moving steadily; the APF is left to it.
    const Eigen::Vector3d mid_goal(3.5, -0.4, 1.6);
    g.Start(mid_goal, 0);
    const double t = FirstStall(&g, [](double t) { return Eigen::Vector3d(3.0 + 0.05 * t, 0.9, 1.6); }, 20);
    EXPECT_LT(t, 0) << "a steady creep is not a stall";
  }
  {
    Guidance g(params, FloorAndBox(), 0.9, kPeriod);
    g.Start(goal, 0);
    const double t = FirstStall(&g, [&](double t) { return Eigen::Vector3d(3.0, 0.9, 1.6) + 0.03 * t * (goal - Eigen::Vector3d(3.0, 0.9, 1.6)).normalized(); }, 20);
    EXPECT_LT(t, 0) << "approaching the goal at 3 cm/s is progress";
  }
}

TEST(Guidance, APlanGoesUpAcrossAndDownInOrderAndIsLogged) {
  GuidanceParams params = On();
  Guidance g(params, FloorAndBox(), 0.9, kPeriod);
  const Eigen::Vector3d start(4.3, -0.2, 1.6), goal(2.6, 1.9, 1.6);
  g.Start(goal, 1);
  EXPECT_EQ(g.target(), goal);
  std::vector<Eigen::Vector3d> asked;
  ASSERT_TRUE(g.PlanOver(start, 12.5, [&](const Eigen::Vector3d& p) {
    asked.push_back(p);
    return true;
  }));
  const double z = 1.5 + params.over_clearance + 0.9;
  ASSERT_EQ(asked.size(), 2u);
  EXPECT_TRUE(g.target().isApprox(Eigen::Vector3d(start.x(), start.y(), z)));
  ASSERT_EQ(g.events().size(), 1u);
  EXPECT_EQ(g.events()[0].goal, 1);
  EXPECT_DOUBLE_EQ(g.events()[0].t, 12.5);
  EXPECT_THAT(g.events()[0].what, HasSubstr("over the obstacle"));
  ASSERT_EQ(g.events()[0].via.size(), 2u);
  // Reaching each intermediate target (within via_tolerance) moves on to the next.
  g.Observe(Eigen::Vector3d(start.x(), start.y(), z - 0.05));
  EXPECT_TRUE(g.target().isApprox(Eigen::Vector3d(goal.x(), goal.y(), z)));
  EXPECT_FALSE(g.on_final_target());
  g.Observe(Eigen::Vector3d(goal.x() + 0.1, goal.y(), z));
  EXPECT_EQ(g.target(), goal);
  EXPECT_TRUE(g.on_final_target());
}

TEST(Guidance, RefusalsSayWhyAndThePlanCountIsBounded) {
  GuidanceParams params = On();
  params.max_plans = 1;
  Guidance g(params, FloorAndBox(), 0.9, kPeriod);
  const Eigen::Vector3d start(4.3, -0.2, 1.6), goal(2.6, 1.9, 1.6);
  g.Start(goal, 0);
  EXPECT_FALSE(g.PlanOver(start, 1.0, [](const Eigen::Vector3d&) { return false; }));
  EXPECT_EQ(g.target(), goal) << "an unreachable plan leaves the goal as the target";
  EXPECT_THAT(g.events().back().what, HasSubstr("cannot reach"));
  EXPECT_FALSE(g.PlanOver(start, 2.0, [](const Eigen::Vector3d&) { return true; }));
  EXPECT_THAT(g.events().back().what, HasSubstr("max_plans 1"));
  // Already higher than the strip needs: going over is no help, and it says so.
  Guidance high(On(), FloorAndBox(), 0.9, kPeriod);
  high.Start(goal, 0);
  EXPECT_FALSE(high.PlanOver(Eigen::Vector3d(4.3, -0.2, 3.5), 1.0, [](const Eigen::Vector3d&) { return true; }));
  EXPECT_THAT(high.events().back().what, HasSubstr("does not help"));
}

TEST(Guidance, NeverPlansOverAnObstacleThatReachesTheTopOfTheMap) {
  // The scan is cropped at 1.7 m: the box's top (1.5 m) is within over_clearance of it, so the
  // box may go on above what the map shows.
  Guidance g(On(), FloorAndBox(), 0.9, kPeriod, 1.7);
  g.Start({2.6, 1.9, 1.6}, 0);
  EXPECT_FALSE(g.PlanOver(Eigen::Vector3d(4.3, -0.2, 1.6), 1.0, [](const Eigen::Vector3d&) { return true; }));
  EXPECT_THAT(g.events().back().what, HasSubstr("height is unknown"));
  Guidance roomy(On(), FloorAndBox(), 0.9, kPeriod, 2.2);
  roomy.Start({2.6, 1.9, 1.6}, 0);
  EXPECT_TRUE(roomy.PlanOver(Eigen::Vector3d(4.3, -0.2, 1.6), 1.0, [](const Eigen::Vector3d&) { return true; }));
}

TEST(Guidance, TheScenarioSectionChecksItsRangesAndNamesTheKey) {
  const std::string path = (std::filesystem::temp_directory_path() / "craneguard_guidance_test.yaml").string();
  {
    std::ofstream f(path);
    f << "guidance:\n  stall_window: 0.1\n";
  }
  try {
    LoadGuidanceParams(path);
    ADD_FAILURE() << "no error";
  } catch (const LoadError& e) {
    EXPECT_THAT(e.what(), HasSubstr("guidance.stall_window"));
    EXPECT_THAT(e.what(), HasSubstr(path));
  }
  {
    std::ofstream f(path);
    f << "guidance:\n  stall_windw: 4\n";
  }
  EXPECT_THROW(LoadGuidanceParams(path), LoadError);
  {
    std::ofstream f(path);
    f << "guidance:\n  enabled: true\n  max_plans: 3\n";
  }
  const GuidanceParams p = LoadGuidanceParams(path);
  EXPECT_TRUE(p.enabled);
  EXPECT_FALSE(GuidanceParams{}.enabled) << "off unless a scenario asks";
  EXPECT_EQ(p.max_plans, 3);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace craneguard
