// The live map forgets and sees anew: a person who walks away leaves occupied cells behind for a
// bounded time only (the ghost), and a person who arrives in observed-free space shows in the map
// within a bounded time (the missing time). Measured with a spinning lidar above a floor, the
// bodies moving in the ray caster as the simulation moves them.

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <unordered_map>

#include <gtest/gtest.h>

#include "craneguard/environment/moving_body.h"
#include "craneguard/environment/observed_space.h"
#include "craneguard/environment/ray_caster.h"
#include "craneguard/environment/spinning_lidar.h"

namespace craneguard {
namespace {

TriangleMesh Floor(double half) {
  TriangleMesh m;
  m.vertices.resize(3, 4);
  m.vertices << -half, half, half, -half, -half, -half, half, half, 0, 0, 0, 0;
  m.triangles.resize(3, 2);
  m.triangles << 0, 0, 1, 2, 2, 3;
  return m;
}

MovingBody Person(const std::string& name, std::vector<Waypoint> path, double appear = -std::numeric_limits<double>::infinity()) {
  MovingBody b;
  b.name = name;
  b.path = std::move(path);
  b.appear_s = appear;
  b.mesh_B = MovingBodyMesh(b.size);
  return b;
}

// Whether the cell centre c lies within `pad` of the body's box at t.
bool Covers(const MovingBody& b, double t, const Eigen::Vector3d& c, double pad) {
  if (!b.PresentAt(t)) return false;
  const Eigen::Vector3d p_B = b.X_WB(t).inverse() * c;
  const Eigen::Vector3d half = b.size / 2;
  return std::abs(p_B.x()) <= half.x() + pad && std::abs(p_B.y()) <= half.y() + pad && p_B.z() >= -pad && p_B.z() <= b.size.z() + pad;
}

TEST(MapForgetting, AWalkedAwayPersonsGhostAndANewPersonsAbsenceAreBounded) {
  // A: stands 3 m from the lidar's foot from the start (what the first scans see: structure to
  // the map) for 2 s, then walks away sideways at 1.6 m/s.
  // B: appears at 3.0 s, 3 m away on the other side, in space the lidar has seen free for 3 s
  // (what arrives), stands there until 4.5 s and walks away too.
  const std::vector<MovingBody> people = {
      Person("A", {{0.0, {3, 0, 0}}, {2.0, {3, 0, 0}}, {2.0 + 5.0 / 1.6, {3, 5, 0}}}),
      Person("B", {{3.0, {-3, 1, 0}}, {4.5, {-3, 1, 0}}, {4.5 + 4.0 / 1.6, {-3, 5, 0}}}, 3.0),
  };
  std::vector<TriangleMesh> meshes;
  for (const MovingBody& b : people) meshes.push_back(b.mesh_B);
  RayCaster caster(Floor(30), {}, meshes);
  SpinningLidarConfig c;
  c.beams = 32;
  c.elevation_min = -50 * M_PI / 180;
  c.elevation_max = 10 * M_PI / 180;
  c.azimuth_step = 0.5 * M_PI / 180;
  SpinningLidar lidar(c);
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
  X_WS.translation() = Eigen::Vector3d(0, 0, 2.5);
  const double res = 0.05, merge_period = 0.1, step = 0.01;
  ObservedSpace map(Aabb{Eigen::Vector3d(-6, -6, -0.025), Eigen::Vector3d(6, 6, 2.5)}, res);
  // A cell counts as the person's while its centre lies within this of the person's box: the
  // cell's half-diagonal and 3σ of the range noise.
  const double pad = map.cell_half_diagonal() + 3 * c.range_noise_sigma;

  std::unordered_map<int64_t, std::pair<double, int>> last_covered;  // cell → when and which person last covered it
  auto key = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3i k = ((p - map.area().min) / res).array().floor().cast<int>();
    return (static_cast<int64_t>(k.z()) * 1000 + k.y()) * 1000 + k.x();
  };
  double ghost = 0, ghost_arrived = 0, b_seen_at = std::numeric_limits<double>::quiet_NaN();
  int merges_a_walking = 0, merges_a_in_map = 0;
  Scan pending;
  for (int n = 0; n < 750; ++n) {
    const double t0 = n * step, t1 = t0 + step;
    std::vector<Eigen::Isometry3d> poses;
    std::vector<bool> present;
    for (const MovingBody& b : people) {
      poses.push_back(b.X_WB(t1));
      present.push_back(b.PresentAt(t1));
      // Every cell the body covers now, for the ghost's age.
      if (!b.PresentAt(t1)) continue;
      // The cells around its base, by grid index (centres at area.min + (k + 1/2) res).
      const Eigen::Vector3d base = b.X_WB(t1).translation();
      const Eigen::Vector3i lo = ((base - Eigen::Vector3d(0.5, 0.5, 0) - map.area().min) / res).array().floor().cast<int>();
      const Eigen::Vector3i hi = ((base + Eigen::Vector3d(0.5, 0.5, b.size.z() + 0.2) - map.area().min) / res).array().floor().cast<int>();
      for (int k = std::max(lo.z(), 0); k <= hi.z(); ++k)
        for (int j = lo.y(); j <= hi.y(); ++j)
          for (int i = lo.x(); i <= hi.x(); ++i) {
            const Eigen::Vector3d centre = map.area().min + (Eigen::Vector3d(i, j, k).array() + 0.5).matrix() * res;
            if (Covers(b, t1, centre, pad)) last_covered[key(centre)] = {t1, static_cast<int>(&b - people.data())};
          }
    }
    caster.SetMoverPoses(poses, present);
    lidar.Fire(t0, t1, [&X_WS](double) { return X_WS; }, caster, &pending);
    if ((n + 1) % static_cast<int>(merge_period / step + 0.5) != 0) continue;
    map.Insert(pending, 12.0, 12.0, t1);
    pending = Scan{};
    std::size_t occupied_points = 0;
    const PointCloud cloud = map.EnvironmentCloud(&occupied_points);
    const std::vector<float> seen = map.EnvironmentSeenTimes();
    ASSERT_EQ(seen.size(), cloud.size());
    bool a_in_map = false;
    for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(occupied_points); ++i) {
      const Eigen::Vector3d p = cloud.PointInW(i);
      EXPECT_LE(seen[static_cast<std::size_t>(i)], t1 + 1e-6);
      if (p.z() < 0.1) continue;  // the floor
      a_in_map = a_in_map || Covers(people[0], t1, p, pad);
      if (std::isnan(b_seen_at) && Covers(people[1], t1, p, pad)) b_seen_at = t1;
      if (Covers(people[0], t1, p, pad) || Covers(people[1], t1, p, pad)) continue;
      // Occupied where nobody is: a ghost, as old as the time since a person last covered it.
      const auto it = last_covered.find(key(p));
      ASSERT_NE(it, last_covered.end()) << "an occupied cell nobody ever stood in, at " << p.transpose() << " at " << t1 << " s, A at " << people[0].X_WB(t1).translation().transpose();
      double& g = it->second.second == 0 ? ghost : ghost_arrived;
      g = std::max(g, t1 - it->second.first);
    }
    if (t1 > 2.0 && people[0].X_WB(t1).translation().y() < 4.5) {
      ++merges_a_walking;
      merges_a_in_map += a_in_map;
    }
  }
  const double missing = b_seen_at - 3.0;
  std::cout << "ghost of a walked-away person: " << ghost << " s seen from the start, " << ghost_arrived
            << " s arrived later; a new person missing from the map for " << missing << " s\n";
  RecordProperty("ghost_s", std::to_string(ghost));
  RecordProperty("ghost_arrived_s", std::to_string(ghost_arrived));
  RecordProperty("missing_s", std::to_string(missing));
  // The policy's bounds (one observation per cell per merge): a cell of structure at the upper
  // clamp turns free after ceil(3.5 / 0.405) = 9 merges that see through it; a cell at the lower clamp turns
  // occupied at the first merge that hits it (ceil(0.8 / 0.847) = 1). One merge period more for
  // the batch in flight, and one more for a revolution that starts just after the event.
  const OccupancyModel model;
  const double to_free = std::ceil(model.clamp_max / -model.log_odds_miss);
  const double to_occupied = std::ceil(-model.clamp_min / model.log_odds_hit);
  EXPECT_GT(ghost, 0.0) << "the map keeps a walked-away person for a while";
  EXPECT_LE(ghost, (to_free + 1) * merge_period + 1.0 / c.rotation_rate_hz + 1e-6);
  // What arrived is clamped lower: ceil(1.2 / 0.405) = 3 merges that see through it.
  const double arrived_to_free = std::ceil(model.clamp_max_arrived / -model.log_odds_miss);
  EXPECT_LE(ghost_arrived, (arrived_to_free + 1) * merge_period + 1.0 / c.rotation_rate_hz + 1e-6);
  ASSERT_FALSE(std::isnan(b_seen_at)) << "the arriving person never showed in the map";
  EXPECT_LE(missing, (to_occupied + 1) * merge_period + 1.0 / c.rotation_rate_hz + 1e-6);
  // While walking, the person is in the map at every merge (the cells they walk into are hit).
  EXPECT_GT(merges_a_walking, 20);
  EXPECT_EQ(merges_a_in_map, merges_a_walking);
}

}  // namespace
}  // namespace craneguard
