// eobb: the paper's Table I. Octrees and δx-extended AABBs per object (init), then per query:
// extended OBBs from the poses, a separating-axis test, the overlap bounded in each object's own
// frame, octree range queries, and the exact closest pair among the points found.
//
// With `refine: N` (the `eobb_refined` backend uses 2), steps 7–9 are repeated N more times
// with each object's extended box replaced by the tight bounds of the points just found,
// extended by δ: the regions shrink to the parts of each object that face the other.
//
// Exactness: let (a*, b*) be a closest pair with |a* − b*| ≤ δ. Then a* lies within δ of B's
// tight box, so inside B's box extended by δ, and inside A's own box: a* is in the overlap region
// bounded in A's frame, and likewise b* in B's. Both octree queries return them, so the result
// equals brute force over the same points. A refinement keeps them: b* is among B's points
// found, so a* is within δ of their bounds, and so on. δ is max(delta_x, the query's margin), so
// every result within the margin is exact.

#include <algorithm>
#include <limits>
#include <memory>
#include <vector>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/distance/closest_pair.h"
#include "craneguard/distance/pairwise_backend.h"
#include "craneguard/geometry/box.h"
#include "craneguard/geometry/point_octree.h"

namespace craneguard {
namespace {

// Bounds, in the cloud's frame, of the points at `index`.
Aabb BoundsOf(const Eigen::Matrix3Xf& points, const int32_t* index, int32_t n) noexcept {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = -lo;
  for (int32_t k = 0; k < n; ++k) {
    lo = lo.cwiseMin(points.col(index[k]));
    hi = hi.cwiseMax(points.col(index[k]));
  }
  return {lo.cast<double>(), hi.cast<double>()};
}

struct EobbObject {
  PointOctree octree;
  Aabb tight;  // tight bounds in the object's frame; extended by δ per query
};
struct EobbPair {
  std::vector<int32_t> index_a, index_b;  // scratch, sized to each whole cloud
  PointsSoA a_sub, b_sub;
};

class EobbBackend final : public PairwiseBackend<EobbObject, EobbPair> {
 public:
  EobbBackend(std::string name, int default_refine) : name_(std::move(name)), refine_(default_refine) {}
  std::string name() const override { return name_; }

  void Configure(const BackendConfig& config) override {
    config.CheckOnlyKeys({"delta_x", "leaf_size", "refine"});
    delta_x_ = config.GetDouble("delta_x", config.margin);
    leaf_size_ = config.GetInt("leaf_size", 16);
    refine_ = config.GetInt("refine", refine_);
    if (refine_ < 0 || refine_ > 8) throw LoadError(config.source + ".refine", "must be 0..8, got " + std::to_string(refine_));
    if (!(delta_x_ >= config.margin))
      throw LoadError(config.source + ".delta_x", "must be ≥ the margin (" + std::to_string(config.margin) +
                                                      " m) for results within the margin to be exact, got " +
                                                      std::to_string(delta_x_));
    if (leaf_size_ < 1) throw LoadError(config.source + ".leaf_size", "must be ≥ 1, got " + std::to_string(leaf_size_));
  }

