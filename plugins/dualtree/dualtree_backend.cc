// dualtree: the production backend. A k-d tree per object, then per query a depth-first
// dual-tree branch and bound under the pair's relative pose, warm-started from the previous
// cycle's closest pair, pruned at the margin, with a float SIMD leaf kernel whose candidates are
// re-evaluated in double (dual_tree_query.cc says why each piece is there).
//
// Exactness: every box bound is a true lower bound (inflated by the float rounding bound), a
// node pair is only dropped when its bound exceeds the best exact distance found or the margin,
// and every leaf pair that could hold a pair within the float error of the best is re-evaluated
// in brute force's own double arithmetic with its tie rule. So whenever the true distance is
// ≤ margin the result is brute force's pair and distance, bit for bit (up to ties).
//
// Bounded worst case: a query expands at most `max_node_pairs` node pairs, keeps at most
// `max_open_pairs` open and (optionally) stops at `deadline_us`; cut short, it returns
// kBudgetExhausted with a distance no larger than the truth (the smallest open bound).

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/distance/pairwise_backend.h"
#include "dual_tree_query.h"
#include "kd_tree.h"

namespace craneguard {
namespace {

using internal::DualTreeAnswer;
using internal::DualTreeOutcome;
using internal::KdTree;

struct DualTreePair {
  bool s_is_a = true;  // A's tree is the one moved into the other's frame (the smaller one)
  internal::DualTreeWorkspace ws;
};

class DualTreeBackend final : public PairwiseBackend<KdTree, DualTreePair> {
 public:
  std::string name() const override { return "dualtree"; }

  void Configure(const BackendConfig& config) override {
    config.CheckOnlyKeys({"leaf_size", "max_node_pairs", "max_open_pairs", "deadline_us", "warm_start"});
    auto integer = [&](const std::string& key, double fallback, double lo, double hi) {
      const double v = config.GetDouble(key, fallback);
      if (!(v >= lo && v <= hi) || v != std::floor(v))
        throw LoadError(config.source + "." + key,
                        "must be an integer in [" + Format(lo) + ", " + Format(hi) + "], got " + Format(v));
      return v;
    };
    leaf_size_ = static_cast<int>(integer("leaf_size", leaf_size_, 1, internal::kLeafSlots));
    limits_.max_node_pairs = static_cast<int64_t>(integer("max_node_pairs", 200000, 1, 1e9));
    max_open_ = static_cast<int32_t>(integer("max_open_pairs", 16384, 2, 1 << 24));
    const double deadline_us = config.GetDouble("deadline_us", 0.0);
    if (!(deadline_us >= 0.0 && deadline_us <= 1e6))
      throw LoadError(config.source + ".deadline_us", "must be in [0, 1e6] µs (0: none), got " + Format(deadline_us));
    limits_.deadline_s = deadline_us * 1e-6;
    const std::string warm = config.GetString("warm_start", "true");
    if (warm != "true" && warm != "false")
      throw LoadError(config.source + ".warm_start", "must be true or false, got '" + warm + "'");
    warm_start_ = warm == "true";
  }

 protected:
  void DoComputeDistance(PairId id, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, double margin,
                         PairResult* result) noexcept override {
    PairEntry& entry = this->pair(id);
    const KdTree& a = object(entry.a);
    const KdTree& b = object(entry.b);
    DualTreePair& pair = entry.ws;
    // The same expression brute force uses, so the double re-evaluation matches it bit for bit.
    const Eigen::Isometry3d X_AB = X_WA.inverse() * X_WB;
    // A hair above the margin: a pair at the margin itself must not be lost to the last bit of
    // the world-frame distance; FillPointResult decides the status from that distance.
    const double threshold = margin * (1.0 + 1e-12) + 1e-12;
    const DualTreeAnswer ans =
        pair.s_is_a ? internal::FindClosestPairDualTree(a, b, X_AB, true, threshold, limits_, warm_start_, &pair.ws)
                    : internal::FindClosestPairDualTree(b, a, X_AB, false, threshold, limits_, warm_start_, &pair.ws);
    const auto saturate = [](int64_t v) {
      return static_cast<int32_t>(std::min<int64_t>(v, std::numeric_limits<int32_t>::max()));
    };
    if (ans.outcome == DualTreeOutcome::kFound) {
      const int32_t ia = pair.s_is_a ? ans.s : ans.l, ib = pair.s_is_a ? ans.l : ans.s;
      FillPointResult(X_WA, X_WB, a.points().col(ia).cast<double>(), b.points().col(ib).cast<double>(), ia, ib, margin,
                      result);
    } else if (ans.outcome == DualTreeOutcome::kExhausted) {
      result->status = DistanceStatus::kBudgetExhausted;
      result->distance = ans.lower_bound;
    }
    result->examined_a = saturate(pair.s_is_a ? ans.points_s : ans.points_l);
    result->examined_b = saturate(pair.s_is_a ? ans.points_l : ans.points_s);
  }

  std::unique_ptr<KdTree> BuildObject(const ObjectGeometry& object) const override {
    CheckPoints(object);
    return std::make_unique<KdTree>(object.points.points, leaf_size_);
  }

  void PreparePair(KdTree& a, KdTree& b, DualTreePair* p) override {
    p->s_is_a = a.nodes().size() <= b.nodes().size();
    p->ws.Resize(p->s_is_a ? a : b, max_open_);
  }

 private:
  static std::string Format(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }

  int leaf_size_ = internal::kLeafSlots;
  internal::DualTreeLimits limits_;
  int32_t max_open_ = 16384;
  bool warm_start_ = true;
};

}  // namespace
}  // namespace craneguard

CRANEGUARD_PLUGIN_ABI()

extern "C" void craneguard_register_backends(craneguard::BackendRegistry* registry) {
  registry->Register("dualtree",
                     "exact within the margin: k-d trees, depth-first dual-tree branch and bound, warm start, "
                     "float SIMD leaves re-checked in double, bounded work (kBudgetExhausted)",
                     [] { return std::make_unique<craneguard::DualTreeBackend>(); });
}
