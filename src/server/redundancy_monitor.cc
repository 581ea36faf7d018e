// CollisionService: the redundancy monitor. A second, diverse backend checks a share of the pairs
// each cycle (every `monitor.every`-th pair, in turn); a pair whose answers disagree is flagged
// until they agree again. RT path: no allocation, no lock, no throw.

#include "collision_service_internal.h"

#include <cmath>

namespace craneguard {

using protocol::Counter;

namespace {

// The monitor's rule: two diverse answers for the same pair agree when both are within the
// margin and differ by at most `bound`, or when neither sees anything nearer than margin − bound.
bool Disagree(const PairResult& a, const PairResult& b, double margin, double bound) {
  auto answered = [](const PairResult& r) {
    return r.status == DistanceStatus::kWithinMargin || r.status == DistanceStatus::kBeyondMargin;
  };
  if (!answered(a) || !answered(b)) return true;
  const bool wa = a.within_margin(), wb = b.within_margin();
  if (wa && wb) return std::abs(a.distance - b.distance) > bound;
  if (wa) return a.distance < margin - bound;
  if (wb) return b.distance < margin - bound;
  return false;
}

}  // namespace

void CollisionService::CheckWithMonitor(WorldSet& set, const std::vector<PairResult>& results) noexcept {
  const auto& pairs = set.world->pairs();
  const int every = config_.monitor.every;
  const int offset = static_cast<int>(cycle_ % static_cast<uint64_t>(every));
  set.monitor->UpdateSubset(q_, offset, every);
  const auto& checked = set.monitor->results();
  for (std::size_t i = static_cast<std::size_t>(offset); i < pairs.size(); i += static_cast<std::size_t>(every)) {
    ++counters_[static_cast<std::size_t>(Counter::kMonitorChecks)];
    const bool disagree = Disagree(results[i], checked[i], pairs[i].margin, config_.monitor.bound);
    if (disagree && !disagreeing_[i]) {
      ++counters_[static_cast<std::size_t>(Counter::kDisagreements)];
      if (ShouldLogKind(kLogDisagreement)) Log("disagreement on %s: %s says %s %.6f m, monitor %s says %s %.6f m (bound %g m)", pairs[i].name.c_str(),
          set.world->backend().name().c_str(), ToString(results[i].status), results[i].distance,
          set.monitor->backend().name().c_str(), ToString(checked[i].status), checked[i].distance, config_.monitor.bound);
    }
    if (disagree != static_cast<bool>(disagreeing_[i])) disagreeing_pairs_ += disagree ? 1 : -1;
    disagreeing_[i] = disagree ? 1 : 0;
  }
}

}  // namespace craneguard
