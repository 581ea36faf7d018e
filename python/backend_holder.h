#pragma once
// The Python `Backend`: a configured DistanceBackend and its configuration. A CollisionWorld takes
// the backend over (it owns its backend in C++), after which this holder is empty.

#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <pybind11/pybind11.h>

#include "craneguard/common/error.h"
#include "craneguard/distance/distance_backend.h"

namespace craneguard::python {

struct Backend {
  std::unique_ptr<DistanceBackend> backend;
  BackendConfig config;
  int num_objects = 0;
  int num_pairs = 0;
  std::vector<ClearanceBound> bounds;                 // per object (ObjectGeometry::bound)
  /// Per object: where its points sit in the frame a query's pose places (a georeferenced
  /// cloud's X_W_local; identity otherwise), so a pose places the file's frame as in `craneguard query`.
  std::vector<Eigen::Isometry3d> X_frame_points;
  std::vector<std::pair<ObjectId, ObjectId>> pair_objects;  // per pair

  /// The pair's certified-bound terms as `craneguard query` forms them: A's own bound plus B's,
  /// B's covering radius counted as covering_b.
  ClearanceBound PairBound(PairId pair) const {
    const auto [a, b] = pair_objects[static_cast<std::size_t>(pair)];
    const ClearanceBound& A = bounds[static_cast<std::size_t>(a)];
    ClearanceBound B = bounds[static_cast<std::size_t>(b)];
    if (B.terms & kTermCoveringA) B.terms = (B.terms & ~kTermCoveringA) | kTermCoveringB;
    return {A.radius_m + B.radius_m, A.terms | B.terms};
  }

  /// The pose of object `id`'s points for a pose X_WO of its frame.
  Eigen::Isometry3d PointsPose(ObjectId id, const Eigen::Isometry3d& X_WO) const {
    return X_WO * X_frame_points[static_cast<std::size_t>(id)];
  }

  /// @throws ArgumentError once a CollisionWorld has taken the backend.
  DistanceBackend& get() const {
    if (!backend) throw ArgumentError("this Backend now belongs to a CollisionWorld; create another with create_backend()");
    return *backend;
  }
};

/// A BackendConfig from None (the defaults), a BackendConfig, a YAML string (a `distance:` section
/// or its content) or a dict (e.g. {"backend": "eobb", "margin": 0.3, "delta_x": 0.35}).
/// @throws LoadError naming the key for bad values.
BackendConfig BackendConfigFromPython(const pybind11::handle& config);

}  // namespace craneguard::python
