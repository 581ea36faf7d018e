// brute: every point of A against every point of B, in double precision. The ground truth
// the other backends are validated against.

#include <vector>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/distance/closest_pair.h"

namespace craneguard {
namespace {

class BruteBackend final : public DistanceBackend {
 public:
  std::string name() const override { return "brute"; }

  void Configure(const BackendConfig& config) override { config.CheckOnlyKeys({}); }

  ObjectId AddObject(const ObjectGeometry& object) override {
    objects_.push_back(MakeObject(object));
    return static_cast<ObjectId>(objects_.size() - 1);
  }

  void UpdateObject(ObjectId id, const ObjectGeometry& object) override {
    CG_THROW_UNLESS(id >= 0 && id < static_cast<ObjectId>(objects_.size()), "unknown object id ", id);
    objects_[static_cast<std::size_t>(id)] = MakeObject(object);
    for (auto& p : pairs_)
      if (p.b == id) p.b_in_a.resize(objects_[static_cast<std::size_t>(id)].points.cols());
  }

  PairId AddPair(ObjectId a, ObjectId b) override {
    CheckPairIds(a, b, objects_.size());
    pairs_.push_back(Pair{a, b, {}});
    pairs_.back().b_in_a.resize(objects_[static_cast<std::size_t>(b)].points.cols());
    return static_cast<PairId>(pairs_.size() - 1);
  }

 protected:
  int32_t num_pairs() const override { return static_cast<int32_t>(pairs_.size()); }

  void DoComputeDistance(PairId id, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, double margin,
                         PairResult* result) noexcept override {
    Pair& pair = pairs_[static_cast<std::size_t>(id)];
    const Object& a = objects_[static_cast<std::size_t>(pair.a)];
    const Object& b = objects_[static_cast<std::size_t>(pair.b)];
    const int32_t na = static_cast<int32_t>(a.points.cols()), nb = static_cast<int32_t>(b.points.cols());
    TransformPoints(X_WA.inverse() * X_WB, b.points, nullptr, nb, &pair.b_in_a);
    const ClosestPair best = FindClosestPair(a.soa.x.data(), a.soa.y.data(), a.soa.z.data(), na, pair.b_in_a.x.data(),
                                             pair.b_in_a.y.data(), pair.b_in_a.z.data(), nb);
    FillPointResult(X_WA, X_WB, a.points.col(best.a).cast<double>(), b.points.col(best.b).cast<double>(), best.a,
                    best.b, margin, result);
    result->examined_a = na;
    result->examined_b = nb;
  }

 private:
  struct Object {
    Eigen::Matrix3Xf points;
    PointsSoA soa;  // the same points in double, for the kernel
  };
  struct Pair {
    ObjectId a, b;
    PointsSoA b_in_a;  // scratch: B's points in A's frame
  };
  static Object MakeObject(const ObjectGeometry& object) {
    CheckPoints(object);
    Object o{object.points.points, {}};
    o.soa.resize(object.points.size());
    TransformPoints(Eigen::Isometry3d::Identity(), o.points, nullptr, static_cast<int32_t>(o.points.cols()), &o.soa);
    return o;
  }

  std::vector<Object> objects_;
  std::vector<Pair> pairs_;
};

}  // namespace
}  // namespace craneguard

CRANEGUARD_PLUGIN_ABI()

extern "C" void craneguard_register_backends(craneguard::BackendRegistry* registry) {
  registry->Register("brute", "exact: every point against every point (ground truth)",
                     [] { return std::make_unique<craneguard::BruteBackend>(); });
}
