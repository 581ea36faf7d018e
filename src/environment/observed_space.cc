#include "craneguard/environment/observed_space.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "craneguard/common/error.h"

namespace craneguard {
namespace {

constexpr uint8_t kObserved = 1;
constexpr uint8_t kDeclaredFree = 2;
constexpr uint8_t kFrontier = 4;
constexpr uint8_t kSeenFree = 8;  // seen through at the lower clamp: observed free with confidence
constexpr uint8_t kStructure = 16;  // seen occupied before it was ever seen free with confidence: what was there
constexpr uint8_t kAtFloor = 32;  // its log-odds are at the lower clamp (read without the log-odds)

}  // namespace

ObservedSpace::ObservedSpace(const Aabb& area, double resolution, OccupancyModel model)
    : area_(area), resolution_(resolution), model_(model) {
  if (area.empty() || !area.min.allFinite() || !area.max.allFinite())
    throw ArgumentError("the observed-space grid needs a finite, non-empty working area");
  if (!(resolution >= 0.005 && resolution <= 10.0))
    throw ArgumentError("the observed-space resolution must be in [0.005, 10] m, got " + std::to_string(resolution));
  double cells = 1;
  for (int i = 0; i < 3; ++i) {
    const double n = std::max(1.0, std::ceil((area.max[i] - area.min[i]) / resolution - 1e-9));
    cells *= n;
    if (!(cells <= static_cast<double>(kMaxObservedSpaceCells)))
      throw ArgumentError("the working area at " + std::to_string(resolution) + " m would need more than " +
                          std::to_string(kMaxObservedSpaceCells) + " cells (coarsen the map or crop the area)");
    dims_[i] = static_cast<int>(n);
    bricks_[i] = (dims_[i] + kBrickMask) >> kBrickBits;
  }
  cells_ = static_cast<std::size_t>(cells);
  // Padded to whole bricks: at most (1 + 7/n)³ of the cells, n ≥ 1 bricks along each axis.
  const std::size_t n = static_cast<std::size_t>(bricks_.x()) * static_cast<std::size_t>(bricks_.y()) *
                        static_cast<std::size_t>(bricks_.z()) << (3 * kBrickBits);
  log_odds_.assign(n, 0.0f);
  flags_.assign(n, 0);
  in_batch_.assign((n + 63) / 64, 0);
  last_hit_s_.assign(n, std::numeric_limits<float>::quiet_NaN());
  last_hit_batch_.assign(n, 0);
  last_crossed_batch_.assign(n, 0);
  brick_seen_s_.assign(n >> (3 * kBrickBits), -std::numeric_limits<double>::infinity());
  occupied_slot_.assign(n, -1);
  frontier_slot_.assign(n, -1);
  counted_[kCountedNone] = n;
}

bool ObservedSpace::CellOf(const Eigen::Vector3d& p_W, Eigen::Vector3i* c) const {
  if (!p_W.allFinite()) return false;
  for (int i = 0; i < 3; ++i) {
    const double f = std::floor((p_W[i] - area_.min[i]) / resolution_);
    if (f < 0 || f >= dims_[i]) return false;
    (*c)[i] = static_cast<int>(f);
  }
  return true;
}

Eigen::Vector3i ObservedSpace::Coords(Index idx) const {
  const Index brick = idx >> (3 * kBrickBits);
  const int local = static_cast<int>(idx & ((Index{1} << (3 * kBrickBits)) - 1));
  const Index bi = brick % bricks_.x(), bj = (brick / bricks_.x()) % bricks_.y(), bk = brick / (static_cast<Index>(bricks_.x()) * bricks_.y());
  return Eigen::Vector3i(static_cast<int>(bi << kBrickBits) | (local & kBrickMask),
                         static_cast<int>(bj << kBrickBits) | ((local >> kBrickBits) & kBrickMask),
                         static_cast<int>(bk << kBrickBits) | (local >> (2 * kBrickBits)));
}

Eigen::Vector3f ObservedSpace::Centre(Index idx) const {
  const Eigen::Vector3i c = Coords(idx);
  return Eigen::Vector3f(static_cast<float>(area_.min.x() + (static_cast<double>(c.x()) + 0.5) * resolution_),
                         static_cast<float>(area_.min.y() + (static_cast<double>(c.y()) + 0.5) * resolution_),
                         static_cast<float>(area_.min.z() + (static_cast<double>(c.z()) + 0.5) * resolution_));
}

ObservedState ObservedSpace::State(Index idx) const {
  const uint8_t f = flags_[static_cast<std::size_t>(idx)];
  if (f & kObserved) return log_odds_[static_cast<std::size_t>(idx)] > 0.0f ? ObservedState::kOccupied : ObservedState::kFree;
  return (f & kDeclaredFree) ? ObservedState::kFree : ObservedState::kUnobserved;
}

ObservedState ObservedSpace::StateAt(const Eigen::Vector3d& p_W) const {
  Eigen::Vector3i c;
  return CellOf(p_W, &c) ? State(ToIndex(c.x(), c.y(), c.z())) : ObservedState::kUnobserved;
}

bool ObservedSpace::IsFrontierAt(const Eigen::Vector3d& p_W) const {
  Eigen::Vector3i c;
  return CellOf(p_W, &c) && (flags_[static_cast<std::size_t>(ToIndex(c.x(), c.y(), c.z()))] & kFrontier);
}

void ObservedSpace::ListInsert(std::vector<Index>* list, std::vector<int32_t>* slot, Index idx) {
  int32_t& s = (*slot)[static_cast<std::size_t>(idx)];
  if (s >= 0) return;
  s = static_cast<int32_t>(list->size());
  list->push_back(idx);
}

void ObservedSpace::ListErase(std::vector<Index>* list, std::vector<int32_t>* slot, Index idx) {
  int32_t& s = (*slot)[static_cast<std::size_t>(idx)];
  if (s < 0) return;
  const Index last = list->back();
  (*list)[static_cast<std::size_t>(s)] = last;
  (*slot)[static_cast<std::size_t>(last)] = s;
  list->pop_back();
  s = -1;
}

void ObservedSpace::ReclassifyAround(const std::vector<Index>& changed) {
  for (Index idx : changed) {
    Reclassify(idx);
    NoteKind(idx);
    const Eigen::Vector3i c = Coords(idx);
    for (int a = 0; a < 3; ++a)
      for (int d : {-1, 1}) {
        Eigen::Vector3i n = c;
        n[a] += d;
        if (n[a] < 0 || n[a] >= dims_[a]) continue;
        const Index neighbour = ToIndex(n.x(), n.y(), n.z());
        Reclassify(neighbour);
        NoteKind(neighbour);
      }
  }
}

CellKind ObservedSpace::Kind(Index idx) const {
  const uint8_t f = flags_[static_cast<std::size_t>(idx)];
  if (f & kObserved) return log_odds_[static_cast<std::size_t>(idx)] > 0.0f ? CellKind::kOccupied : CellKind::kFree;
  if (f & kDeclaredFree) return CellKind::kDeclaredFree;
  return (f & kFrontier) ? CellKind::kFrontier : CellKind::kNone;
}

void ObservedSpace::NoteKind(Index idx) {
  if (kind_.empty()) return;
  const CellKind k = Kind(idx);
  CellKind& last = kind_[static_cast<std::size_t>(idx)];
  if (k == last) return;
  last = k;
  kind_changes_.push_back({Coords(idx), Centre(idx), k});
}

void ObservedSpace::RecordKindChanges() {
  if (!kind_.empty()) return;
  kind_.assign(flags_.size(), CellKind::kNone);
  for (std::size_t s = 0; s < flags_.size(); ++s) NoteKind(static_cast<Index>(s));  // padding cells stay kNone
}

std::vector<CellKindChange> ObservedSpace::TakeKindChanges() {
  std::vector<CellKindChange> out;
  out.swap(kind_changes_);
  return out;
}

void ObservedSpace::Reclassify(Index idx) {
  const auto u = static_cast<std::size_t>(idx);
  bool frontier = false;
  if (State(idx) == ObservedState::kUnobserved) {
    const Eigen::Vector3i c = Coords(idx);
    for (int a = 0; a < 3 && !frontier; ++a)
      for (int d : {-1, 1}) {
        Eigen::Vector3i n = c;
        n[a] += d;
        if (n[a] >= 0 && n[a] < dims_[a] && IsFreeForFrontier(ToIndex(n.x(), n.y(), n.z()))) {
          frontier = true;
          break;
        }
      }
  }
  if (frontier) {
    flags_[u] |= kFrontier;
    ListInsert(&frontier_, &frontier_slot_, idx);
  } else {
    flags_[u] &= static_cast<uint8_t>(~kFrontier);
    ListErase(&frontier_, &frontier_slot_, idx);
  }
}

void ObservedSpace::Trace(const Eigen::Vector3d& o, const Eigen::Vector3d& end, ObservedSpaceUpdate* u) {
  double t0 = 0, t1 = 1;
  if (!ClipSegmentToBox(o, end, area_, &t0, &t1)) return;
  const Eigen::Vector3d d = end - o;
  const Eigen::Vector3d a = o + t0 * d;
  // The end cell is hit (a return inside the grid) or, for a beam that ends inside the grid
  // without a return (its range limit), left alone; a beam leaving the grid crosses its last cell.
  const bool ends_inside = t1 >= 1.0;
  int c[3], remaining[3], step[3];
  double t_max[3], t_delta[3];
  for (int i = 0; i < 3; ++i) {
    c[i] = std::clamp(static_cast<int>(std::floor((a[i] - area_.min[i]) / resolution_)), 0, dims_[i] - 1);
    const double pe = o[i] + t1 * d[i];
    const int e = std::clamp(static_cast<int>(std::floor((pe - area_.min[i]) / resolution_)), 0, dims_[i] - 1);
    // Steps toward the end cell only, and exactly as many as there are cells between: the walk
    // ends in the end cell even where rounding would let a t_max comparison overshoot it.
    step[i] = e > c[i] ? 1 : (e < c[i] ? -1 : 0);
    remaining[i] = std::abs(e - c[i]);
    if (step[i] == 0 || d[i] == 0) {
      t_max[i] = t_delta[i] = std::numeric_limits<double>::infinity();
      continue;
    }
    const double boundary = area_.min[i] + (c[i] + (step[i] > 0 ? 1 : 0)) * resolution_;
    t_max[i] = (boundary - o[i]) / d[i];
    t_delta[i] = resolution_ / std::abs(d[i]);
  }
  const int steps = remaining[0] + remaining[1] + remaining[2];
  u->cells_crossed += static_cast<std::size_t>(steps) + 1;
  // The walk in scalars (Amanatides and Woo): indexed arrays would keep the cell, its counters and
  // the boundary distances in memory, one store-to-load chain per step. An axis with no cells
  // left gets an infinite boundary distance and is never chosen again.
  int cx = c[0], cy = c[1], cz = c[2];
  int rx = remaining[0], ry = remaining[1], rz = remaining[2];
  const int sx = step[0], sy = step[1], sz = step[2];
  constexpr double kNever = std::numeric_limits<double>::infinity();
  double tx = rx > 0 ? t_max[0] : kNever, ty = ry > 0 ? t_max[1] : kNever, tz = rz > 0 ? t_max[2] : kNever;
  const double dx = t_delta[0], dy = t_delta[1], dz = t_delta[2];
  uint64_t* const in_batch = in_batch_.data();
  // The cell's index follows the walk: one cell along inside a brick, or into the next brick.
  const Index brick_x = Index{1} << (3 * kBrickBits), brick_y = brick_x * bricks_.x(), brick_z = brick_y * bricks_.y();
  const Index into_x = sx * (brick_x - kBrickMask), along_x = sx;
  const Index into_y = sy * (brick_y - (Index{kBrickMask} << kBrickBits)), along_y = Index{sy} << kBrickBits;
  const Index into_z = sz * (brick_z - (Index{kBrickMask} << (2 * kBrickBits))), along_z = Index{sz} << (2 * kBrickBits);
  const int enter_x = sx > 0 ? 0 : kBrickMask, enter_y = sy > 0 ? 0 : kBrickMask, enter_z = sz > 0 ? 0 : kBrickMask;
  Index idx = ToIndex(cx, cy, cz);
  for (int n = 0;; ++n) {
    if (n < steps || !ends_inside) {
      uint64_t& word = in_batch[idx >> 6];
      const uint64_t bit = uint64_t{1} << (idx & 63);
      if (!(word & bit)) {  // neither hit nor crossed in this batch yet
        word |= bit;
        batch_misses_.push_back(idx);
      }
    }
    if (n == steps) break;
    if (tx <= ty && tx <= tz) {
      cx += sx;
      idx += (cx & kBrickMask) == enter_x ? into_x : along_x;
      tx = --rx > 0 ? tx + dx : kNever;
    } else if (ty <= tz) {
      cy += sy;
      idx += (cy & kBrickMask) == enter_y ? into_y : along_y;
      ty = --ry > 0 ? ty + dy : kNever;
    } else {
      cz += sz;
      idx += (cz & kBrickMask) == enter_z ? into_z : along_z;
      tz = --rz > 0 ? tz + dz : kNever;
    }
  }
}

ObservedSpaceUpdate ObservedSpace::Insert(const Scan& scan, double max_range, double no_return_range, double time_s) {
  ObservedSpaceUpdate u;
  batch_time_s_ = static_cast<float>(time_s);
  batch_time_d_ = time_s;
  if (++batch_ >= (1u << 31)) {  // the batch numbers would wrap: clear them so no old batch matches
    std::fill(last_hit_batch_.begin(), last_hit_batch_.end(), 0u);
    std::fill(last_crossed_batch_.begin(), last_crossed_batch_.end(), 0u);
    batch_ = 1;
  }
  batch_hits_.clear();
  batch_misses_.clear();
  const auto line_origin = [&scan](int32_t line, Eigen::Vector3d* o) {
    if (line < 0 || static_cast<std::size_t>(line) >= scan.origins_W.size()) return false;
    *o = scan.origins_W[static_cast<std::size_t>(line)];
    return o->allFinite();
  };
  // Pass 1: the returns' end cells (a cell hit in this batch is not also crossed).
  const Eigen::Index n = scan.points.points.cols();
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Vector3d o;
    if (static_cast<std::size_t>(i) >= scan.line.size() || !line_origin(scan.line[static_cast<std::size_t>(i)], &o)) continue;
    const Eigen::Vector3d p = scan.points.PointInW(i);
    if (!p.allFinite() || !((p - o).norm() <= max_range)) continue;
    Eigen::Vector3i c;
    if (!CellOf(p, &c)) continue;
    const Index idx = ToIndex(c.x(), c.y(), c.z());
    uint64_t& word = in_batch_[static_cast<std::size_t>(idx >> 6)];
    const uint64_t bit = uint64_t{1} << (idx & 63);
    if (!(word & bit)) {
      word |= bit;
      batch_hits_.push_back(idx);
    }
  }
  // Pass 2: every beam's crossed cells.
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Vector3d o;
    if (static_cast<std::size_t>(i) >= scan.line.size() || !line_origin(scan.line[static_cast<std::size_t>(i)], &o)) continue;
    Eigen::Vector3d p = scan.points.PointInW(i);
    if (!p.allFinite()) continue;
    const double range = (p - o).norm();
    if (range > max_range) p = o + max_range * (p - o) / range;
    ++u.beams;
    Trace(o, p, &u);
  }
  // No-return beams carve up to the map's no-return range, or up to their own known free range
  // (a return the self-filter removed), whichever is shorter.
  const bool per_beam = scan.no_return_range_m.size() == scan.no_return_dir_W.size();
  for (std::size_t k = 0; k < scan.no_return_dir_W.size() && k < scan.no_return_line.size(); ++k) {
    double range = no_return_range;
    if (per_beam) range = std::min(range > 0 ? range : std::numeric_limits<double>::infinity(),
                                   static_cast<double>(scan.no_return_range_m[k]));
    if (!(range > 0) || !std::isfinite(range)) continue;
    Eigen::Vector3d o;
    if (!line_origin(scan.no_return_line[k], &o)) continue;
    const Eigen::Vector3d dir = scan.no_return_dir_W[k].cast<double>();
    if (!dir.allFinite() || !(dir.norm() > 0.5)) continue;
    ++u.beams;
    Trace(o, o + range * dir.normalized(), &u);
  }
  Commit(&u);
  for (Index idx : batch_hits_) in_batch_[static_cast<std::size_t>(idx >> 6)] = 0;
  for (Index idx : batch_misses_) in_batch_[static_cast<std::size_t>(idx >> 6)] = 0;
  return u;
}

