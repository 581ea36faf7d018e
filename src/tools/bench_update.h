#pragma once
// `craneguard bench --modes update`: the live map's environment update on one core, from a batch
// of raw returns to a world whose backend answers from the new environment.

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "craneguard/distance/backend_config.h"
#include "craneguard/environment/environment.h"
#include "craneguard/model/robot_model.h"
#include "craneguard/sim/scenario.h"

namespace craneguard::tools {

struct UpdateBenchOptions {
  /// One world per method (a name and its backend configuration), the same batches for each.
  std::vector<std::pair<std::string, BackendConfig>> backends;
  std::size_t batch_points = 30000;   ///< raw returns a batch, [1, 10^7]
  int batches = 40;                   ///< timed batches, after one untimed sweep fills the map
  double budget = 4.0;                ///< s at most per backend
  bool json = false;
};

/// Batches of `batch_points` consecutive returns of the scene's scanner (a new noise seed each
/// sweep), each taken through the live map as the server and the simulator take one: self-filter
/// against the crane posed at q, merge into the observed-space grid, rebuild the environment,
/// hand it to the world (ReplaceEnvironment: the backend's new trees). The world starts on
/// `initial` (the scenario's environment). Prints median, p99 and max
/// of the whole and of each step. @throws LoadError naming the scenario when a sweep has fewer
/// returns than a batch.
nlohmann::json RunEnvironmentUpdates(const Scenario& scenario, const RobotModel& model, const EnvironmentModel& initial,
                                     const Eigen::VectorXd& q, const UpdateBenchOptions& options);

}  // namespace craneguard::tools
