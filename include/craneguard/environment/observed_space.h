#pragma once
/// @file
/// The live map of the working area: which space the scanners have observed free, which they saw
/// occupied, and which no scan has observed yet (docs/perception.md).
///
/// A dense grid of cells over the working area, each with OctoMap's occupancy model (a log-odds
/// value per cell, hits and misses with OctoMap's default probabilities, clamped so a cell can
/// change its state again after a bounded number of contrary observations; the lower clamp is
/// raised so one hit shows, see OccupancyModel). Every beam of a scan
/// batch is traced from its own sensor origin (3D DDA): the cells it crosses are observed free,
/// its end cell occupied, as octomap::OcTree::insertPointCloud does per batch (a cell hit and
/// crossed in one batch counts as hit).
///
/// "Observed free, or not entered": the environment the distance backends see is every occupied
/// cell and every *unobserved* cell that borders free space (the frontier: the first unobserved
/// space a link coming from free space could touch), never-observed and shadow cells alike. Free
/// is only what a scan observed, or what the site declares free (DeclareFree): nothing is free by
/// implication. The grid is updated incrementally: a batch changes only the cells its beams
/// cross, and only those and their neighbours are re-examined.
///
/// A map that forgets: a cell seen occupied and later seen through by beams of later batches turns
/// free again after the clamped log-odds fall back below 0.5 (a cell hit in 5 batches or more is at
/// the upper clamp and needs 9 batches that see through it; a free cell shows occupied at the first
/// batch that hits it; docs/perception.md gives the ghost and the missing time this means). Each cell keeps when it was last hit.
///
/// Not real-time (a batch allocates in its lists); one writer at a time.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/geometry/box.h"
#include "craneguard/geometry/point_cloud.h"

namespace craneguard {

/// The cells one grid may hold (a working area that needs more must use a coarser resolution).
inline constexpr std::size_t kMaxObservedSpaceCells = 16u * 1024u * 1024u;

/// The cells' sensor model: OctoMap's defaults (octomap::OccupancyOcTreeBase: hit 0.7, miss 0.4,
/// occupied above 0.5, clamped above at 0.971) as log-odds, except the lower clamp. OctoMap's
/// 0.1192 (−2.0) makes a cell long seen free need 3 batches that hit it before it shows occupied;
/// a person walking at 1.6 m/s crosses a 5 cm cell in two 0.1 s merges, and was measured in the
/// map at 2 of 25 merges (tests/environment/map_forgetting_test.cc). At 0.31 (−0.8), above minus
/// one hit, the first batch that hits a free cell makes it occupied, and one that sees through it
/// afterwards makes it free again unless it was hit in several: what is there shows at once, and
/// what stood long leaves a ghost for up to 9 batches (docs/perception.md).
struct OccupancyModel {
  float log_odds_hit = 0.8473f;    ///< log(0.7 / 0.3)
  float log_odds_miss = -0.4055f;  ///< log(0.4 / 0.6)
  float clamp_min = -0.8f;         ///< log-odds of 0.31, above −log_odds_hit
  float clamp_max = 3.5f;          ///< log-odds of 0.971
  /// The upper clamp of a cell that was observed free with confidence before it was hit (what
  /// arrived: a person, a vehicle): log-odds of 0.77, so 3 batches seeing through it make it free
  /// again (a walked-away person's ghost), where structure, never seen free, needs 9.
  float clamp_max_arrived = 1.2f;
};

/// What a cell is, as the crane may use it.
enum class ObservedState : uint8_t {
  kUnobserved,  ///< no scan has crossed or hit it, and nobody declared it free
  kFree,        ///< observed free (or declared free and never observed occupied)
  kOccupied,    ///< observed occupied
};

struct ObservedSpaceCounts {
  std::size_t cells = 0;
  std::size_t free = 0;        ///< observed free (declared-free cells not counted)
  std::size_t occupied = 0;
  std::size_t declared_free = 0;  ///< declared free and never observed
  std::size_t unobserved = 0;
  std::size_t frontier = 0;    ///< unobserved cells bordering free space: the environment's unobserved points
};

/// What a cell shows as, for a viewer of the map filling over time.
enum class CellKind : uint8_t {
  kNone,          ///< unobserved, not at the frontier
  kFree,          ///< observed free
  kDeclaredFree,  ///< declared free, never observed
  kOccupied,      ///< observed occupied
  kFrontier,      ///< unobserved, bordering free space (an environment point)
};

struct CellKindChange {
  Eigen::Vector3i cell;        ///< grid coordinates
  Eigen::Vector3f centre_W;
  CellKind kind;               ///< what it shows as from now on
};

/// When each brick of a map (8 × 8 × 8 cells) was last observed, crossed or hit by a beam: what
/// a client of the map may ask about a region ("how old is the newest data near this link")
/// without the map itself, so a copy can be read while the map takes the next batch.
struct ObservationTimes {
  Aabb area;                 ///< the grid's area (W)
  double brick_m = 0;        ///< m, a brick's edge
  Eigen::Vector3i bricks = Eigen::Vector3i::Zero();
  std::vector<double> newest_s;  ///< per brick (x fastest): the newest batch time; −inf: never observed