void ObservedSpace::Commit(ObservedSpaceUpdate* u) {
  std::vector<Index> changed;
  const auto apply = [&](Index idx, float delta) {
    const auto s = static_cast<std::size_t>(idx);
    const ObservedState before = State(idx);
    const float base = (flags_[s] & kObserved) ? log_odds_[s] : 0.0f;
    const float upper = (flags_[s] & kSeenFree) ? model_.clamp_max_arrived : model_.clamp_max;
    --counted_[Counted(idx)];
    log_odds_[s] = std::clamp(base + delta, model_.clamp_min, upper);
    flags_[s] = static_cast<uint8_t>((flags_[s] & ~kAtFloor) | kObserved | (log_odds_[s] == model_.clamp_min ? kAtFloor : 0));
    ++counted_[Counted(idx)];
    if (State(idx) != before) changed.push_back(idx);
    else NoteKind(idx);  // a declared-free cell now observed free: the same state, another kind
  };
  for (Index idx : batch_hits_) {
    apply(idx, model_.log_odds_hit);
    const auto c = static_cast<std::size_t>(idx);
    if (State(idx) == ObservedState::kOccupied && !(flags_[c] & kSeenFree)) flags_[c] |= kStructure;
    last_hit_s_[static_cast<std::size_t>(idx)] = batch_time_s_;
    last_hit_batch_[static_cast<std::size_t>(idx)] = batch_;
    brick_seen_s_[static_cast<std::size_t>(idx >> (3 * kBrickBits))] = batch_time_d_;
  }
  for (Index idx : batch_misses_) {
    const auto c = static_cast<std::size_t>(idx);
    if ((flags_[c] & (kObserved | kAtFloor)) == (kObserved | kAtFloor) && model_.log_odds_miss <= 0) {
      // Free at the lower clamp and seen through again (most of a batch's cells): it stays
      // there, free, of the same kind; only its times change.
      flags_[c] |= kSeenFree;
      last_crossed_batch_[c] = batch_;
      brick_seen_s_[static_cast<std::size_t>(idx >> (3 * kBrickBits))] = batch_time_d_;
      continue;
    }
    // Seen through once more where it already was at the lower clamp: 3 batches in a row with
    // the clamps as they are (a surface's edge cells, crossed by grazing beams between hits, rarely get there).
    if ((flags_[c] & kObserved) && log_odds_[c] <= model_.clamp_min) flags_[c] |= kSeenFree;
    apply(idx, model_.log_odds_miss);
    last_crossed_batch_[c] = batch_;
    brick_seen_s_[static_cast<std::size_t>(idx >> (3 * kBrickBits))] = batch_time_d_;
  }
  for (Index idx : changed) {
    if (State(idx) == ObservedState::kOccupied) ListInsert(&occupied_, &occupied_slot_, idx);
    else ListErase(&occupied_, &occupied_slot_, idx);
  }
  ReclassifyAround(changed);
  u->changed = changed.size();
}

