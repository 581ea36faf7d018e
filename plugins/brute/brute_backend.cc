// brute: every point of A against every point of B, in double precision. The ground truth
// the other backends are validated against.

#include <memory>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/distance/closest_pair.h"
#include "craneguard/distance/pairwise_backend.h"

namespace craneguard {
namespace {

struct BruteObject {
  Eigen::Matrix3Xf points;
  PointsSoA soa;  // the same points in double, for the kernel
};
struct BruteWorkspace {
  PointsSoA b_in_a;  // scratch: B's points in A's frame
};

class BruteBackend final : public PairwiseBackend<BruteObject, BruteWorkspace> {
 public:
  std::string name() const override { return "brute"; }

  void Configure(const BackendConfig& config) override { config.CheckOnlyKeys({}); }

 protected:
  void DoComputeDistance(PairId id, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, double margin,
                         PairResult* result) noexcept override {
    PairEntry& pair = this->pair(id);
    const BruteObject& a = object(pair.a);
    const BruteObject& b = object(pair.b);
    const int32_t na = static_cast<int32_t>(a.points.cols()), nb = static_cast<int32_t>(b.points.cols());
    PointsSoA& b_in_a = pair.ws.b_in_a;
    TransformPoints(X_WA.inverse() * X_WB, b.points, nullptr, nb, &b_in_a);
    const ClosestPair best = FindClosestPair(a.soa.x.data(), a.soa.y.data(), a.soa.z.data(), na, b_in_a.x.data(),
                                             b_in_a.y.data(), b_in_a.z.data(), nb);
    FillPointResult(X_WA, X_WB, a.points.col(best.a).cast<double>(), b.points.col(best.b).cast<double>(), best.a,
                    best.b, margin, result);
    result->examined_a = na;
    result->examined_b = nb;
  }

  std::unique_ptr<BruteObject> BuildObject(const ObjectGeometry& object) const override {
    CheckPoints(object);
    auto o = std::make_unique<BruteObject>(BruteObject{object.points.points, {}});
    o->soa.resize(object.points.size());
    TransformPoints(Eigen::Isometry3d::Identity(), o->points, nullptr, static_cast<int32_t>(o->points.cols()), &o->soa);
    return o;
  }

  void PreparePair(BruteObject&, BruteObject& b, BruteWorkspace* ws) override {
    ws->b_in_a.resize(static_cast<std::size_t>(b.points.cols()));
  }
};

}  // namespace
}  // namespace craneguard

CRANEGUARD_PLUGIN_ABI()

extern "C" void craneguard_register_backends(craneguard::BackendRegistry* registry) {
  registry->Register("brute", "exact: every point against every point (ground truth)",
                     [] { return std::make_unique<craneguard::BruteBackend>(); });
}
