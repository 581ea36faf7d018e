// Scanners on the crane and the live map: lidars fire in time from the moving links, the crane's
// own returns are filtered, and a run moves only through space observed (or declared) free.

#include "craneguard/sim/live_perception.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/scenario.h"
#include "test_paths.h"

namespace craneguard {
namespace {

TEST(SpinningLidar, EachColumnIsCastFromThePoseAtItsOwnTime) {
  // A wall 5 m ahead along x; the sensor moves along y at 2 m/s during one revolution.
  TriangleMesh wall;
  wall.vertices.resize(3, 4);
  wall.vertices << 5, 5, 5, 5, -50, 50, 50, -50, -50, -50, 50, 50;
  wall.triangles.resize(3, 2);
  wall.triangles << 0, 0, 1, 2, 2, 3;
  const RayCaster caster(wall);
  SpinningLidarConfig c;
  c.range_noise_sigma = 0;
  c.range_resolution = 0;
  SpinningLidar lidar(c);
  Scan scan;
  const auto pose = [](double t) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = Eigen::Vector3d(0, 2.0 * t, 1.0);
    return X;
  };
  const int fired = lidar.Fire(0.0, 0.1, pose, caster, &scan);
  EXPECT_EQ(fired, c.columns_per_revolution());
  ASSERT_EQ(scan.origins_W.size(), static_cast<std::size_t>(fired));
  for (int k = 0; k < fired; k += 97)
    EXPECT_NEAR(scan.origins_W[static_cast<std::size_t>(k)].y(), 2.0 * k * c.firing_period(), 1e-9) << "column " << k;
  ASSERT_GT(scan.points.size(), 0u);
  for (Eigen::Index i = 0; i < scan.points.points.cols(); ++i) EXPECT_NEAR(scan.points.points(0, i), 5.0, 1e-3);
  // The next call goes on where this one stopped: no column twice, none skipped.
  Scan more;
  EXPECT_EQ(lidar.Fire(0.1, 0.15, pose, caster, &more), fired / 2);
}

TEST(SpinningLidar, ValuesOutsideTheirRangesAreRefused) {
  SpinningLidarConfig c;
  c.beams = 0;
  EXPECT_THROW(SpinningLidar{c}, ArgumentError);
  c = {};
  c.rotation_rate_hz = 0;
  EXPECT_THROW(SpinningLidar{c}, ArgumentError);
}

Scenario LoadAt(const std::string& rel) { return Scenario::Load(test::SourcePath(rel)); }

TEST(LivePerception, WhatIsDeclaredFreeMustBeFreeInTheTrueScene) {
  // The beam is 0.13 m from the jib at the start: a start_free of 0.3 m would declare part of it free.
  Scenario s = LoadAt("scenarios/beam_lidar.yaml");
  s.perception.start_free = 0.3;
  RunOptions options;
  options.record = false;
  try {
    RunScenario(s, options);
    FAIL() << "a false declaration must not run";
  } catch (const LoadError& e) {
    EXPECT_NE(std::string(e.what()).find("perception.start_free"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'beam'"), std::string::npos) << e.what();
  }
}

TEST(LivePerception, OneScanMissesTheBeamAboveItsTopLineAndTheLiveMapDoesNot) {
  RunOptions options;
  options.record = false;
  // The one-scan map of today leaves the beam's cells free: the booms run into it.
  const RunResult blind = RunScenario(LoadAt("scenarios/beam_mast_only.yaml"), options);
  EXPECT_TRUE(blind.collided) << "the hazard this scene shows: " << blind.judge_min_clearance;
  // With the live map, with the lidars and with the mast scanner alone: never a contact, never
  // within d_safe. Here the jib starts 0.13 m under the beam and the space under the load is shaded
  // from every scanner, so the start itself is within d_safe (certified) of what the crane knows
  // or cannot see: such a run is refused before anything moves, naming the start; a run that goes
  // ahead stops or refuses where it cannot see.
  const Scenario s = LoadAt("scenarios/beam_lidar.yaml");
  Scenario mast = s;
  mast.perception.scanners.clear();
  int refused_at_start = 0;
  const Scenario* const scenarios[] = {&s, &mast};
  for (const Scenario* live : scenarios) {
    try {
      const RunResult seen = RunScenario(*live, options);
      EXPECT_FALSE(seen.collided);
      EXPECT_GE(seen.judge_min_clearance, s.controller.d_safe);
      EXPECT_FALSE(seen.judge.BelowDSafe());
      if (!seen.goals.empty() && !seen.goals[0].reached) EXPECT_EQ(seen.reason, FailureReason::kGoalUnreachable) << seen.failure;
    } catch (const LoadError& e) {
      ++refused_at_start;
      EXPECT_THAT(e.what(), ::testing::AllOf(::testing::HasSubstr("scenario.start"), ::testing::HasSubstr("d_safe"),
                                             ::testing::HasSubstr("certified")));
    }
  }
  EXPECT_GE(refused_at_start, 1) << "the jib starts within the certified d_safe of the beam the lidars see";

}

// A person walks along the obstacle's side and back while the crane works: the lidars on the
// crane see them where they are, the map forgets where they were within the policy's bound, the
// judge measures the separation, and the run stays clear of everything.
TEST(LivePerception, APersonWalkingPastIsSeenWhereTheyAreAndForgottenWhereTheyWere) {
  Scenario s = LoadAt("scenarios/paper_person.yaml");
  s.goals.resize(1);
  s.goals[0].time_limit = 13.0;  // the person's walk there and back
  RunOptions options;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  const Scene scene = LoadScene(s.scene);
  ASSERT_EQ(scene.moving.size(), 1u);
  const MovingBody& worker = scene.moving[0];
  EXPECT_FALSE(run.collided) << run.judge.min_clearance_pair;
  EXPECT_FALSE(run.judge.BelowDSafe());
  EXPECT_TRUE(std::isfinite(run.judge.min_person_separation));
  EXPECT_THAT(run.judge.min_person_separation_pair, ::testing::EndsWith("/worker"));
  const double pad = 0.5 * std::sqrt(3.0) * s.perception.resolution + 0.03;
  auto covers = [&](const Eigen::Vector3d& c, double t) {
    const Eigen::Vector3d p_B = worker.X_WB(t).inverse() * c;
    return std::abs(p_B.x()) <= worker.size.x() / 2 + pad && std::abs(p_B.y()) <= worker.size.y() / 2 + pad && p_B.z() <= worker.size.z() + pad;
  };
  // When the worker last covered a cell, up to t (a fine time grid over the walk).
  auto last_covered = [&](const Eigen::Vector3d& c, double t) {
    for (double u = t; u >= 0; u -= 0.005)
      if (covers(c, u)) return u;
    return -1.0;
  };
  int seen = 0;
  std::vector<double> ghosts;  // s from the worker leaving a cell to the map showing it free
  std::size_t kept = 0;
  for (const MapInterval& m : run.map_history) {
    if (m.kind != CellKind::kOccupied) continue;
    const Eigen::Vector3d c = m.centre_W.cast<double>();
    if (c.z() < 0.1 || c.y() > -1.2) continue;  // the floor, and the obstacle's side of the walk
    const double from = m.from_s;
    const double covered = last_covered(c, from);
    ASSERT_GE(covered, 0.0) << "occupied where the worker never was: " << c.transpose() << " from " << from << " s";
    seen += covers(c, from);
    // Forgotten once the worker has left the cell: within the ghost bound of a static lidar (9
    // merges that see through it, the batch in flight, a revolution) where the beams cross it at
    // every merge; the crane's lidars move and are 2.9° apart, so a cell may go some merges
    // without a beam through it, and its ghost lasts longer (the safe side).
    const double left = last_covered(c, std::min(m.to_s, s.goals[0].time_limit));
    if (std::isfinite(m.to_s)) {
      ghosts.push_back(m.to_s - left);
    } else if (left < s.goals[0].time_limit - 3.0) {
      ++kept;  // no beam has crossed it since: it stays occupied until one does
    }
  }
  ASSERT_GT(ghosts.size(), 20u);
  std::sort(ghosts.begin(), ghosts.end());
  const double median = ghosts[ghosts.size() / 2], p90 = ghosts[ghosts.size() * 9 / 10], worst = ghosts.back();
  std::cout << ghosts.size() << " cells the worker left were forgotten: ghost median " << median << " s, p90 " << p90 << " s, max "
            << worst << " s; " << kept << " left 3 s before the end are still occupied (out of the lidars' view since)\n";
  EXPECT_LE(median, 10 * s.perception.merge_period + 0.1 + 1e-6);
  EXPECT_LT(kept, ghosts.size() / 4);
  EXPECT_GT(seen, 100) << "cells seen occupied where the worker stood at the time";
}

// The history is bookkeeping beside the map: without it the map merges to the same cells.
TEST(LivePerception, WithoutItsHistoryTheMapIsTheSame) {
  const Scenario s = LoadAt("scenarios/paper_person.yaml");
  const RobotModel model = LoadUrdf(s.model);
  const Scene scene = LoadScene(s.scene);
  SamplerOptions sampling;
  sampling.num_points = 200;
  const std::vector<LinkCloud> clouds = SampleRobot(model, sampling);
  std::vector<const LinkCloud*> ptrs;
  for (const LinkCloud& c : clouds) ptrs.push_back(&c);
  const Eigen::VectorXd q0 = ScenarioStartConfiguration(s, model);
  LivePerception kept(s.perception, model, scene, ptrs, {}, q0, false, /*keep_history=*/true);
  LivePerception skipped(s.perception, model, scene, ptrs, {}, q0, false, /*keep_history=*/false);
  int merges = 0;
  for (double t = 0; t < 0.5; t += s.control_period) {
    const bool a = kept.Advance(t, t + s.control_period, q0, q0), b = skipped.Advance(t, t + s.control_period, q0, q0);
    ASSERT_EQ(a, b);
    merges += a;
  }
  ASSERT_GE(merges, 3);
  EXPECT_FALSE(kept.history().empty());
  EXPECT_TRUE(skipped.history().empty());
  EXPECT_TRUE(kept.Environment().cloud.points == skipped.Environment().cloud.points);
  EXPECT_EQ(kept.stats().counts.frontier, skipped.stats().counts.frontier);
  EXPECT_EQ(kept.stats().counts.free, skipped.stats().counts.free);
}

TEST(LivePerception, MovingBodiesNeedScannersOnTheCrane) {
  Scenario s = LoadAt("scenarios/paper_person.yaml");
  s.perception.scanners.clear();
  RunOptions options;
  options.record = false;
  try {
    RunScenario(s, options);
    FAIL() << "a person the crane cannot see move must not be run";
  } catch (const LoadError& e) {
    EXPECT_THAT(e.what(), ::testing::AllOf(::testing::HasSubstr("perception.scanners"), ::testing::HasSubstr("'worker'")));
  }
}

#ifndef CRANEGUARD_SANITIZED
TEST(LivePerception, TheCraneWithItsOwnLidarsReachesThePapersGoalsThroughObservedSpace) {
  const Scenario s = LoadAt("scenarios/paper_lidar.yaml");
  RunOptions options;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  ASSERT_EQ(run.goals.size(), 2u) << run.failure;
  EXPECT_TRUE(run.goals[0].reached);
  EXPECT_TRUE(run.goals[1].reached);
  EXPECT_FALSE(run.collided);
  EXPECT_GE(run.judge_min_clearance, s.controller.d_safe);
  EXPECT_FALSE(run.judge.BelowDSafe());
  EXPECT_GT(run.perception.merges, 100) << "the map is merged while the crane runs";
  EXPECT_GT(run.perception.counts.occupied, 0u);
  EXPECT_GT(run.perception.self_filtered, 0u) << "the lidars see the crane itself";
  // Nothing moves in this scene: nothing arrives, and the separation never stops the crane.
  EXPECT_TRUE(run.separation_kept);
  EXPECT_TRUE(run.protective_stops.empty()) << run.protective_stops.size() << " stops, the first by " << run.protective_stops[0].link
                                            << " at " << run.protective_stops[0].t << " s, " << run.protective_stops[0].distance << " m";
}

// The person walks in and along the crane's side while it works: the crane stops while they are
// within the separation, never moves with a link within the intrusion allowance of them, and
// reaches its goals once they have left.
TEST(LivePerception, TheCraneStopsForAPersonWithinTheSeparationAndGoesOnWhenTheyLeave) {
  const Scenario s = LoadAt("scenarios/paper_person.yaml");
  RunOptions options;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  ASSERT_TRUE(run.separation_kept);
  EXPECT_NEAR(run.separation.separation, (1.6 + s.controller.p_dot_max) * (run.separation.reaction_time + run.separation.stopping_time) + 0.85, 1e-12);
  EXPECT_FALSE(run.collided) << run.judge.min_clearance_pair;
  EXPECT_FALSE(run.judge.BelowDSafe());
  EXPECT_FALSE(run.judge.WithinSeparation()) << "moving within " << run.judge.separation << " m of the worker for "
                                             << run.judge.time_within_separation << " s";
  EXPECT_GE(run.protective_stops.size(), 1u) << "the worker comes within " << run.separation.separation << " m";
  for (const auto& stop : run.protective_stops) {
    EXPECT_LT(stop.distance, run.separation.separation);
    EXPECT_GT(stop.duration, 0.0);
  }
  ASSERT_EQ(run.goals.size(), 2u) << run.failure;
  EXPECT_TRUE(run.goals[0].reached) << run.failure;
  EXPECT_TRUE(run.goals[1].reached) << run.failure;
  for (const auto& stop : run.protective_stops) EXPECT_FALSE(stop.hidden) << "hidden space is off by default";
}
#endif

// With people.hidden_width on, the unobserved space behind the box, wide and tall enough to hide
// a crouching person and within the separation of the crane at its start, holds the crane: it
// stops at once, says why, and does not move for the goal's time.
TEST(LivePerception, UnobservedSpaceThatCouldHideAPersonWithinTheSeparationHoldsTheCrane) {
  Scenario s = LoadAt("scenarios/paper_lidar.yaml");
  s.people.hidden_width = 0.3;
  s.goals.resize(1);
  s.goals[0].time_limit = 1.0;
  RunOptions options;
  options.record = false;
  const RunResult run = RunScenario(s, options);
  ASSERT_EQ(run.protective_stops.size(), 1u) << run.failure;
  const auto& stop = run.protective_stops[0];
  EXPECT_TRUE(stop.hidden);
  EXPECT_EQ(stop.t, 0.0);
  EXPECT_LT(stop.distance, run.separation.separation);
  EXPECT_LE(stop.cell_W.z(), 0.1 + s.people.person_height + 0.05) << "within the band a hiding person spans";
  EXPECT_EQ(run.protective_stop_cycles, run.cycles);
  ASSERT_EQ(run.goals.size(), 1u);
  EXPECT_FALSE(run.goals[0].reached);
  EXPECT_EQ(run.reason, FailureReason::kProtectiveStop);
  EXPECT_FALSE(run.collided);
}

}  // namespace
}  // namespace craneguard
