// Speed and separation: the separation's terms, the distance from the links' boxes to what
// arrived (against brute force), the people zones, and what counts as arrived in the map.

#include "craneguard/sim/people_separation.h"

#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "craneguard/environment/observed_space.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "test_paths.h"

namespace craneguard {
namespace {

TEST(PeopleSeparation, TheSeparationIsIso13855sSumWithItsTermsDerivedFromTheCrane) {
  PeopleParams p;
  // 10 Hz lidars merged every 0.1 s, a 10 ms cycle; a 0.3 s stop ramp, a 10 ms valve delay and a
  // 0.12 s lag; the TCP at most 0.35 m/s.
  const SeparationTerms t = ResolveSeparation(p, 0.1, 0.1, 0.01, 0.3, 0.01, 0.12, 0.35);
  EXPECT_NEAR(t.reaction_time, 0.21, 1e-12);
  EXPECT_NEAR(t.stopping_time, 0.79, 1e-12);
  EXPECT_NEAR(t.separation, (1.6 + 0.35) * 1.0 + 0.85, 1e-12);
  p.reaction_time = 0.5;
  p.stopping_time = 2.0;
  p.intrusion = 0.2;
  p.approach_speed = 1.0;
  EXPECT_NEAR(ResolveSeparation(p, 0.1, 0.1, 0.01, 0.3, 0.01, 0.12, 0.35).separation, 1.35 * 2.5 + 0.2, 1e-12);
}

TEST(PeopleSeparation, NearestIsTheBruteForceDistanceFromTheLinksBoxesToTheCellsInAZone) {
  const RobotModel model = LoadUrdf(test::CraneUrdf());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);  // slew, lift, fold, telescope, two swing angles
  q.head(4) << 0.3, 0.5, -1.2, 0.3;
  SetPlumbPassiveAngles(model, &q);
  KinematicsData kin(model);
  ComputeForwardKinematics(model, q, &kin);
  std::vector<int> links;
  for (const char* name : {"boom", "jib", "extension", "grabber"}) links.push_back(model.FindLink(name));
  const Aabb zone{Eigen::Vector3d(-10, -10, 0), Eigen::Vector3d(10, 0, 2.5)};  // y < 0, below 2.5 m
  PeopleSeparation sep(model, links, {zone});
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-6, 6), h(0, 4);
  std::vector<Eigen::Vector3f> cells;
  for (int i = 0; i < 400; ++i) cells.emplace_back(u(rng), u(rng), h(rng));
  sep.SetArrived(cells);
  double expected = std::numeric_limits<double>::infinity();
  std::size_t in_zone = 0;
  for (const Eigen::Vector3f& c : cells) {
    if (!zone.Contains(c.cast<double>())) continue;
    ++in_zone;
    for (int l : links) {
      const TriangleMesh& m = model.link(l).collision_mesh;
      const Eigen::Vector3d p_L = kin.X_WL[static_cast<std::size_t>(l)].inverse() * c.cast<double>();
      // The box's distance as the sum over axes of what lies outside it.
      double d_sq = 0;
      for (int a = 0; a < 3; ++a) {
        const double out = std::max({m.BoundsMin()[a] - p_L[a], 0.0, p_L[a] - m.BoundsMax()[a]});
        d_sq += out * out;
      }
      expected = std::min(expected, std::sqrt(d_sq));
    }
  }
  ASSERT_GT(in_zone, 50u);
  EXPECT_EQ(sep.arrived(), in_zone);
  int link = -1;
  Eigen::Vector3f cell;
  EXPECT_NEAR(sep.Nearest(kin, &link, &cell), expected, 1e-9);
  EXPECT_TRUE(zone.Contains(cell.cast<double>()));
  EXPECT_NE(std::find(links.begin(), links.end(), link), links.end());
  sep.SetArrived({});
  EXPECT_EQ(sep.Nearest(kin, nullptr, nullptr), std::numeric_limits<double>::infinity());
}

Scan Beam(const Eigen::Vector3d& o, const Eigen::Vector3d& p) {
  Scan s;
  s.origins_W.push_back(o);
  s.points.points = p.cast<float>();
  s.line.push_back(0);
  return s;
}

TEST(PeopleSeparation, ArrivedIsOccupiedWhereThreeBatchesHadSeenThroughAwayFromStructure) {
  ObservedSpace m(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, 1, 1)}, 0.1);
  const Eigen::Vector3d o(0.05, 0.55, 0.25), wall(1.05, 0.55, 0.25), far(2.55, 0.55, 0.25);
  // Rows of cells along x: two above the wall's cell, the one next to it, and one higher up.
  const Eigen::Vector3d up(0, 0, 0.2), beside(0, 0, 0.1), early(0, 0, 0.5);
  // One batch: the row's beam and its neighbours on either side (y ± 0.1), so each row's cells
  // have observed neighbours on their own level, as in a scanned area.
  auto beam = [&](const Eigen::Vector3d& row, const Eigen::Vector3d& end) {
    Scan s;
    for (double dy : {-0.1, 0.0, 0.1}) s.Append(Beam(o + row + Eigen::Vector3d(0, dy, 0), end + row + Eigen::Vector3d(0, dy, 0)));
    m.Insert(s, 100, 0);
  };
  beam(Eigen::Vector3d::Zero(), wall);  // first seen occupied: structure, what was there
  EXPECT_TRUE(m.ArrivedCentres().empty());
  for (const Eigen::Vector3d& row : {up, beside, early}) {
    beam(row, far);  // seen through once
    beam(row, far);  // twice: at the lower clamp
  }
  beam(early, wall);  // hit after two batches seeing through: not yet free with confidence
  EXPECT_TRUE(m.ArrivedCentres().empty());
  EXPECT_EQ(m.StateAt(wall + early), ObservedState::kOccupied);
  for (const Eigen::Vector3d& row : {up, beside}) beam(row, far);  // seen through at the clamp: free with confidence
  for (int k = 0; k < 5; ++k) beam(early, far);                    // free again, and at the clamp, but structure for good
  // Something stands at x = 1.05 in every row now: arrived two rows above the wall's cell;
  // beside the wall's cell it is that surface's range noise; the early row's cell is structure.
  for (const Eigen::Vector3d& row : {up, beside, early}) beam(row, wall);
  EXPECT_EQ(m.StateAt(wall + beside), ObservedState::kOccupied);
  EXPECT_EQ(m.StateAt(wall + early), ObservedState::kOccupied);
  const std::vector<Eigen::Vector3f> arrived = m.ArrivedCentres();
  // Its neighbours at y ± 0.1 are beside unobserved space on their own level (y ± 0.2): a
  // surface's edge to the map, not listed.
  ASSERT_EQ(arrived.size(), 1u);
  EXPECT_TRUE(arrived[0].isApprox((wall + up).cast<float>()));
}