void ObservedSpace::DeclareFree(const Aabb& box_W) {
  const Aabb in = box_W.Intersection(area_);
  if (in.empty()) return;
  Eigen::Vector3i lo, hi;
  for (int a = 0; a < 3; ++a) {
    // Cells whose centre lies in the box.
    lo[a] = std::max(0, static_cast<int>(std::ceil((in.min[a] - area_.min[a]) / resolution_ - 0.5)));
    hi[a] = std::min(dims_[a] - 1, static_cast<int>(std::floor((in.max[a] - area_.min[a]) / resolution_ - 0.5)));
  }
  std::vector<Index> changed;
  for (int k = lo.z(); k <= hi.z(); ++k)
    for (int j = lo.y(); j <= hi.y(); ++j)
      for (int i = lo.x(); i <= hi.x(); ++i) {
        const Index idx = ToIndex(i, j, k);
        if (flags_[static_cast<std::size_t>(idx)] & kDeclaredFree) continue;
        flags_[static_cast<std::size_t>(idx)] |= kDeclaredFree;
        if (!(flags_[static_cast<std::size_t>(idx)] & kObserved)) {
          --counted_[kCountedNone];
          ++counted_[kCountedDeclaredFree];
        }
        changed.push_back(idx);
      }
  ReclassifyAround(changed);
}