  /// The newest observation of any brick overlapping `box_W` (−inf when none was observed, or
  /// the box misses the grid). No allocation.
  double NewestIn(const Aabb& box_W) const noexcept;
};

/// What one batch did.
struct ObservedSpaceUpdate {
  std::size_t beams = 0;          ///< traced (returns and no-return beams)
  std::size_t cells_crossed = 0;  ///< cell visits of every beam in the grid
  std::size_t changed = 0;        ///< cells whose state changed
};

class ObservedSpace {
 public:
  /// A grid over `area` (W) with cells of `resolution` m: ceil(extent / resolution) cells along
  /// each axis, the first one's corner at area.min.
  /// @throws ArgumentError for an empty or non-finite area, a resolution outside [0.005, 10] m,
  ///         or more than kMaxObservedSpaceCells cells.
  ObservedSpace(const Aabb& area, double resolution, OccupancyModel model = {});

  /// Traces every beam of the scan from the origin of its line. Returns beyond `max_range` (m,
  /// > 0) and no-return beams (up to `no_return_range`, 0: not at all) carve free space only.
  /// Points not finite, or lines without a finite origin, are skipped. `time_s`: when the batch
  /// was taken (s, the caller's clock), kept per cell as the time it was last seen occupied.
  ObservedSpaceUpdate Insert(const Scan& scan, double max_range, double no_return_range, double time_s = 0.0);

  /// Declares every cell whose centre lies in `box_W` free until a scan sees it occupied.
  void DeclareFree(const Aabb& box_W);
  /// Declares free every cell whose centre lies within `radius` of one of the points (W).
  void DeclareFreeNear(const Eigen::Matrix3Xd& points_W, double radius);

  /// Centres of the cells declared free and not observed (W).
  std::vector<Eigen::Vector3d> DeclaredFreeCentres() const;

  ObservedState StateAt(const Eigen::Vector3d& p_W) const;  ///< kUnobserved outside the grid
  bool IsFrontierAt(const Eigen::Vector3d& p_W) const;

  /// The environment points: centres of the occupied cells, then of the frontier cells, in W.
  /// `occupied_count` (may be null) receives how many come first.
  PointCloud EnvironmentCloud(std::size_t* occupied_count = nullptr) const;
  /// When each point of EnvironmentCloud() was last seen (s, the batch's time_s): an occupied
  /// cell's last hit; NaN for the frontier cells, never observed.
  std::vector<float> EnvironmentSeenTimes() const;
  /// Centres of the occupied cells that were observed free with confidence before (seen through
  /// once more at the lower clamp: three batches in a row): something arrived there, where a scan had seen it
  /// empty (a person, a vehicle, a load put down). Cells seen occupied before they were ever seen
  /// free with confidence are structure, what was there when the scanners first looked, for good
  /// (a person standing exactly where a removed stack stood is counted only by their cells
  /// outside it); an arrived cell beside structure (26-neighbours) or beside unobserved space on
  /// its own level (8 neighbours) is the range noise of a surface and is not listed either. Nor is
  /// a ghost: a cell not hit in kGhostAfter batches around which, within kGhostRadius, nothing but
  /// structure was hit in them and kGhostCrossings cells hit with it have been seen through since
  /// (what a standing sensor's rows pass beside but never through, once the body has gone).
  std::vector<Eigen::Vector3f> ArrivedCentres() const;
  static constexpr uint32_t kGhostAfter = 3;     ///< batches (merges) without a hit, there or beside it
  static constexpr double kGhostRadius = 0.15;   ///< m: half a person's thickness
  static constexpr int kGhostCrossings = 4;      ///< cells beside it, hit with it, seen through since
  /// Centres of the frontier cells (unobserved, bordering free space) where a person could be
  /// unseen: a body `width` × `width` m across and spanning [band_lo, band_hi) m above the grid's
  /// floor fits there with every cell of it unobserved (the opening of the columns unobserved
  /// over the whole band by a width × width square), and the cell lies in the band. The slivers
  /// between a lidar's beam rows, a surface's unobserved skin and the shadow of anything lower
  /// than the band are not listed; the shadow behind something taller, wide enough, is.
  std::vector<Eigen::Vector3f> HiddenPersonFrontier(double width, double band_lo, double band_hi) const;
  /// The time the cell holding p was last hit (s); NaN when never, or outside the grid.
  double LastHitAt(const Eigen::Vector3d& p_W) const;

