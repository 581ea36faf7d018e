// The live map: beams carve observed free space and occupy their end cells; the environment is
// the occupied cells and the unobserved cells bordering free space, kept in step incrementally
// with what a full recomputation gives.

#include "craneguard/environment/observed_space.h"

#include <algorithm>
#include <array>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "craneguard/common/error.h"

namespace craneguard {
namespace {

Scan OneBeam(const Eigen::Vector3d& o, const Eigen::Vector3d& p) {
  Scan s;
  s.origins_W.push_back(o);
  s.points.points = p.cast<float>();
  s.line.push_back(0);
  return s;
}

// The frontier and occupied sets recomputed from StateAt alone, over every cell.
void ExpectConsistent(const ObservedSpace& m) {
  const Eigen::Vector3i n = m.dims();
  const double r = m.resolution();
  auto centre = [&](int i, int j, int k) {
    return Eigen::Vector3d(m.area().min.x() + (i + 0.5) * r, m.area().min.y() + (j + 0.5) * r, m.area().min.z() + (k + 0.5) * r);
  };
  std::size_t occupied = 0, frontier = 0, free = 0;
  for (int k = 0; k < n.z(); ++k)
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) {
        const ObservedState s = m.StateAt(centre(i, j, k));
        occupied += s == ObservedState::kOccupied;
        free += s == ObservedState::kFree;
        bool border = false;
        const int d[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
        for (const auto& e : d) {
          const int a = i + e[0], b = j + e[1], c = k + e[2];
          if (a < 0 || b < 0 || c < 0 || a >= n.x() || b >= n.y() || c >= n.z()) continue;
          border = border || m.StateAt(centre(a, b, c)) == ObservedState::kFree;
        }
        const bool is_frontier = s == ObservedState::kUnobserved && border;
        frontier += is_frontier;
        ASSERT_EQ(m.IsFrontierAt(centre(i, j, k)), is_frontier) << "cell " << i << " " << j << " " << k;
      }
  std::size_t occupied_first = 0;
  const PointCloud cloud = m.EnvironmentCloud(&occupied_first);
  EXPECT_EQ(occupied_first, occupied);
  EXPECT_EQ(cloud.size(), occupied + frontier);
  // The counts, kept as the cells change, are the ones a pass over every cell gives.
  const std::size_t declared = m.DeclaredFreeCentres().size();
  EXPECT_EQ(m.Counts().frontier, frontier);
  EXPECT_EQ(m.Counts().occupied, occupied);
  EXPECT_EQ(m.Counts().declared_free, declared);
  EXPECT_EQ(m.Counts().free, free - declared);
  EXPECT_EQ(m.Counts().unobserved, m.Counts().cells - occupied - free);
}

TEST(ObservedSpace, ABeamCarvesFreeCellsAndOccupiesItsEnd) {
  ObservedSpace m(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 1, 1)}, 0.1);
  EXPECT_EQ(m.dims(), Eigen::Vector3i(20, 10, 10));
  EXPECT_EQ(m.EnvironmentCloud().size(), 0u) << "nothing observed: no free space, so no frontier";
  const ObservedSpaceUpdate u = m.Insert(OneBeam(Eigen::Vector3d(0.05, 0.55, 0.55), Eigen::Vector3d(1.55, 0.55, 0.55)), 100, 0);
  EXPECT_EQ(u.beams, 1u);
  for (double x = 0.05; x < 1.5; x += 0.1) EXPECT_EQ(m.StateAt(Eigen::Vector3d(x, 0.55, 0.55)), ObservedState::kFree) << x;
  EXPECT_EQ(m.StateAt(Eigen::Vector3d(1.55, 0.55, 0.55)), ObservedState::kOccupied);
  EXPECT_EQ(m.StateAt(Eigen::Vector3d(1.75, 0.55, 0.55)), ObservedState::kUnobserved) << "behind the return";
  EXPECT_EQ(m.StateAt(Eigen::Vector3d(0.55, 0.65, 0.55)), ObservedState::kUnobserved) << "beside the beam";
  EXPECT_TRUE(m.IsFrontierAt(Eigen::Vector3d(0.55, 0.65, 0.55))) << "unobserved next to free space";
  EXPECT_FALSE(m.IsFrontierAt(Eigen::Vector3d(0.55, 0.85, 0.55))) << "two cells from free space";
  ExpectConsistent(m);
}

