// The strict judge: signed distances, a link wholly inside an obstacle, link–link pairs.

#include "craneguard/sim/judge.h"

#include <map>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

TEST(Judge, SignedPointDistanceIsNegativeInside) {
  const TriangleMesh box = MakeBoxMesh({1.0, 2.0, 4.0});
  EXPECT_NEAR(Judge::SignedPointDistance(box, Eigen::Vector3d::Zero()), -0.5, 1e-12);
  EXPECT_NEAR(Judge::SignedPointDistance(box, Eigen::Vector3d(0.3, 0, 0)), -0.2, 1e-12);
  EXPECT_NEAR(Judge::SignedPointDistance(box, Eigen::Vector3d(1.5, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(Judge::SignedPointDistance(box, Eigen::Vector3d(1.5, 1.0 + 1.0, 0)), std::sqrt(2.0), 1e-12);
  EXPECT_TRUE(Judge::Inside(MakeCylinderMesh(0.1, 2.0), Eigen::Vector3d(0.05, 0, 0.9)));
  EXPECT_FALSE(Judge::Inside(MakeCylinderMesh(0.1, 2.0), Eigen::Vector3d(0.15, 0, 0.0)));
}

struct Crane {
  RobotModel model = LoadUrdf(test::CraneUrdf());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  KinematicsData kin{model};
  Crane() {
    q << 0.0, 0.5, -1.2, 0.3, 0, 0;
    SetPlumbPassiveAngles(model, &q);
    ComputeForwardKinematics(model, q, &kin);
  }
  Eigen::Vector3d LinkCentre(const std::string& name) const {
    const int l = model.FindLink(name);
    const TriangleMesh& m = model.link(l).collision_mesh;
    return kin.X_WL[static_cast<std::size_t>(l)] * (0.5 * (m.BoundsMin() + m.BoundsMax()));
  }
};

Scene BoxScene(const Eigen::Vector3d& centre, const Eigen::Vector3d& size) {
  Scene s;
  SceneObject o;
  o.name = "box";
  o.type = "box";
  o.mesh_W = MakeBoxMesh(size);
  o.mesh_W.vertices.colwise() += centre;
  s.objects.push_back(o);
  return s;
}

// A surface distance alone reads a link wholly inside an obstacle as clear; the judge does not.
TEST(Judge, LinkWhollyInsideAnObstacleIsAPenetration) {
  Crane c;
  const Eigen::Vector3d centre = c.LinkCentre("grabber");
  Judge judge(c.model, BoxScene(centre, {3.0, 3.0, 3.0}), CollisionRules{});
  // The grabber's box reaches at most ~0.5 m from its centre: the 3 m box swallows it whole.
  const double clearance = judge.Evaluate(c.q, 1.5);
  EXPECT_LT(clearance, -0.9);
  EXPECT_THAT(judge.stats().deepest_penetration_pair, ::testing::HasSubstr("/box"));
  EXPECT_NEAR(judge.stats().deepest_penetration, -clearance, 1e-12);
  EXPECT_EQ(judge.stats().deepest_penetration_time, 1.5);
  EXPECT_EQ(judge.stats().steps_in_contact, 1);
}

TEST(Judge, ClearOfAFarBoxAndChecksLinkAgainstLink) {
  Crane c;
  Judge judge(c.model, BoxScene(Eigen::Vector3d(20, 20, 1), {1, 1, 1}), CollisionRules{});
  EXPECT_GT(judge.Evaluate(c.q, 0.0), 0.0);
  EXPECT_TRUE(judge.stats().deepest_penetration_pair.empty());
  bool link_link = false;
  for (int i = 0; i < judge.num_pairs(); ++i) link_link = link_link || judge.pair_name(i) == "boom/grabber";
  EXPECT_TRUE(link_link) << "the grabber can swing into the boom: the pair must be judged";
}

// Near a surface the judge is exact: a box face 0.02 m under the grabber's lowest point (nearer
// than any link–link pair at this pose).
TEST(Judge, ExactNearTheSurface) {
  Crane c;
  const int l = c.model.FindLink("grabber");
  const TriangleMesh& m = c.model.link(l).collision_mesh;
  Eigen::Vector3d lowest = Eigen::Vector3d::Constant(1e9);
  for (Eigen::Index i = 0; i < m.vertices.cols(); ++i) {
    const Eigen::Vector3d p = c.kin.X_WL[static_cast<std::size_t>(l)] * m.vertices.col(i);
    if (p.z() < lowest.z()) lowest = p;
  }
  // A small block right under the grabber's lowest vertex, its top 0.02 m below it.
  Judge judge(c.model, BoxScene(Eigen::Vector3d(lowest.x(), lowest.y(), lowest.z() - 0.02 - 0.5), {0.1, 0.1, 1}), CollisionRules{});
  EXPECT_NEAR(judge.Evaluate(c.q, 0.0), 0.02, 1e-6);
  EXPECT_THAT(judge.stats().min_clearance_pair, ::testing::HasSubstr("/box"));
}

// The judge skips a pair only when its motion bound proves the pair cannot be the step's, the
// cycle's or the run's smallest: every value it returns equals a full evaluation's (a fresh judge
// has no history, so it computes every pair), along a motion that sweeps the crane past a box
// and through contact, with cycles of ten steps.
TEST(Judge, SkippingPairsByTheirMotionBoundChangesNoResult) {
  Crane c;
  const Eigen::Vector3d centre = c.LinkCentre("grabber") + Eigen::Vector3d(0.0, 0.9, 0.0);
  const Scene scene = BoxScene(centre, {0.8, 0.8, 3.0});
  Judge judge(c.model, scene, CollisionRules{});
  double cycle_full = std::numeric_limits<double>::infinity(), run_full = cycle_full;
  int contact_steps = 0;
  for (int k = 0; k <= 300; ++k) {
    Eigen::VectorXd q = c.q;
    q[0] = 0.6 * std::sin(k * 0.02);          // slew past the box and back
    q[3] = 0.3 + 0.2 * std::sin(k * 0.046);   // telescope in and out
    q[4] = 0.2 * std::sin(k * 0.1);           // the grabber swinging
    const double t = k * 0.001;
    Judge fresh(c.model, scene, CollisionRules{});
    const double full = fresh.Evaluate(q, t);
    ASSERT_EQ(judge.Evaluate(q, t), full) << "step " << k;
    cycle_full = std::min(cycle_full, full);
    run_full = std::min(run_full, full);
    contact_steps += full <= 0;
    if (k % 10 == 9) {
      ASSERT_EQ(judge.TakeCycleMin(), cycle_full) << "cycle ending at step " << k;
      cycle_full = std::numeric_limits<double>::infinity();
    }
  }
  EXPECT_EQ(judge.stats().min_clearance, run_full);
  EXPECT_EQ(judge.stats().steps_in_contact, contact_steps);
  EXPECT_GT(contact_steps, 0) << "the motion should reach the box";
  EXPECT_LT(contact_steps, 300) << "and leave it";
}

// d_safe measured: along the same sweep past the box, every step below d_safe and every pair's
// steps, time and deepest value below it equal what a fresh judge (which computes every pair)
// finds step by step, although the running judge skips pairs by their motion bounds.
TEST(Judge, BelowDSafeIsCountedPerPairExactlyAsAFullEvaluationFindsIt) {
  Crane c;
  const Eigen::Vector3d centre = c.LinkCentre("grabber") + Eigen::Vector3d(0.0, 0.9, 0.0);
  const Scene scene = BoxScene(centre, {0.8, 0.8, 3.0});
  const double d_safe = 0.08, dt = 0.001;
  Judge judge(c.model, scene, CollisionRules{});
  judge.MeasureBelow(d_safe);
  std::map<std::string, std::pair<int, double>> expected;  // pair → steps, deepest
  int steps_below = 0, steps = 0;
  for (int k = 0; k <= 300; k += 3, ++steps) {
    Eigen::VectorXd q = c.q;
    q[0] = 0.6 * std::sin(k * 0.02);
    q[3] = 0.3 + 0.2 * std::sin(k * 0.046);
    q[4] = 0.2 * std::sin(k * 0.1);
    Judge fresh(c.model, scene, CollisionRules{});
    fresh.MeasureBelow(d_safe);
    fresh.Evaluate(q, k * dt);
    judge.Evaluate(q, k * dt);
    steps_below += fresh.stats().steps_below_d_safe;
    for (const auto& b : fresh.stats().below_d_safe) {
      auto [it, added] = expected.try_emplace(b.pair, 0, b.min_clearance);
      ++it->second.first;
      it->second.second = std::min(it->second.second, b.min_clearance);
    }
  }
  ASSERT_GT(steps_below, 0) << "the motion should come within d_safe of the box";
  ASSERT_TRUE(expected.count("grabber/box")) << "the grabber should come within d_safe of the box";
  ASSERT_LT(expected["grabber/box"].first, steps) << "and leave it";
  const JudgeStats& s = judge.stats();
  EXPECT_EQ(s.d_safe, d_safe);
  EXPECT_EQ(s.steps_below_d_safe, steps_below);
  EXPECT_TRUE(s.BelowDSafe());
  ASSERT_EQ(s.below_d_safe.size(), expected.size());
  for (const auto& b : s.below_d_safe) {
    ASSERT_TRUE(expected.count(b.pair)) << b.pair;
    EXPECT_EQ(b.steps, expected[b.pair].first) << b.pair;
    EXPECT_EQ(b.min_clearance, expected[b.pair].second) << b.pair;
    EXPECT_LE(b.time_s, b.steps * 3 * dt + 1e-12) << b.pair;
    EXPECT_GE(b.time_s, (b.steps - 1) * 3 * dt - 1e-12) << b.pair << ": each step below counts its duration";
  }
  // A box far away is never listed (the links' designed contacts are, without collision rules).
  Judge far(c.model, BoxScene(Eigen::Vector3d(20, 20, 1), {1, 1, 1}), CollisionRules{});
  far.MeasureBelow(d_safe);
  far.Evaluate(c.q, 0.0);
  for (const auto& b : far.stats().below_d_safe) EXPECT_THAT(b.pair, ::testing::Not(::testing::HasSubstr("/box")));
}

// A person walks through the standing crane's grabber, appearing and disappearing on the way:
// the running judge (which skips pairs by their motion bounds and leaves out absent bodies)
// agrees at every step with a fresh one, finds the contact, and measures the separation.
TEST(Judge, AMovingPersonIsJudgedWhereTheyAreWhileTheyArePresent) {
  Crane c;
  const Eigen::Vector3d g = c.LinkCentre("grabber");
  Scene scene = BoxScene(Eigen::Vector3d(20, 20, 1), {1, 1, 1});
  MovingBody person;
  person.name = "worker";
  person.path = {{0.0, g + Eigen::Vector3d(-3, 0, -0.9)}, {4.0, g + Eigen::Vector3d(3, 0, -0.9)}};  // 1.5 m/s
  person.appear_s = 0.5;
  person.disappear_s = 3.5;
  person.mesh_B = MovingBodyMesh(person.size);
  scene.moving.push_back(person);
  const double separation = 1.0;
  Judge judge(c.model, scene, CollisionRules{});
  judge.MeasureSeparation(separation);
  int within = 0, present_steps = 0;
  double nearest = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= 400; k += 4) {
    const double t = k * 0.01;
    Judge fresh(c.model, scene, CollisionRules{});
    ASSERT_EQ(judge.Evaluate(c.q, t), fresh.Evaluate(c.q, t)) << "t " << t;
    const double s = fresh.stats().min_person_separation;
    if (t < 0.5 || t >= 3.5) {
      EXPECT_TRUE(fresh.stats().min_person_separation_pair.empty()) << "absent at " << t << " s";
      continue;
    }
    ++present_steps;
    ASSERT_TRUE(std::isfinite(s)) << t;
    within += s < separation;
    nearest = std::min(nearest, s);
    // Its box holds the grabber's centre while |x_person - x_grabber| ≤ 0.25 m.
    if (std::abs(-3 + 1.5 * t) < 0.2) EXPECT_LT(s, 0.0) << "the person walks into the grabber at " << t << " s";
    if (std::abs(-3 + 1.5 * t) > 2.5) EXPECT_GT(s, 0.5) << t;
  }
  const JudgeStats& st = judge.stats();
  EXPECT_EQ(present_steps, 75);
  EXPECT_EQ(st.min_person_separation, nearest);
  EXPECT_LT(st.min_clearance, 0.0);
  EXPECT_THAT(st.min_person_separation_pair, ::testing::EndsWith("/worker"));
  EXPECT_EQ(st.steps_within_separation, within);
  EXPECT_GT(within, 0);
  EXPECT_LT(within, present_steps);
}

}  // namespace
}  // namespace craneguard