  ObservedSpaceCounts Counts() const;
  /// When each brick was last observed (declared-free cells are not observations).
  ObservationTimes Observations() const;

  /// From now on, every change of a cell's CellKind is kept for TakeKindChanges (one byte more
  /// per cell). The first call lists every cell that is not kNone as a change.
  void RecordKindChanges();
  /// The changes since the last call, in the order they happened.
  std::vector<CellKindChange> TakeKindChanges();
  const Aabb& area() const { return area_; }
  double resolution() const { return resolution_; }
  /// The farthest any point of a cell is from its centre: how far the environment cloud's
  /// points may be from the surface they stand for.
  double cell_half_diagonal() const { return 0.5 * std::sqrt(3.0) * resolution_; }
  Eigen::Vector3i dims() const { return dims_; }

 private:
  using Index = int64_t;
  // Cells are stored in bricks of 8×8×8 (each brick contiguous, x fastest inside it): a beam's
  // next cell is then almost always in the same 2 KB of each per-cell array, where a row-major
  // grid jumps a whole x–y plane (a new page) at every step in z.
  static constexpr int kBrickBits = 3;
  static constexpr int kBrick = 1 << kBrickBits;
  static constexpr int kBrickMask = kBrick - 1;
  Index ToIndex(int i, int j, int k) const {
    const Index brick = (static_cast<Index>(k >> kBrickBits) * bricks_.y() + (j >> kBrickBits)) * bricks_.x() + (i >> kBrickBits);
    return (brick << (3 * kBrickBits)) | (((k & kBrickMask) << (2 * kBrickBits)) | ((j & kBrickMask) << kBrickBits) | (i & kBrickMask));
  }
  Eigen::Vector3i Coords(Index idx) const;
  bool CellOf(const Eigen::Vector3d& p_W, Eigen::Vector3i* c) const;
  Eigen::Vector3f Centre(Index idx) const;
  ObservedState State(Index idx) const;
  bool IsFreeForFrontier(Index idx) const { return State(idx) == ObservedState::kFree; }
  void Trace(const Eigen::Vector3d& o, const Eigen::Vector3d& end, ObservedSpaceUpdate* u);
  void Reclassify(Index idx);            // frontier membership from the current states
  CellKind Kind(Index idx) const;
  void NoteKind(Index idx);              // records a change of the cell's kind, when recording
  void ReclassifyAround(const std::vector<Index>& changed);  // the cells and their face neighbours
  void Commit(ObservedSpaceUpdate* u);   // applies the batch's hits and misses
  bool Dismissed(Index idx, const Eigen::Vector3i& c) const;  // an arrived cell that is a ghost (ArrivedCentres)
  enum CountedAs { kCountedNone, kCountedFree, kCountedOccupied, kCountedDeclaredFree };
  CountedAs Counted(Index idx) const;  // which of Counts()'s numbers the cell is in
  static void ListInsert(std::vector<Index>* list, std::vector<int32_t>* slot, Index idx);
  static void ListErase(std::vector<Index>* list, std::vector<int32_t>* slot, Index idx);

  Aabb area_;
  double resolution_;
  OccupancyModel model_;
  Eigen::Vector3i dims_;
  Eigen::Vector3i bricks_;  // bricks along each axis (the last ones padded)
  std::size_t cells_ = 0;   // in the grid, padding not counted
  std::vector<float> log_odds_;        // per cell; meaningful only once observed
  std::vector<uint8_t> flags_;         // kObserved | kDeclaredFree | kFrontier
  // One bit per cell: the batch being inserted hit or crossed it already (a hit wins over a
  // crossing). A bit, not a batch number, so a beam's walk reads 1/32 of the memory; cleared
  // after each batch through its lists.
  std::vector<uint64_t> in_batch_;
  std::vector<float> last_hit_s_;      // per cell: the time of the last batch that hit it (NaN: never)
  std::vector<uint32_t> last_hit_batch_, last_crossed_batch_;  // per cell: the last batch that hit / crossed it (0: none)
  std::vector<double> brick_seen_s_;   // per brick: the time of the last batch that crossed or hit a cell of it
  float batch_time_s_ = 0;
  double batch_time_d_ = 0;
  uint32_t batch_ = 0;
  std::vector<Index> batch_hits_, batch_misses_;
  std::vector<Index> occupied_, frontier_;       // lists of cells, for the cloud
  std::vector<int32_t> occupied_slot_, frontier_slot_;  // per cell: its place in the list, -1
  std::vector<CellKind> kind_;           // per cell, the kind last recorded (empty: not recording)
  std::vector<CellKindChange> kind_changes_;
  std::size_t counted_[4] = {0, 0, 0, 0};  // cells per CountedAs (padding cells in kCountedNone)
};

}  // namespace craneguard