void ObservedSpace::DeclareFreeNear(const Eigen::Matrix3Xd& points_W, double radius) {
  if (!(radius >= 0)) return;
  const int reach = static_cast<int>(std::ceil(radius / resolution_)) + 1;
  std::vector<Index> changed;
  for (Eigen::Index p = 0; p < points_W.cols(); ++p) {
    const Eigen::Vector3d x = points_W.col(p);
    if (!x.allFinite()) continue;
    Eigen::Vector3i c;
    for (int a = 0; a < 3; ++a) c[a] = static_cast<int>(std::floor((x[a] - area_.min[a]) / resolution_));
    for (int k = std::max(0, c.z() - reach); k <= std::min(dims_.z() - 1, c.z() + reach); ++k)
      for (int j = std::max(0, c.y() - reach); j <= std::min(dims_.y() - 1, c.y() + reach); ++j)
        for (int i = std::max(0, c.x() - reach); i <= std::min(dims_.x() - 1, c.x() + reach); ++i) {
          const Index idx = ToIndex(i, j, k);
          if (flags_[static_cast<std::size_t>(idx)] & kDeclaredFree) continue;
          if ((Centre(idx).cast<double>() - x).norm() > radius) continue;
          flags_[static_cast<std::size_t>(idx)] |= kDeclaredFree;
          if (!(flags_[static_cast<std::size_t>(idx)] & kObserved)) {
            --counted_[kCountedNone];
            ++counted_[kCountedDeclaredFree];
          }
          changed.push_back(idx);
        }
  }
  ReclassifyAround(changed);
}

