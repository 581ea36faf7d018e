#pragma once
/// @file
/// The collision world as a controller sees it through a collision server: the same pairs and
/// results as an in-process CollisionWorld, with the kinematics computed locally from the same
/// joint vector, so ApfController runs unchanged against either.

#include <string>
#include <vector>

#include "craneguard/client/server_client.h"
#include "craneguard/world/collision_world.h"

namespace craneguard {

class RemoteWorld {
 public:
  /// Asks the server for its pairs and maps their link names to `model`. With `rules` (the
  /// scenario's collision rules, as the server applies them) each pair carries its margin, which
  /// the safety filter reads; without, the margins are NaN.
  /// @throws LoadError when the server does not answer, or its model differs from `model`.
  RemoteWorld(const RobotModel& model, ServerClient* client, const CollisionRules* rules = nullptr);

  /// Sends q, receives the report, fills results() and kinematics(). Returns the report's safety
  /// flags (kLostServer when it did not come). No allocation, no exception.
  uint32_t Update(const Eigen::Ref<const Eigen::VectorXd>& q, double sample_age = 0) noexcept;

  const std::vector<WatchedPair>& pairs() const { return pairs_; }
  const std::vector<PairResult>& results() const { return results_; }
  const KinematicsData& kinematics() const { return kinematics_; }
  const protocol::DistanceReport& report() const { return report_; }
  const std::string& backend_name() const { return backend_; }
  const std::string& monitor_name() const { return monitor_; }

 private:
  const RobotModel* model_;
  ServerClient* client_;
  std::vector<WatchedPair> pairs_;
  std::vector<PairResult> results_;
  KinematicsData kinematics_;
  protocol::DistanceReport report_;
  std::string backend_, monitor_;
};

/// The names block of a status reply split at its NULs: [primary, monitor, pair0, pair1, ...].
std::vector<std::string> StatusNames(const protocol::StatusReply& status);

}  // namespace craneguard
