// fcl: the reference backend, on FCL 0.7 (which uses libccd for its convex solvers).
//
// Objects are built from the best geometry they carry: an OctoMap becomes an fcl::OcTree, a
// triangle mesh a BVH of OBBRSS volumes, and a bare point cloud (or every object, with
// `mode: points`) a BVH of degenerate triangles (p, p, p), one per point. FCL's own
// BVH_MODEL_POINTCLOUD models crash in distance queries (FCL 0.7; pinned in
// tests/distance/fcl_quirks_test.cc), and a degenerate triangle's distance is exactly the
// point's, so point mode equals brute force.
//
// FCL 0.7 returns mesh-vs-OcTree nearest points in the order (octree, mesh) whatever the object
// order; this backend swaps them back. FCL allocates inside its queries, so this backend is a
// reference for validation, not for the real-time loop.

#include <memory>
#include <vector>

#include <fcl/fcl.h>
#include <octomap/OcTree.h>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/distance/pairwise_backend.h"

namespace craneguard {
namespace {

enum class Kind { kMesh, kOcTree, kPoints };

std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> MeshModel(const TriangleMesh& mesh) {
  auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> v(mesh.num_vertices());
  std::vector<fcl::Triangle> t(mesh.num_triangles());
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i) v[static_cast<std::size_t>(i)] = mesh.vertices.col(i);
  for (Eigen::Index i = 0; i < mesh.triangles.cols(); ++i)
    t[static_cast<std::size_t>(i)] = fcl::Triangle(static_cast<std::size_t>(mesh.triangles(0, i)),
                                                   static_cast<std::size_t>(mesh.triangles(1, i)),
                                                   static_cast<std::size_t>(mesh.triangles(2, i)));
  model->beginModel(static_cast<int>(t.size()), static_cast<int>(v.size()));
  model->addSubModel(v, t);
  model->endModel();
  return model;
}

std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> PointModel(const PointCloud& cloud) {
  auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> v(cloud.size());
  std::vector<fcl::Triangle> t(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    v[i] = cloud.points.col(static_cast<Eigen::Index>(i)).cast<double>();
    t[i] = fcl::Triangle(i, i, i);
  }
  model->beginModel(static_cast<int>(t.size()), static_cast<int>(v.size()));
  model->addSubModel(v, t);
  model->endModel();
  return model;
}

struct FclObject {
  Kind kind = Kind::kPoints;
  std::shared_ptr<fcl::CollisionGeometryd> geometry;
};
// Each pair owns its own poseable objects over the shared geometry, so pairs can be queried from
// different threads.
struct FclPair {
  std::unique_ptr<fcl::CollisionObjectd> object_a, object_b;
};

class FclBackend final : public PairwiseBackend<FclObject, FclPair> {
 public:
  std::string name() const override { return "fcl"; }

  void Configure(const BackendConfig& config) override {
    config.CheckOnlyKeys({"mode"});
    const std::string mode = config.GetString("mode", "mesh");
    if (mode != "mesh" && mode != "points")
      throw LoadError(config.source + ".mode", "must be 'mesh' or 'points', got '" + mode + "'");
    points_only_ = mode == "points";
  }

 protected:
  void DoComputeDistance(PairId id, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, double margin,
                         PairResult* result) noexcept override {
    PairEntry& entry = this->pair(id);
    const Kind kind_a = object(entry.a).kind;
    const Kind kind_b = object(entry.b).kind;
    FclPair& pair = entry.ws;
    try {
      pair.object_a->setTransform(fcl::Transform3d(X_WA.matrix()));
      pair.object_b->setTransform(fcl::Transform3d(X_WB.matrix()));
      pair.object_a->computeAABB();
      pair.object_b->computeAABB();
      fcl::DistanceRequestd request(true);
      fcl::DistanceResultd answer;
      const double d = fcl::distance(pair.object_a.get(), pair.object_b.get(), request, answer);
      Eigen::Vector3d p_WCa = answer.nearest_points[0], p_WCb = answer.nearest_points[1];
      // FCL 0.7 puts the octree's point first even when the octree is the second object.
      if (kind_b == Kind::kOcTree && kind_a != Kind::kOcTree) std::swap(p_WCa, p_WCb);
      result->distance = std::max(0.0, d);  // FCL reports touching or overlapping as ≤ 0
      if (d <= 0.0) p_WCb = p_WCa;
      result->p_WCa = p_WCa;
      result->p_WCb = p_WCb;
      result->p_ACa = X_WA.inverse() * p_WCa;
      result->p_BCb = X_WB.inverse() * p_WCb;
      const Eigen::Vector3d d_W = p_WCa - p_WCb;
      result->nhat_BA_W = d_W.norm() > 0 ? Eigen::Vector3d(d_W.normalized()) : Eigen::Vector3d::Zero();
      result->status = result->distance <= margin ? DistanceStatus::kWithinMargin : DistanceStatus::kBeyondMargin;
    } catch (...) {
      *result = PairResult{};
      result->status = DistanceStatus::kError;
    }
  }

  std::unique_ptr<FclObject> BuildObject(const ObjectGeometry& object) const override {
    auto o = std::make_unique<FclObject>();
    if (!points_only_ && object.octree) {
      o->kind = Kind::kOcTree;
      o->geometry = std::make_shared<fcl::OcTreed>(object.octree);
    } else if (!points_only_ && object.mesh && !object.mesh->empty()) {
      o->kind = Kind::kMesh;
      o->geometry = MeshModel(*object.mesh);
    } else {
      CheckPoints(object);
      o->kind = Kind::kPoints;
      o->geometry = PointModel(object.points);
    }
    return o;
  }

  void PreparePair(FclObject& a, FclObject& b, FclPair* p) override {
    p->object_a = std::make_unique<fcl::CollisionObjectd>(a.geometry);
    p->object_b = std::make_unique<fcl::CollisionObjectd>(b.geometry);
  }

 private:
  bool points_only_ = false;
};

}  // namespace
}  // namespace craneguard

CRANEGUARD_PLUGIN_ABI()

extern "C" void craneguard_register_backends(craneguard::BackendRegistry* registry) {
  registry->Register("fcl", "FCL 0.7 reference: meshes as OBBRSS BVHs, OctoMaps as fcl::OcTree, points as degenerate triangles",
                     [] { return std::make_unique<craneguard::FclBackend>(); });
}