PointCloud ObservedSpace::EnvironmentCloud(std::size_t* occupied_count) const {
  PointCloud cloud;
  cloud.points.resize(3, static_cast<Eigen::Index>(occupied_.size() + frontier_.size()));
  Eigen::Index c = 0;
  for (Index idx : occupied_) cloud.points.col(c++) = Centre(idx);
  for (Index idx : frontier_) cloud.points.col(c++) = Centre(idx);
  if (occupied_count) *occupied_count = occupied_.size();
  return cloud;
}

bool ObservedSpace::Dismissed(Index idx, const Eigen::Vector3i& a) const {
  // A ghost: an arrived cell not hit in the last kGhostAfter batches, while around it, within a
  // body's half thickness, nothing but structure was hit in them either and at least
  // kGhostCrossings cells that were hit with it (within kGhostAfter batches of its last hit)
  // have been seen through since their own last hit: the body it was part of has gone from where
  // the beams can tell. A body still there is hit by the beams beside it (a lidar's rows are
  // 13 cm apart at 2.5 m, a person 0.3 m thick and 1.8 m tall); one hidden from every scanner
  // (behind something, or the crane's own link) has nothing seen through beside it and stays. A
  // cell between a standing sensor's rows, hit while it moved, is never crossed itself: without
  // this it would hold the separation until the crane moves. Counted in batches, not seconds:
  // the collision server's map, dated by the scans' ages, decides as the simulator's does.
  const uint32_t last = last_hit_batch_[static_cast<std::size_t>(idx)];
  if (last == 0 || batch_ - last <= kGhostAfter) return false;
  const int r = std::max(1, static_cast<int>(std::ceil(kGhostRadius / resolution_ - 1e-9)));
  int seen_through = 0;
  for (int k = std::max(0, a.z() - r); k <= std::min(dims_.z() - 1, a.z() + r); ++k)
    for (int j = std::max(0, a.y() - r); j <= std::min(dims_.y() - 1, a.y() + r); ++j)
      for (int i = std::max(0, a.x() - r); i <= std::min(dims_.x() - 1, a.x() + r); ++i) {
        const auto n = static_cast<std::size_t>(ToIndex(i, j, k));
        if (flags_[n] & kStructure) continue;
        const uint32_t hit = last_hit_batch_[n];  // 0: never hit
        if (hit == 0) continue;
        if (batch_ - hit <= kGhostAfter) return false;
        seen_through += hit + kGhostAfter >= last && last_crossed_batch_[n] > hit;
      }
  return seen_through >= kGhostCrossings;
}

