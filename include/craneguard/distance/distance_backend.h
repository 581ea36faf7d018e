#pragma once
/// @file
/// The backend contract: an initialization phase per object and per pair, then a
/// real-time calculation phase per pair. Backends are plugins chosen by name (BackendRegistry);
/// PairwiseBackend (pairwise_backend.h) keeps their objects and pairs with one update rule.

#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "craneguard/distance/backend_config.h"
#include "craneguard/distance/clearance_bound.h"
#include "craneguard/distance/pair_result.h"
#include "craneguard/geometry/point_cloud.h"
#include "craneguard/geometry/triangle_mesh.h"

namespace octomap {
class OcTree;
}

namespace craneguard {

/// What a backend may build an object from, all in the object's own frame O. Point backends use
/// `points`; mesh backends use `mesh` or `octree` when present and fall back to the points.
struct ObjectGeometry {
  std::string name;
  PointCloud points;
  std::shared_ptr<const TriangleMesh> mesh;     ///< optional (crane links, scene meshes)
  std::shared_ptr<const octomap::OcTree> octree;  ///< optional (scanned environments)
  /// How far the true surface may be from this geometry (an environment's EnvironmentBound;
  /// CollisionWorld sets its links' covering radii itself). Backends ignore it.
  ClearanceBound bound;
};

using ObjectId = int32_t;
using PairId = int32_t;

class DistanceBackend {
 public:
  DistanceBackend() = default;
  DistanceBackend(const DistanceBackend&) = delete;
  DistanceBackend& operator=(const DistanceBackend&) = delete;
  virtual ~DistanceBackend() = default;

  /// The name it is registered and configured under ("eobb", "fcl", "brute", ...).
  virtual std::string name() const = 0;

  /// Reads the backend's options. Call before adding objects.
  /// @throws LoadError naming the config source and key for unknown or invalid options.
  virtual void Configure(const BackendConfig& config) = 0;

  /// Initialization phase for one object (Table I steps 1–3). Not real-time.
  /// @throws ArgumentError naming the object when it has no usable geometry for this backend.
  virtual ObjectId AddObject(const ObjectGeometry& object) = 0;

  /// Rebuilds an object (a new scan). Not real-time; pairs that use it keep working after it
  /// returns. Must not run concurrently with queries on those pairs.
  virtual void UpdateObject(ObjectId id, const ObjectGeometry& object) = 0;

  /// Preallocates the workspace for queries between a and b. Not real-time.
  /// @throws ArgumentError for unknown ids.
  virtual PairId AddPair(ObjectId a, ObjectId b) = 0;

  /// Calculation phase (Table I steps 4–11): the shortest distance between the pair's objects at
  /// poses X_WA, X_WB, or kBeyondMargin. RT-safe: no allocation, no exception, no lock. Queries on
  /// different pairs may run concurrently; one pair's queries must not.
  void ComputeDistance(PairId pair, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, double margin,
                       PairResult* result) noexcept;

 protected:
  /// Called with validated inputs: finite poses, 0 < margin < inf, a known pair.
  virtual void DoComputeDistance(PairId pair, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB,
                                 double margin, PairResult* result) noexcept = 0;
  virtual int32_t num_pairs() const = 0;

  /// For AddPair: both ids name one of `num_objects` objects. @throws ArgumentError.
  static void CheckPairIds(ObjectId a, ObjectId b, std::size_t num_objects);
  /// For point backends: the object has points, all finite. @throws ArgumentError naming it.
  static void CheckPoints(const ObjectGeometry& object);
};

/// Fills the result fields shared by every point backend from A's point p_ACa and B's point
/// p_BCb (and their cloud indices).
void FillPointResult(const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& p_ACa,
                     const Eigen::Vector3d& p_BCb, int32_t index_a, int32_t index_b, double margin,
                     PairResult* result) noexcept;

}  // namespace craneguard
