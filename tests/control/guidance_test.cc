// Guidance above the APF and its path search: a path around a tall obstacle and over a low wall,
// every point of it keeping the clearance (checked densely, independently of the search's own
// samples); no path where there is none, with the reason; the same path every time; what counts
// as a stall (at rest or oscillating, not creeping); the target moving along the path; plans
// logged and bounded; and the scenario section's checked ranges.

#include "craneguard/control/guidance.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/control/tcp_path_search.h"

namespace craneguard {
namespace {

using ::testing::HasSubstr;

constexpr double kPeriod = 0.01;

// A world a test can reason about: the "crane" is its TCP alone, and the clearance is the exact
// distance from the TCP to the nearest of some boxes. q carries how often it was seeded, so a
// test can see that a path is judged in one motion.
struct BoxWorld {
  std::vector<Aabb> boxes;
  double Clearance(const Eigen::Vector3d& p) const {
    double d = std::numeric_limits<double>::infinity();
    for (const Aabb& b : boxes) d = std::min(d, (p - p.cwiseMax(b.min).cwiseMin(b.max)).norm());
    return d;
  }
  ClearanceAt Function() const {
    return [this](const Eigen::Vector3d& p, Eigen::VectorXd* q) {
      (*q)[0] += 1;
      return Clearance(p);
    };
  }
};

Aabb Box(Eigen::Vector3d min, Eigen::Vector3d max) { return Aabb{min, max}; }

const Aabb kBounds = Box({-4, -4, 0}, {4, 4, 4});

// Every point of the polyline, 1 cm apart, keeps `clearance` except within `end_radius` of its ends.
double WorstInterior(const BoxWorld& w, const std::vector<Eigen::Vector3d>& path, double end_radius) {
  double worst = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < path.size(); ++i)
    for (double s = 0; s <= 1.0; s += 0.01 / std::max(0.01, (path[i] - path[i - 1]).norm())) {
      const Eigen::Vector3d p = path[i - 1] + s * (path[i] - path[i - 1]);
      if ((p - path.front()).norm() <= end_radius || (p - path.back()).norm() <= end_radius) continue;
      worst = std::min(worst, w.Clearance(p));
    }
  return worst;
}

double Length(const std::vector<Eigen::Vector3d>& path) {
  double l = 0;
  for (std::size_t i = 1; i < path.size(); ++i) l += (path[i] - path[i - 1]).norm();
  return l;
}

TEST(TcpPathSearch, GoesAroundATallObstacleKeepingTheClearanceEverywhere) {
  BoxWorld w{{Box({-0.3, -1.0, 0}, {0.3, 1.0, 4})}};  // a 4 m tall block between start and goal
  const Eigen::Vector3d start(-2, 0.2, 1.5), goal(2, -0.1, 1.5);
  TcpPathSearchParams params;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(1);
  Eigen::Vector3d blocked;
  ASSERT_FALSE(StraightTcpPathClear(start, q, goal, params, w.Function(), &blocked));
  EXPECT_LT(w.Clearance(blocked), params.clearance);
  const TcpPathSearchResult r = SearchTcpPath(start, q, goal, kBounds, params, w.Function());
  ASSERT_TRUE(r.found) << r.why;
  EXPECT_EQ(r.path_W.front(), start);
  EXPECT_EQ(r.path_W.back(), goal);
  // Points a grid sample apart keep the clearance; between them a straight segment can dip by
  // at most a quarter cell's chord.
  EXPECT_GE(WorstInterior(w, r.path_W, params.end_radius), params.clearance - 0.25 * params.cell);
  double max_y = 0;
  for (const auto& p : r.path_W) max_y = std::max(max_y, std::abs(p.y()));
  EXPECT_GT(max_y, 1.0 + params.clearance - 0.05) << "around the block's end";
  // Around the near end (y = ±1) is about 2·√(2² + 1.25²) ≈ 4.7 m; the grid's detour adds a little.
  EXPECT_LT(Length(r.path_W), 5.5);
  EXPECT_LT(r.path_W.size(), 8u) << "shortened to a few corners";
}

TEST(TcpPathSearch, GoesOverALowWallThatSpansTheWholeArea) {
  BoxWorld w{{Box({-0.2, -4, 0}, {0.2, 4, 1.4})}};
  const Eigen::Vector3d start(-1.5, 0, 1.0), goal(1.5, 0.3, 1.0);
  TcpPathSearchParams params;
  const TcpPathSearchResult r = SearchTcpPath(start, Eigen::VectorXd::Zero(1), goal, kBounds, params, w.Function());
  ASSERT_TRUE(r.found) << r.why;
  double top = 0;
  for (const auto& p : r.path_W) top = std::max(top, p.z());
  EXPECT_GE(top, 1.4 + params.clearance - 1e-9);
  EXPECT_GE(WorstInterior(w, r.path_W, params.end_radius), params.clearance - 0.25 * params.cell);
}

TEST(TcpPathSearch, SaysWhyWhenNoPathExistsAndGivesTheSamePathEveryTime) {
  // The wall closes the whole area, floor to ceiling.
  BoxWorld closed{{Box({-0.2, -5, -1}, {0.2, 5, 5})}};
  TcpPathSearchParams params;
  params.cell = 0.5;
  const TcpPathSearchResult none =
      SearchTcpPath({-1.5, 0, 1}, Eigen::VectorXd::Zero(1), {1.5, 0, 1}, kBounds, params, closed.Function());
  EXPECT_FALSE(none.found);
  EXPECT_THAT(none.why, HasSubstr("no path keeps 0.25 m"));
  params.max_evaluations = 50;
  const TcpPathSearchResult capped =
      SearchTcpPath({-1.5, 0, 1}, Eigen::VectorXd::Zero(1), {1.5, 0, 1}, kBounds, params, closed.Function());
  EXPECT_THAT(capped.why, HasSubstr("within max_evaluations 50"));
  EXPECT_LE(capped.evaluations, 50 + 26);

  BoxWorld w{{Box({-0.3, -1.0, 0}, {0.3, 1.0, 4}), Box({1.0, 0.5, 0}, {1.4, 3, 2})}};
  const TcpPathSearchParams p;
  const auto a = SearchTcpPath({-2, 0, 1.5}, Eigen::VectorXd::Zero(1), {2, 1, 1.5}, kBounds, p, w.Function());
  const auto b = SearchTcpPath({-2, 0, 1.5}, Eigen::VectorXd::Zero(1), {2, 1, 1.5}, kBounds, p, w.Function());
  ASSERT_TRUE(a.found);
  EXPECT_EQ(a.path_W, b.path_W);
  EXPECT_EQ(a.evaluations, b.evaluations);
}

TEST(TcpPathSearch, AvoidsPositionsOutOfReachAndStaysInItsBounds) {
  // Out of reach beyond 3 m from the axis (x = y = 0): the detour must stay inside it.
  BoxWorld w{{Box({-0.3, 0.5, 0}, {0.3, 4, 4})}};
  ClearanceAt reach = [&](const Eigen::Vector3d& p, Eigen::VectorXd*) {
    return p.head<2>().norm() > 3.0 ? -std::numeric_limits<double>::infinity() : w.Clearance(p);
  };
  const TcpPathSearchResult r =
      SearchTcpPath({-2, 1.5, 1}, Eigen::VectorXd::Zero(1), {2, 1.5, 1}, Box({-4, -4, 0.5}, {4, 4, 2}), {}, reach);
  ASSERT_TRUE(r.found) << r.why;
  for (std::size_t i = 1; i < r.path_W.size(); ++i)
    for (double s = 0; s <= 1; s += 0.01) {
      const Eigen::Vector3d p = r.path_W[i - 1] + s * (r.path_W[i] - r.path_W[i - 1]);
      EXPECT_LE(p.head<2>().norm(), 3.0 + 0.1);
      EXPECT_GE(p.z(), 0.5 - 1e-9);
      EXPECT_LE(p.z(), 2.0 + 1e-9);
    }
  EXPECT_LT(r.path_W[1].y(), 0.5) << "under the block's near end, inside the reach";
}

// Whether the straight line a→b crosses a box (sampled 1 cm apart): the test's own line of sight.
bool LineBlocked(const BoxWorld& w, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const int n = std::max(1, static_cast<int>((b - a).norm() / 0.01));
  for (int i = 1; i < n; ++i)
    if (w.Clearance(a + (b - a) * (static_cast<double>(i) / n)) == 0) return true;
  return false;
}

TEST(TcpViewpoint, TheNearestReachablePositionThatSeesTheTargetKeepingTheClearanceOnTheWay) {
  // A wall between the TCP and a target on the floor behind it; the "sensor" is the TCP itself,
  // with a 3 m range. The crane must come round the wall's end or over it to see the target.
  BoxWorld w{{Box({-0.2, -4, 0}, {0.2, 1.0, 1.6})}};
  const Eigen::Vector3d start(-1.2, -0.5, 1.0), target(0.8, -0.5, 0.1);
  auto sees = [&](const Eigen::Vector3d& p) { return (p - target).norm() <= 3.0 && !LineBlocked(w, p, target); };
  ASSERT_FALSE(sees(start));
  const ViewScore score = [&](const Eigen::Vector3d& p, const Eigen::VectorXd&) { return sees(p) ? 1 : 0; };
  TcpPathSearchParams params;
  const TcpViewpointResult r = SearchTcpViewpoint(start, Eigen::VectorXd::Zero(1), kBounds, params, w.Function(), score, 1);
  ASSERT_TRUE(r.found) << r.why;
  EXPECT_EQ(r.score, 1);
  EXPECT_EQ(r.path_W.front(), start);
  EXPECT_TRUE(sees(r.path_W.back())) << "the viewpoint sees the target, by the test's own line of sight";
  EXPECT_GE(WorstInterior(w, r.path_W, params.end_radius), params.clearance - 0.25 * params.cell);
  EXPECT_EQ(r.q.size(), 1);
  // Nearest: no grid position much nearer in a clear straight line sees it.
  const double travel = Length(r.path_W);
  for (int i = -14; i <= 14; ++i)
    for (int j = -14; j <= 14; ++j)
      for (int k = -3; k <= 10; ++k) {
        const Eigen::Vector3d p = start + params.cell * Eigen::Vector3d(i, j, k);
        if (!kBounds.Contains(p) || (p - start).norm() > travel - 2 * params.cell) continue;
        if (!sees(p) || w.Clearance(p) < params.clearance) continue;
        Eigen::VectorXd q = Eigen::VectorXd::Zero(1);
        EXPECT_FALSE(StraightTcpPathClear(start, q, p, params, w.Function()))
            << "(" << p.transpose() << ") sees it " << (p - start).norm() << " m away in a clear line; the search went " << travel << " m";
      }
  // The same answer every time.
  const TcpViewpointResult again = SearchTcpViewpoint(start, Eigen::VectorXd::Zero(1), kBounds, params, w.Function(), score, 1);
  EXPECT_EQ(again.path_W, r.path_W);
}

TEST(TcpViewpoint, TheBestScoreWhenNoPositionSeesAllAndTheReasonWhenNoneSeesAny) {
  const BoxWorld empty;
  const Eigen::Vector3d start(0, 0, 1);
  // Two targets no position sees both of: the one ahead (+x) is seen beyond x > 1, the other
  // never. The viewpoint sees one, and the search judged every reachable position for the other.
  TcpPathSearchParams params;
  params.cell = 0.5;
  params.max_evaluations = 20000;
  const ViewScore one = [](const Eigen::Vector3d& p, const Eigen::VectorXd&) { return p.x() > 1.0 ? 1 : 0; };
  const Aabb room = Box({-2, -2, 0.5}, {2, 2, 1.5});
  const TcpViewpointResult r = SearchTcpViewpoint(start, Eigen::VectorXd::Zero(1), room, params, empty.Function(), one, 2);
  ASSERT_TRUE(r.found) << r.why;
  EXPECT_EQ(r.score, 1);
  EXPECT_GT(r.path_W.back().x(), 1.0);
  EXPECT_NEAR(r.path_W.back().x(), 1.5, 1e-9) << "the nearest such grid position";
  const ViewScore none = [](const Eigen::Vector3d&, const Eigen::VectorXd&) { return 0; };
  const TcpViewpointResult n = SearchTcpViewpoint(start, Eigen::VectorXd::Zero(1), room, params, empty.Function(), none, 1);
  EXPECT_FALSE(n.found);
  EXPECT_THAT(n.why, HasSubstr("no position reachable keeping 0.25 m"));
  EXPECT_THAT(n.why, HasSubstr("every reachable one"));
  // A position seen only behind a closed wall is not reachable: not a viewpoint.
  BoxWorld closed{{Box({0.9, -5, -1}, {1.1, 5, 5})}};
  const TcpViewpointResult shut = SearchTcpViewpoint(start, Eigen::VectorXd::Zero(1), room, params, closed.Function(), one, 1);
  EXPECT_FALSE(shut.found) << shut.path_W.back().transpose();
}

// Guidance with the BoxWorld as its crane.
Guidance MakeGuidance(const BoxWorld& w, GuidanceParams params = {}) {
  params.enabled = true;
  return Guidance(params, kPeriod, kBounds, 0.05, w.Function());
}

// Feeds a motion until Observe reports a stall; returns the time it did, or -1.
template <typename Motion>
double FirstStall(Guidance* g, Motion&& p_of_t, double t_end) {
  for (double t = 0; t < t_end; t += kPeriod)
    if (g->Observe(p_of_t(t))) return t;
  return -1;
}

TEST(Guidance, AStallIsRestOrOscillationWithoutProgressNotACreepAlongAFace) {
  const BoxWorld empty;
  const Eigen::Vector3d goal(4.4, -0.4, 1.6), here(3.0, 0.9, 1.6);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(1);
  const GuidanceParams params;
  {
    Guidance g = MakeGuidance(empty);
    g.Start(goal, 0, here, q, 0);
    const double t = FirstStall(&g, [&](double) { return here; }, 20);
    EXPECT_NEAR(t, params.stall_window, 0.02) << "at rest: a stall once the window is full";
  }
  {
    Guidance g = MakeGuidance(empty);
    g.Start(goal, 0, here, q, 0);
    // Back and forth along y by ±0.2 m every 2 s, no nearer to the goal.
    const double t = FirstStall(&g, [](double t) { return Eigen::Vector3d(3.0, 0.9 + 0.2 * std::sin(M_PI * t), 1.6); }, 20);
    EXPECT_GT(t, 0) << "oscillating is a stall";
  }
  {
    Guidance g = MakeGuidance(empty);
    // Sliding at 5 cm/s at a constant distance from a goal below the path's middle: no progress,
    // but moving steadily; the APF is left to it.
    g.Start({3.5, -0.4, 1.6}, 0, here, q, 0);
    const double t = FirstStall(&g, [](double t) { return Eigen::Vector3d(3.0 + 0.05 * t, 0.9, 1.6); }, 20);
    EXPECT_LT(t, 0) << "a steady creep is not a stall";
  }
  {
    Guidance g = MakeGuidance(empty);
    g.Start(goal, 0, here, q, 0);
    const double t = FirstStall(&g, [&](double t) -> Eigen::Vector3d { return here + 0.03 * t * (goal - here).normalized(); }, 20);
    EXPECT_LT(t, 0) << "approaching the goal at 3 cm/s is progress";
  }
}

TEST(Guidance, ABlockedStraightWayIsPlannedAtTheStartAndTheTargetRunsAlongThePath) {
  BoxWorld w{{Box({-0.3, -1.0, 0}, {0.3, 1.0, 4})}};
  const Eigen::Vector3d start(-2, 0.2, 1.5), goal(2, -0.1, 1.5);
  Guidance g = MakeGuidance(w);
  g.Start(goal, 1, start, Eigen::VectorXd::Zero(1), 12.5);
  ASSERT_EQ(g.events().size(), 1u);
  EXPECT_EQ(g.events()[0].goal, 1);
  EXPECT_DOUBLE_EQ(g.events()[0].t, 12.5);
  EXPECT_THAT(g.events()[0].what, HasSubstr("the straight way does not keep 0.25 m"));
  EXPECT_THAT(g.events()[0].what, HasSubstr("around"));
  ASSERT_GE(g.path().size(), 3u);
  EXPECT_EQ(g.events()[0].via.size(), g.path().size() - 2);
  EXPECT_FALSE(g.on_final_target());
  EXPECT_NEAR((g.target() - start).norm(), g.params().lookahead, 1e-9) << "lookahead along the first segment";
  // Walk the TCP along the path: the target stays lookahead ahead of it, on the path, and ends
  // at the goal.
  const std::vector<Eigen::Vector3d> path = g.path();
  for (std::size_t i = 1; i < path.size(); ++i)
    for (double s = 0; s <= 1; s += 0.02) {
      const Eigen::Vector3d p = path[i - 1] + s * (path[i] - path[i - 1]);
      g.Observe(p);
      if (!g.on_final_target()) {
        EXPECT_LE((g.target() - p).norm(), g.params().lookahead + 1e-9);
        EXPECT_GE(w.Clearance(g.target()), 0.25 - 0.25 * 0.3);
      }
    }
  EXPECT_TRUE(g.on_final_target());
  EXPECT_EQ(g.target(), goal);

  // A clear straight way plans nothing: the goal is the target.
  const BoxWorld nothing;
  Guidance open = MakeGuidance(nothing);
  open.Start(goal, 0, start, Eigen::VectorXd::Zero(1), 0);
  EXPECT_TRUE(open.events().empty());
  EXPECT_EQ(open.target(), goal);
  EXPECT_TRUE(open.on_final_target());
}

TEST(Guidance, FailedSearchesAreLoggedWithTheReasonAndThePlanCountIsBounded) {
  BoxWorld closed{{Box({-0.2, -5, -1}, {0.2, 5, 5})}};
  GuidanceParams params;
  params.max_plans = 2;
  params.cell = 0.5;
  Guidance g = MakeGuidance(closed, params);
  const Eigen::Vector3d start(-1.5, 0, 1), goal(1.5, 0, 1);
  g.Start(goal, 0, start, Eigen::VectorXd::Zero(1), 0);
  ASSERT_EQ(g.events().size(), 1u);
  EXPECT_THAT(g.events()[0].what, HasSubstr("no path keeps"));
  EXPECT_THAT(g.events()[0].what, HasSubstr("the APF goes on alone"));
  EXPECT_EQ(g.target(), goal) << "no path: the goal stays the target";
  EXPECT_FALSE(g.Plan(start, Eigen::VectorXd::Zero(1), 5, "stalled"));
  EXPECT_FALSE(g.Plan(start, Eigen::VectorXd::Zero(1), 9, "stalled"));
  EXPECT_THAT(g.events().back().what, HasSubstr("max_plans 2"));
  // plan_at_start off: nothing at the start, even with the way blocked.
  params.plan_at_start = false;
  Guidance lazy = MakeGuidance(closed, params);
  lazy.Start(goal, 0, start, Eigen::VectorXd::Zero(1), 0);
  EXPECT_TRUE(lazy.events().empty());
}

TEST(Guidance, TheScenarioSectionChecksItsRangesAndNamesTheKey) {
  const std::string path = (std::filesystem::temp_directory_path() / "craneguard_guidance_test.yaml").string();
  for (const char* bad : {"stall_window: 0.1", "cell: 0.01", "clearance: -1", "lookahead: 9", "max_evaluations: 2", "max_plans: 11",
                          "self_clearance: 1.5"}) {
    {
      std::ofstream f(path);
      f << "guidance:\n  " << bad << "\n";
    }
    try {
      LoadGuidanceParams(path);
      ADD_FAILURE() << "no error for " << bad;
    } catch (const LoadError& e) {
      const std::string key = std::string(bad).substr(0, std::string(bad).find(':'));
      EXPECT_THAT(e.what(), HasSubstr("guidance." + key));
      EXPECT_THAT(e.what(), HasSubstr(path));
    }
  }
  {
    std::ofstream f(path);
    f << "guidance:\n  stall_windw: 4\n";
  }
  EXPECT_THROW(LoadGuidanceParams(path), LoadError);
  {
    std::ofstream f(path);
    f << "guidance:\n  enabled: true\n  max_plans: 3\n  clearance: 0.3\n  self_clearance: 0.15\n";
  }
  const GuidanceParams p = LoadGuidanceParams(path);
  EXPECT_TRUE(p.enabled);
  EXPECT_FALSE(GuidanceParams{}.enabled) << "off unless a scenario asks";
  EXPECT_EQ(p.max_plans, 3);
  EXPECT_DOUBLE_EQ(p.clearance, 0.3);
  EXPECT_DOUBLE_EQ(p.self_clearance, 0.15);
  EXPECT_EQ(GuidanceParams{}.self_clearance, 0.0) << "links judged against the environment only unless asked";
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace craneguard