std::vector<Eigen::Vector3f> ObservedSpace::ArrivedCentres() const {
  std::vector<Eigen::Vector3f> c;
  // Structure: seen occupied before it was ever seen free with confidence (it stays structure when
  // a link shades it and grazing beams see through it). A cell beside it that is now hit, now
  // seen through, is that surface's range noise (3σ is below a cell), not something that arrived.
  // So is a cell beside never-observed space on the same level: the face of something whose
  // inside no beam has crossed, where it lies on a cell boundary and its hits fall in front of
  // it (what arrives in space seen free has its far side still seen free; above and below, the
  // rows between a lidar's beams may be unobserved, so only the neighbours on its level count —
  // the diagonal ones too: at a box's corner the cell beside both faces touches the box's
  // never-observed inside only across its corner, and grazing beams see through it between hits).
  const auto structure = [this](int i, int j, int k, bool level) {
    if (i < 0 || j < 0 || k < 0 || i >= dims_.x() || j >= dims_.y() || k >= dims_.z()) return false;
    const Index n = ToIndex(i, j, k);
    return (flags_[static_cast<std::size_t>(n)] & kStructure) || (level && State(n) == ObservedState::kUnobserved);
  };
  for (Index idx : occupied_) {
    const uint8_t f = flags_[static_cast<std::size_t>(idx)];
    if (!(f & kSeenFree) || (f & kStructure)) continue;
    const Eigen::Vector3i a = Coords(idx);
    bool beside = false;
    for (int dk = -1; dk <= 1 && !beside; ++dk)
      for (int dj = -1; dj <= 1 && !beside; ++dj)
        for (int di = -1; di <= 1 && !beside; ++di)
          beside = structure(a.x() + di, a.y() + dj, a.z() + dk, dk == 0);
    if (!beside && !Dismissed(idx, a)) c.push_back(Centre(idx));
  }
  return c;
}