TEST(ObservedSpace, ARangeLimitCarvesOnlyUpToItAndOccupiesNothing) {
  ObservedSpace m(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, 1, 1)}, 0.1);
  m.Insert(OneBeam(Eigen::Vector3d(0.05, 0.55, 0.55), Eigen::Vector3d(2.55, 0.55, 0.55)), 1.0, 0);
  EXPECT_EQ(m.StateAt(Eigen::Vector3d(0.85, 0.55, 0.55)), ObservedState::kFree);
  EXPECT_EQ(m.StateAt(Eigen::Vector3d(1.35, 0.55, 0.55)), ObservedState::kUnobserved);
  EXPECT_EQ(m.StateAt(Eigen::Vector3d(2.55, 0.55, 0.55)), ObservedState::kUnobserved) << "beyond the range: no hit";
  EXPECT_EQ(m.Counts().occupied, 0u);
}

TEST(ObservedSpace, ABeamFromOutsideTheAreaCarvesWhatItCrossesInside) {
  ObservedSpace m(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1)}, 0.1);
  // From far outside, through the whole box, ending beyond it.
  m.Insert(OneBeam(Eigen::Vector3d(-5, 0.55, 0.55), Eigen::Vector3d(5, 0.55, 0.55)), 100, 0);
  for (double x = 0.05; x < 1; x += 0.1) EXPECT_EQ(m.StateAt(Eigen::Vector3d(x, 0.55, 0.55)), ObservedState::kFree) << x;
  EXPECT_EQ(m.Counts().occupied, 0u) << "its return lies outside the map";
  ExpectConsistent(m);
}

TEST(ObservedSpace, OccupiedCellsTurnFreeOnlyAfterEnoughMissesAsOctoMapClamps) {
  ObservedSpace m(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 1, 1)}, 0.1);
  const Eigen::Vector3d o(0.05, 0.55, 0.55), wall(1.05, 0.55, 0.55), far(1.85, 0.55, 0.55);
  for (int i = 0; i < 20; ++i) m.Insert(OneBeam(o, wall), 100, 0);  // clamped at 3.5
  EXPECT_EQ(m.StateAt(wall), ObservedState::kOccupied);
  // Each miss takes 0.405 off: 3.5 / 0.405 → the 9th miss makes it free.
  int misses = 0;
  while (m.StateAt(wall) == ObservedState::kOccupied && misses < 50) {
    m.Insert(OneBeam(o, far), 100, 0);
    ++misses;
  }
  EXPECT_EQ(misses, 9);
  ExpectConsistent(m);
}

TEST(ObservedSpace, DeclaredFreeSpaceIsFreeUntilSeenOccupied) {
  ObservedSpace m(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 2, 2)}, 0.1);
  m.DeclareFree(Aabb{Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Vector3d(1.0, 1.0, 1.0)});
  EXPECT_EQ(m.StateAt(Eigen::Vector3d(0.75, 0.75, 0.75)), ObservedState::kFree);
  EXPECT_TRUE(m.IsFrontierAt(Eigen::Vector3d(0.45, 0.75, 0.75))) << "the declared region's surroundings bound it";
  EXPECT_EQ(m.Counts().declared_free, 125u);
  m.Insert(OneBeam(Eigen::Vector3d(0.05, 0.75, 0.75), Eigen::Vector3d(0.75, 0.75, 0.75)), 100, 0);
  EXPECT_EQ(m.StateAt(Eigen::Vector3d(0.75, 0.75, 0.75)), ObservedState::kOccupied) << "an observation wins";
  ExpectConsistent(m);
}

