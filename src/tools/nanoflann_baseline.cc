#include "nanoflann_baseline.h"

#include <algorithm>
#include <limits>
#include <memory>
#include <vector>

#include "craneguard/distance/pairwise_backend.h"
#include "geometry/cloud_kd_tree.h"

namespace craneguard::tools {
namespace {

// The library's adaptor and tree over a cloud's float columns (geometry/cloud_kd_tree.h).
using CloudAdaptor = internal::CloudAdaptor;
using Tree = internal::CloudKdTree;

// The nearest point strictly inside a squared radius that shrinks as points are found.
struct BoundedNearest {
  float radius_sq;
  uint32_t index = std::numeric_limits<uint32_t>::max();
  std::size_t size() const { return index == std::numeric_limits<uint32_t>::max() ? 0 : 1; }
  bool full() const { return true; }
  bool addPoint(float dist_sq, uint32_t i) {
    if (dist_sq < radius_sq) {
      radius_sq = dist_sq;
      index = i;
    }
    return true;
  }
  float worstDist() const { return radius_sq; }
};

struct BaselineObject {
  Eigen::Matrix3Xf points;
  Eigen::Vector3f lo, hi;
  CloudAdaptor adaptor;  // points at `points`
  std::unique_ptr<Tree> tree;
};
struct BaselinePair {
  int32_t warm_q = -1, warm_t = -1;
};

class NanoflannBaseline final : public PairwiseBackend<BaselineObject, BaselinePair> {
 public:
  std::string name() const override { return "nanoflann"; }
  void Configure(const BackendConfig& config) override { config.CheckOnlyKeys({}); }

 protected:
  using Object = BaselineObject;

  void DoComputeDistance(PairId id, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, double margin,
                         PairResult* result) noexcept override {
    PairEntry& entry = this->pair(id);
    const Object& a = object(entry.a);
    const Object& b = object(entry.b);
    BaselinePair& pair = entry.ws;
    // Query with the smaller cloud Q against the larger one's tree T.
    const bool q_is_a = a.points.cols() <= b.points.cols();
    const Object& q = q_is_a ? a : b;
    const Object& t = q_is_a ? b : a;
    const Eigen::Isometry3d X_TQ = q_is_a ? X_WB.inverse() * X_WA : X_WA.inverse() * X_WB;
    const Eigen::Matrix3f R = X_TQ.linear().cast<float>();
    const Eigen::Vector3f p = X_TQ.translation().cast<float>();
    float bound_sq = static_cast<float>(margin * margin);
    int32_t best_q = -1, best_t = -1;
    if (pair.warm_q >= 0) {  // the previous cycle's pair as the first bound
      const float d = (R * q.points.col(pair.warm_q) + p - t.points.col(pair.warm_t)).squaredNorm();
      if (d <= bound_sq) {
        bound_sq = std::nextafter(d, std::numeric_limits<float>::max());
        best_q = pair.warm_q;
        best_t = pair.warm_t;
      }
    }
    nanoflann::SearchParams params(0, 0.0f, false);
    for (Eigen::Index i = 0; i < q.points.cols(); ++i) {
      const Eigen::Vector3f x = R * q.points.col(i) + p;
      // Skip points farther than the bound from T's whole box.
      const float gap = (x - x.cwiseMax(t.lo).cwiseMin(t.hi)).squaredNorm();
      if (gap >= bound_sq) continue;
      BoundedNearest found{bound_sq};
      t.tree->findNeighbors(found, x.data(), params);
      if (found.size() == 0) continue;
      bound_sq = found.radius_sq;
      best_q = static_cast<int32_t>(i);
      best_t = static_cast<int32_t>(found.index);
    }
    if (best_q < 0) return;
    pair.warm_q = best_q;
    pair.warm_t = best_t;
    const int32_t ia = q_is_a ? best_q : best_t, ib = q_is_a ? best_t : best_q;
    FillPointResult(X_WA, X_WB, a.points.col(ia).cast<double>(), b.points.col(ib).cast<double>(), ia, ib, margin, result);
  }

  void PreparePair(Object&, Object&, BaselinePair* p) override { p->warm_q = p->warm_t = -1; }

  std::unique_ptr<Object> BuildObject(const ObjectGeometry& g) const override {
    CheckPoints(g);
    auto o = std::make_unique<Object>();
    o->points = g.points.points;
    o->lo = o->points.rowwise().minCoeff();
    o->hi = o->points.rowwise().maxCoeff();
    o->adaptor.points = &o->points;
    o->tree = std::make_unique<Tree>(3, o->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    o->tree->buildIndex();
    return o;
  }
};

}  // namespace

void RegisterNanoflannBaseline() {
  BackendRegistry::Global().Register(
      "nanoflann", "bench-only reference: nanoflann k-d tree, bounded nearest-neighbour search per point, warm start",
      [] { return std::make_unique<NanoflannBaseline>(); });
}

}  // namespace craneguard::tools