std::vector<Eigen::Vector3f> ObservedSpace::HiddenPersonFrontier(double width, double band_lo, double band_hi) const {
  std::vector<Eigen::Vector3f> out;
  if (!(width > 0) || !(band_hi > band_lo) || frontier_.empty()) return out;
  const int w = std::max(1, static_cast<int>(std::ceil(width / resolution_ - 1e-9)));
  const int k_lo = std::max(0, static_cast<int>(std::floor(band_lo / resolution_ + 0.5)));
  const int k_hi = std::min(dims_.z(), static_cast<int>(std::ceil(band_hi / resolution_ - 1e-9)));  // exclusive
  const int nx = dims_.x(), ny = dims_.y();
  if (k_hi - k_lo < 1 || w > nx || w > ny || k_hi > dims_.z()) return out;
  // A column can hold a hiding person's body when every cell of it in the band is unobserved;
  // a body is a w × w square of such columns (S: their prefix sums). A column is in the opening
  // when a full square covers it (A: prefix sums of the squares' corners).
  const auto at = [nx](std::vector<int32_t>& v, int i, int j) -> int32_t& {
    return v[static_cast<std::size_t>(j) * static_cast<std::size_t>(nx + 1) + static_cast<std::size_t>(i)];
  };
  std::vector<int32_t> S(static_cast<std::size_t>(nx + 1) * static_cast<std::size_t>(ny + 1), 0), A(S.size(), 0);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      bool hidden = true;
      for (int k = k_lo; k < k_hi && hidden; ++k) hidden = State(ToIndex(i, j, k)) == ObservedState::kUnobserved;
      at(S, i + 1, j + 1) = (hidden ? 1 : 0) + at(S, i, j + 1) + at(S, i + 1, j) - at(S, i, j);
    }
  const auto window = [&](std::vector<int32_t>& P, int i0, int j0, int i1, int j1) {  // sum over [i0, i1) × [j0, j1)
    return at(P, i1, j1) - at(P, i0, j1) - at(P, i1, j0) + at(P, i0, j0);
  };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const bool body = i + w <= nx && j + w <= ny && window(S, i, j, i + w, j + w) == w * w;
      at(A, i + 1, j + 1) = (body ? 1 : 0) + at(A, i, j + 1) + at(A, i + 1, j) - at(A, i, j);
    }
  for (Index idx : frontier_) {
    const Eigen::Vector3i c = Coords(idx);
    if (c.z() < k_lo || c.z() >= k_hi) continue;
    if (window(A, std::max(0, c.x() - w + 1), std::max(0, c.y() - w + 1), c.x() + 1, c.y() + 1) > 0) out.push_back(Centre(idx));
  }
  return out;
}