TEST(ObservedSpace, IncrementalUpdatesMatchAFullRecomputationOnRandomBeams) {
  ObservedSpace m(Aabb{Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1.2, 1.3)}, 0.07);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  m.DeclareFreeNear(Eigen::Vector3d(0.1, 0.2, 0.6), 0.3);
  for (int batch = 0; batch < 30; ++batch) {
    Scan s;
    for (int l = 0; l < 3; ++l) s.origins_W.push_back(Eigen::Vector3d(u(rng), u(rng), u(rng) + 0.5));
    std::vector<float> xyz;
    for (int b = 0; b < 40; ++b) {
      s.line.push_back(b % 3);
      for (int a = 0; a < 3; ++a) xyz.push_back(static_cast<float>(u(rng) + (a == 2 ? 0.5 : 0)));
    }
    s.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, 40);
    s.no_return_dir_W.push_back(Eigen::Vector3f(0, 0, 1));
    s.no_return_line.push_back(0);
    m.Insert(s, batch % 2 ? 1.2 : 100, 0.8);
  }
  EXPECT_GT(m.Counts().free, 100u);
  EXPECT_GT(m.Counts().occupied, 10u);
  ExpectConsistent(m);
}

TEST(ObservedSpace, ABeamObservesExactlyTheCellsItPassesThrough) {
  // 23 × 13 × 11 cells: not whole bricks of the storage, so the padding is exercised too.
  const Aabb area{Eigen::Vector3d(-0.3, 0.1, -0.2), Eigen::Vector3d(1.31, 1.01, 0.57)};
  const double res = 0.07;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.6, 1.6);
  for (int beam = 0; beam < 200; ++beam) {
    ObservedSpace m(area, res);
    ASSERT_EQ(m.dims(), Eigen::Vector3i(23, 13, 11));
    const Eigen::Vector3d o(u(rng), u(rng), u(rng)), p(u(rng), u(rng), u(rng));
    m.Insert(OneBeam(o, p), 100, 0);
    // Brute force: the cells a fine walk along the segment (inside the area) visits.
    std::set<std::array<int, 3>> walked;
    const int samples = 20000;
    for (int k = 0; k <= samples; ++k) {
      const Eigen::Vector3d x = o + (p - o) * (static_cast<double>(k) / samples);
      if (!area.Contains(x)) continue;
      std::array<int, 3> c{};
      for (int a = 0; a < 3; ++a) c[static_cast<std::size_t>(a)] = static_cast<int>(std::floor((x[a] - area.min[a]) / res));
      walked.insert(c);
    }
    std::size_t observed = 0;
    for (int k = 0; k < 11; ++k)
      for (int j = 0; j < 13; ++j)
        for (int i = 0; i < 23; ++i) {
          const Eigen::Vector3d centre = area.min + res * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
          const bool seen = m.StateAt(centre) != ObservedState::kUnobserved;
          observed += seen;
          if (walked.count({i, j, k})) EXPECT_TRUE(seen) << "beam " << beam << ": cell " << i << " " << j << " " << k << " crossed, not observed";
        }
    // A face-connected walk may add a cell where the segment passes within 1/20000 of an edge.
    EXPECT_LE(observed, walked.size() + 2) << "beam " << beam << " observed cells it does not cross";
    const ObservedSpaceCounts n = m.Counts();
    EXPECT_EQ(n.cells, 23u * 13u * 11u);
    EXPECT_EQ(n.free + n.occupied + n.declared_free + n.unobserved, n.cells);
    EXPECT_EQ(n.free + n.occupied, observed);
  }
}

TEST(ObservedSpace, BadGridsAreRefused) {
  EXPECT_THROW(ObservedSpace(Aabb{}, 0.1), ArgumentError);
  EXPECT_THROW(ObservedSpace(Aabb{Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()}, 0), ArgumentError);
  EXPECT_THROW(ObservedSpace(Aabb{Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(1000)}, 0.01), ArgumentError);
  Aabb nan{Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()};
  nan.max.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ObservedSpace(nan, 0.1), ArgumentError);
}

