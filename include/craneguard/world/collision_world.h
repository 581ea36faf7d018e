#pragma once
/// @file
/// The collision world: the crane's link clouds and the static environment, the pair rules, and
/// one real-time call per control cycle that poses every link from the joint vector and answers
/// every pair with the configured backend.

#include <memory>
#include <string>
#include <vector>

#include "craneguard/distance/distance_backend.h"
#include "craneguard/geometry/box.h"
#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/surface_sampler.h"

namespace craneguard {

/// Which pairs are watched, and with what margin. Read from a `collision:` YAML section.
struct CollisionRules {
  /// Crane links checked against the environment; empty means every link with geometry except
  /// the root (which stands on the ground).
  std::vector<std::string> environment_links;
  /// Self-collision: every pair of links with geometry that are not adjacent, unless disabled.
  bool self_collision = true;
  /// Pairs never checked (besides adjacent links), as link names.
  std::vector<std::pair<std::string, std::string>> allowed;
  double environment_margin = 0.3;  ///< m, in (0, kMaxMargin]
  double self_margin = 0.2;         ///< m, in (0, kMaxMargin]
  /// Per-pair margins, "a/b" → m ("grabber/environment" for a link against the environment).
  std::vector<std::pair<std::string, double>> pair_margins;
  int points_per_link = 1000;  ///< 1..kMaxSamplePoints
  uint64_t seed = 1;
};

/// The largest margin a pair may have, m: beyond it every pair is always "near".
inline constexpr double kMaxMargin = 10.0;

/// @throws LoadError naming file and key for unknown links, bad margins or unknown keys.
CollisionRules LoadCollisionRules(const std::string& yaml_file, const std::string& section = "collision");

/// One watched pair; object A is always a crane link.
struct WatchedPair {
  std::string name;    ///< "grabber/environment", "grabber/boom"
  int link_a = -1;     ///< model link index of A
  int link_b = -1;     ///< model link index of B, or -1 for the environment
  double margin = 0.3;
  /// What the pair's clearance lower bound subtracts: A's covering radius, and B's (a link) or
  /// the environment's bound.
  ClearanceBound bound;
};

/// kBudgetExhausted: some pair's query ran out of its work budget or deadline and reported only a
/// lower bound (no pair failed): the caller slows down (the stop ramp) as for untrusted data.
enum class WorldStatus { kOk, kBadJointVector, kBackendError, kBudgetExhausted };

class CollisionWorld {
 public:
  /// Samples each link's mesh into its cloud, adds the objects and pairs to `backend`.
  /// @throws LoadError/ArgumentError for unknown link names or an empty environment.
  CollisionWorld(const RobotModel& model, const CollisionRules& rules, const ObjectGeometry& environment,
                 std::unique_ptr<DistanceBackend> backend);

  /// Poses every link for q (actuated and passive joints) and queries every pair, each result
  /// with its certified clearance_lower_bound_m (WatchedPair::bound). A link/environment pair
  /// nearer the environment's mapped-volume boundary than any scanned point answers with the
  /// boundary instead (clearance term kTermMappedBoundary; world/mapped_volume.h). RT-safe: no allocation, no
  /// exception, no lock. Results stay valid until the next call.
  WorldStatus Update(const Eigen::Ref<const Eigen::VectorXd>& q) noexcept;

  /// As Update, but queries only the pairs whose index i has i % stride == offset (the others
  /// keep their last results): a monitor spreads its work over `stride` cycles this way.
  WorldStatus UpdateSubset(const Eigen::Ref<const Eigen::VectorXd>& q, int offset, int stride) noexcept;

  /// The environment's mapped volume in W (EnvironmentModel::mapped_volume_W): outside it nothing
  /// was scanned, so its faces are a wall for every link the environment is watched for
  /// (world/mapped_volume.h). Empty (the default): no wall. Not real-time; not concurrently with
  /// Update.
  /// @throws ArgumentError for a NaN bound.
  void SetMappedVolume(const Aabb& box_W);

  /// Replaces the environment (a new scan, with its own bound). Not real-time; not concurrently
  /// with Update.
  void ReplaceEnvironment(const ObjectGeometry& environment);

  const std::vector<WatchedPair>& pairs() const { return pairs_; }
  const std::vector<PairResult>& results() const { return results_; }
  const KinematicsData& kinematics() const { return kinematics_; }
  const RobotModel& model() const { return *model_; }
  const DistanceBackend& backend() const { return *backend_; }
  /// The environment's mapped volume (W), whose faces are a wall for the links; empty: none.
  const Aabb& mapped_volume() const { return mapped_volume_W_; }
  /// The sampled cloud of a link (model link index), or null when it has none.
  const LinkCloud* link_cloud(int link) const;
  /// Smallest distance over pairs within their margins (+inf when none is).
  double MinDistance() const noexcept;
  /// Smallest certified clearance lower bound over all pairs (+inf when there are none; NaN when
  /// a pair has none, e.g. after an error: treat as unsafe).
  double MinClearanceLowerBound() const noexcept;

 private:
  const RobotModel* model_;
  std::unique_ptr<DistanceBackend> backend_;
  std::vector<LinkCloud> clouds_;
  std::vector<ObjectId> object_of_link_;  // model link index → backend object, -1
  ObjectId environment_object_ = -1;
  // The environment's pose: identity, or the local origin of a georeferenced cloud (X_W_local).
  Eigen::Isometry3d X_WE_ = Eigen::Isometry3d::Identity();
  Aabb mapped_volume_W_;  // empty: no wall
  // Per model link: its cloud (null without one) and the cloud's bounding sphere in the link
  // frame, for the mapped-volume test's early out.
  struct LinkSphere {
    const LinkCloud* cloud = nullptr;
    Eigen::Vector3d c_L = Eigen::Vector3d::Zero();
    double r = 0;
  };
  std::vector<LinkSphere> spheres_;
  void ApplyMappedBoundary(std::size_t pair) noexcept;
  std::vector<WatchedPair> pairs_;
  std::vector<PairId> backend_pair_;
  std::vector<PairResult> results_;
  KinematicsData kinematics_;
};

/// Smallest distance over the results within their margins (+inf when none is).
double MinDistanceWithinMargin(const std::vector<PairResult>& results) noexcept;

/// Smallest clearance_lower_bound_m over the results (+inf for none; NaN if any is NaN).
double MinClearanceLowerBound(const std::vector<PairResult>& results) noexcept;

/// True when links a and b touch through a joint, directly or across links without geometry
/// (e.g. extension → tcp → swing_link): such pairs are in contact by construction.
bool AreAdjacent(const RobotModel& model, int a, int b);

}  // namespace craneguard