std::vector<float> ObservedSpace::EnvironmentSeenTimes() const {
  std::vector<float> t;
  t.reserve(occupied_.size() + frontier_.size());
  for (Index idx : occupied_) t.push_back(last_hit_s_[static_cast<std::size_t>(idx)]);
  t.resize(occupied_.size() + frontier_.size(), std::numeric_limits<float>::quiet_NaN());
  return t;
}

double ObservedSpace::LastHitAt(const Eigen::Vector3d& p_W) const {
  Eigen::Vector3i c;
  if (!CellOf(p_W, &c)) return std::numeric_limits<double>::quiet_NaN();
  return last_hit_s_[static_cast<std::size_t>(ToIndex(c.x(), c.y(), c.z()))];
}

std::vector<Eigen::Vector3d> ObservedSpace::DeclaredFreeCentres() const {
  std::vector<Eigen::Vector3d> c;
  for (std::size_t s = 0; s < flags_.size(); ++s)  // padding cells have no flags
    if ((flags_[s] & kDeclaredFree) && !(flags_[s] & kObserved)) c.push_back(Centre(static_cast<Index>(s)).cast<double>());
  return c;
}

ObservedSpace::CountedAs ObservedSpace::Counted(Index idx) const {
  const uint8_t f = flags_[static_cast<std::size_t>(idx)];
  if (f & kObserved) return log_odds_[static_cast<std::size_t>(idx)] > 0.0f ? kCountedOccupied : kCountedFree;
  return (f & kDeclaredFree) ? kCountedDeclaredFree : kCountedNone;
}

ObservedSpaceCounts ObservedSpace::Counts() const {
  ObservedSpaceCounts n;
  n.cells = cells_;
  // Kept as the cells change (Commit, DeclareFree): a pass over every cell at every merge was
  // a tenth of a live map's time.
  n.occupied = counted_[kCountedOccupied];
  n.free = counted_[kCountedFree];
  n.declared_free = counted_[kCountedDeclaredFree];
  n.unobserved = cells_ - n.occupied - n.free - n.declared_free;
  n.frontier = frontier_.size();
  return n;
}

}  // namespace craneguard

namespace craneguard {

ObservationTimes ObservedSpace::Observations() const {
  ObservationTimes t;
  t.area = area_;
  t.brick_m = resolution_ * kBrick;
  t.bricks = bricks_;
  t.newest_s = brick_seen_s_;
  return t;
}

double ObservationTimes::NewestIn(const Aabb& box_W) const noexcept {
  double newest = -std::numeric_limits<double>::infinity();
  if (!(brick_m > 0) || newest_s.empty() || !box_W.min.allFinite() || !box_W.max.allFinite()) return newest;
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    // Clamped in double before the cast: a box far outside the grid cannot overflow an int.
    const double l = std::floor((box_W.min[a] - area.min[a]) / brick_m), h = std::floor((box_W.max[a] - area.min[a]) / brick_m);
    if (h < 0 || l >= bricks[a] || l > h) return newest;
    lo[a] = static_cast<int>(std::max(0.0, l));
    hi[a] = static_cast<int>(std::min(static_cast<double>(bricks[a] - 1), h));
  }
  for (int k = lo[2]; k <= hi[2]; ++k)
    for (int j = lo[1]; j <= hi[1]; ++j)
      for (int i = lo[0]; i <= hi[0]; ++i)
        newest = std::max(newest, newest_s[(static_cast<std::size_t>(k) * static_cast<std::size_t>(bricks[1]) + static_cast<std::size_t>(j)) *
                                               static_cast<std::size_t>(bricks[0]) + static_cast<std::size_t>(i)]);
  return newest;
}

}  // namespace craneguard