// Where a person could be unseen: unobserved space a body 0.3 m square and 1.0 m tall fits in,
// above the ground's 0.1 m surface layer. Everything is free but three unobserved blocks: a
// 0.5 m square pillar 1.5 m tall (a person fits), a 0.1 m wide slab as tall (the slivers between
// beam rows: no one fits), and a 0.5 m square block 0.6 m tall (a shadow lower than a crouching
// person). Only the pillar's frontier is listed, and all of its frontier within the band.
TEST(ObservedSpace, OnlyUnobservedSpaceABodyFitsInCouldHideAPerson) {
  ObservedSpace m(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, 2, 1.6)}, 0.05);
  const Aabb pillar{Eigen::Vector3d(0.5, 0.5, 0), Eigen::Vector3d(1.0, 1.0, 1.5)};
  const Aabb slab{Eigen::Vector3d(1.5, 0.5, 0), Eigen::Vector3d(1.6, 1.5, 1.5)};
  const Aabb low{Eigen::Vector3d(2.2, 0.5, 0), Eigen::Vector3d(2.7, 1.0, 0.6)};
  std::vector<Eigen::Vector3d> free;
  const Eigen::Vector3i n = m.dims();
  for (int k = 0; k < n.z(); ++k)
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) {
        const Eigen::Vector3d c((i + 0.5) * 0.05, (j + 0.5) * 0.05, (k + 0.5) * 0.05);
        if (!pillar.Contains(c) && !slab.Contains(c) && !low.Contains(c)) free.push_back(c);
      }
  Eigen::Matrix3Xd points(3, static_cast<Eigen::Index>(free.size()));
  for (std::size_t i = 0; i < free.size(); ++i) points.col(static_cast<Eigen::Index>(i)) = free[i];
  m.DeclareFreeNear(points, 0.001);
  const std::vector<Eigen::Vector3f> hidden = m.HiddenPersonFrontier(0.3, 0.1, 1.1);
  ASSERT_FALSE(hidden.empty());
  std::size_t expected = 0;  // the pillar's frontier cells in the band
  for (const Eigen::Vector3f& c : hidden) {
    EXPECT_TRUE(pillar.Contains(c.cast<double>())) << c.transpose();
    EXPECT_GE(c.z(), 0.1);
    EXPECT_LT(c.z(), 1.1);
  }
  for (int k = 0; k < n.z(); ++k)
    for (int j = 0; j < n.y(); ++j)
      for (int i = 0; i < n.x(); ++i) {
        const Eigen::Vector3d c((i + 0.5) * 0.05, (j + 0.5) * 0.05, (k + 0.5) * 0.05);
        if (pillar.Contains(c) && m.IsFrontierAt(c) && c.z() >= 0.1 && c.z() < 1.1) ++expected;
      }
  EXPECT_EQ(hidden.size(), expected);
  // Wider than the pillar, nobody fits; off, nothing is listed.
  EXPECT_TRUE(m.HiddenPersonFrontier(0.55, 0.1, 1.1).empty());
  EXPECT_TRUE(m.HiddenPersonFrontier(0.0, 0.1, 1.1).empty());
  // A band the low block reaches through: its frontier is listed too.
  const std::vector<Eigen::Vector3f> low_band = m.HiddenPersonFrontier(0.3, 0.1, 0.55);
  EXPECT_TRUE(std::any_of(low_band.begin(), low_band.end(), [&](const Eigen::Vector3f& c) { return low.Contains(c.cast<double>()); }));
  EXPECT_FALSE(std::any_of(low_band.begin(), low_band.end(), [&](const Eigen::Vector3f& c) { return slab.Contains(c.cast<double>()); }));
}

}  // namespace
}  // namespace craneguard