 protected:
  void DoComputeDistance(PairId id, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, double margin,
                         PairResult* result) noexcept override {
    PairEntry& entry = this->pair(id);
    const EobbObject& a = object(entry.a);
    const EobbObject& b = object(entry.b);
    EobbPair& pair = entry.ws;
    const double delta = std::max(delta_x_, margin);
    // Step 5: extended OBBs from the tight AABBs and the poses.
    const Obb eobb_a{X_WA, a.tight.Inflated(delta)};
    const Obb eobb_b{X_WB, b.tight.Inflated(delta)};
    // Step 6: separated boxes, no risk.
    if (!ObbsIntersect(eobb_a, eobb_b)) return;
    // Steps 7–8: the overlap, bounded in each object's own frame.
    const Aabb region_a = OverlapBoundsInFrameOf(eobb_a, eobb_b);
    const Aabb region_b = OverlapBoundsInFrameOf(eobb_b, eobb_a);
    if (region_a.empty() || region_b.empty()) return;
    // Step 9: the octree points inside.
    int32_t na = a.octree.QueryBox(region_a, pair.index_a.data(), static_cast<int>(pair.index_a.size()));
    int32_t nb = b.octree.QueryBox(region_b, pair.index_b.data(), static_cast<int>(pair.index_b.size()));
    for (int r = 0; r < refine_ && na > 0 && nb > 0; ++r) {
      const Obb found_b{X_WB, BoundsOf(b.octree.points(), pair.index_b.data(), nb).Inflated(delta)};
      na = a.octree.QueryBox(OverlapBoundsInFrameOf({X_WA, a.tight}, found_b), pair.index_a.data(),
                             static_cast<int>(pair.index_a.size()));
      if (na == 0) break;
      const Obb found_a{X_WA, BoundsOf(a.octree.points(), pair.index_a.data(), na).Inflated(delta)};
      nb = b.octree.QueryBox(OverlapBoundsInFrameOf({X_WB, b.tight}, found_a), pair.index_b.data(),
                             static_cast<int>(pair.index_b.size()));
    }
    result->examined_a = na;
    result->examined_b = nb;
    if (na == 0 || nb == 0) return;
    // Steps 10–11: both subsets in A's frame, then the exact closest pair among them.
    TransformPoints(Eigen::Isometry3d::Identity(), a.octree.points(), pair.index_a.data(), na, &pair.a_sub);
    TransformPoints(X_WA.inverse() * X_WB, b.octree.points(), pair.index_b.data(), nb, &pair.b_sub);
    const ClosestPair best = FindClosestPair(pair.a_sub.x.data(), pair.a_sub.y.data(), pair.a_sub.z.data(), na,
                                             pair.b_sub.x.data(), pair.b_sub.y.data(), pair.b_sub.z.data(), nb);
    const int32_t ia = pair.index_a[static_cast<std::size_t>(best.a)];
    const int32_t ib = pair.index_b[static_cast<std::size_t>(best.b)];
    FillPointResult(X_WA, X_WB, a.octree.points().col(ia).cast<double>(), b.octree.points().col(ib).cast<double>(),
                    a.octree.original_index()[static_cast<std::size_t>(ia)],
                    b.octree.original_index()[static_cast<std::size_t>(ib)], margin, result);
    result->examined_a = na;
    result->examined_b = nb;
  }

  std::unique_ptr<EobbObject> BuildObject(const ObjectGeometry& object) const override {
    CheckPoints(object);
    return std::make_unique<EobbObject>(EobbObject{PointOctree(object.points, leaf_size_), Aabb::Of(object.points.points)});
  }

  void PreparePair(EobbObject& a, EobbObject& b, EobbPair* p) override {
    const std::size_t na = a.octree.size(), nb = b.octree.size();
    p->index_a.assign(na, 0);
    p->index_b.assign(nb, 0);
    p->a_sub.resize(na);
    p->b_sub.resize(nb);
  }

 private:
  std::string name_;
  int refine_ = 0;
  double delta_x_ = 0.3;
  int leaf_size_ = 16;
};

}  // namespace
}  // namespace craneguard

CRANEGUARD_PLUGIN_ABI()

extern "C" void craneguard_register_backends(craneguard::BackendRegistry* registry) {
  registry->Register("eobb", "the paper's Table I: extended OBBs, SAT, octree range queries, exact within δx",
                     [] { return std::make_unique<craneguard::EobbBackend>("eobb", 0); });
  registry->Register("eobb_refined", "Table I with two refinements of the overlap regions (refine: 2), still exact",
                     [] { return std::make_unique<craneguard::EobbBackend>("eobb_refined", 2); });
}