// Beams grazing the ground cross its surface cells and range noise then puts floor hits into
// them: an "arrival" the map cannot tell from a person's feet. The separation counts what arrives
// above the ground's 0.1 m surface layer (a person's body), not in it. A column of beams straight
// down, three batches carving through the floor layer to below the grid, then a batch ending in
// the floor layer: those cells arrive in the map, and SetFromMap leaves them out; the same
// column ending at 0.5 m height instead is kept.
TEST(PeopleSeparation, TheGroundsSurfaceLayerIsNotAnArrival) {
  const RobotModel model = LoadUrdf(test::CraneUrdf());
  const std::vector<int> links = {model.FindLink("grabber")};
  for (const double end_z : {0.02, 0.5}) {
    ObservedSpace m(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 2, 1)}, 0.05);
    auto column = [&](double z) {
      Scan s;
      for (double x = 0.6; x <= 1.4; x += 0.025)
        for (double y = 0.6; y <= 1.4; y += 0.025) s.Append(Beam(Eigen::Vector3d(x, y, 0.95), Eigen::Vector3d(x, y, z)));
      m.Insert(s, 100, 0);
    };
    for (int k = 0; k < 3; ++k) column(-0.5);  // seen through, to the lower clamp and once more
    column(end_z);
    const std::vector<Eigen::Vector3f> arrived = m.ArrivedCentres();
    ASSERT_FALSE(arrived.empty()) << "the cells at " << end_z << " m arrive in the map";
    PeopleSeparation people(model, links, {});
    people.SetFromMap(m, PeopleParams{});
    if (end_z < 0.1) EXPECT_EQ(people.arrived(), 0u) << "the ground's surface layer";
    else EXPECT_GT(people.arrived(), 0u) << "a body above it";
  }
}

// A sensor that moved while a person stood hits cells of their body that the rows of the same
// sensor standing still never cross. Once they have gone those cells are never seen through: a
// ghost that would hold the separation until the crane moves. Beams crossing beside such a cell,
// within half a body's thickness, with nothing hit there any more, dismiss it as an arrival (the
// map keeps it occupied: the crane still keeps clear of it). While the body is still there the
// same sparse rows hit it, and the cell stays; so it does for a body no beam reaches any more.
TEST(PeopleSeparation, AGhostAStandingSensorsRowsPassBesideIsDismissedOnceTheyPassWhereItWas) {
  const Eigen::Vector3d o(0.05, 0.5, 0.5);
  const double face = 1.5, far = 2.9;  // the body's face (x), the far wall's
  for (const bool leaves : {true, false}) {
    ObservedSpace m(Aabb{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(3, 1, 1)}, 0.05);
    double t = 0;
    // Rows of beams at the given heights, each a fan across y, ending at x = end (or at the
    // body's face for rows within its height while it stands, when body is true).
    auto batch = [&](const std::vector<double>& rows, bool body) {
      Scan sc;
      for (double z : rows)
        for (double y = 0.3; y <= 0.7; y += 0.02) {
          const double end = body && y >= 0.4 && y <= 0.6 ? face : far;
          sc.Append(Beam(o, Eigen::Vector3d(end, y, z)));
        }
      m.Insert(sc, 100, 0, t);
      t += 0.1;
    };
    std::vector<double> dense, sparse = {0.3, 0.5, 0.7};
    for (double z = 0.3; z <= 0.71; z += 0.05) dense.push_back(z);
    for (int k = 0; k < 4; ++k) batch(dense, false);  // the space seen free with confidence
    batch(dense, true);                               // the moving sensor sees the body arrive
    const Eigen::Vector3f between(static_cast<float>(face + 0.025), 0.475f, 0.425f);  // a cell between the sparse rows
    auto listed = [&] {
      const auto a = m.ArrivedCentres();
      return std::any_of(a.begin(), a.end(), [&](const Eigen::Vector3f& c) { return (c - between).norm() < 0.03f; });
    };
    ASSERT_TRUE(listed()) << "the body's cells arrive";
    for (int k = 0; k < 10; ++k) batch(sparse, true);  // the sensor stands: its rows still hit the body
    EXPECT_TRUE(listed()) << "a body still there keeps its cells, those between the rows too";
    for (int k = 0; k < 10; ++k) batch(leaves ? sparse : std::vector<double>{}, false);
    EXPECT_EQ(m.StateAt(between.cast<double>()), ObservedState::kOccupied) << "the map still holds it: the crane keeps clear";
    if (leaves) EXPECT_FALSE(listed()) << "gone: the rows beside the cell see through where it was";
    else EXPECT_TRUE(listed()) << "no beam reaches it: it could still be there";
  }
}

}  // namespace
}  // namespace craneguard
