#pragma once
// What `simulate -o DIR` writes besides the logs so that a viewer can replay the run from the
// folder alone: the folder is the contract (docs in viewer/README.md).

#include <string>

#include "craneguard/sim/scenario.h"

namespace craneguard::tools {

/// Writes into `dir` (which must exist):
///   run.json            links (name, mesh file), pairs (links, margin), goals, start, period
///   links/NAME.stl      each link's collision mesh in its link frame L (binary STL, m)
///   link_poses.csv      per cycle: t and X_WL of every link (x y z, quaternion w x y z)
///   closest_points.csv  per cycle and pair within its margin: distance, p_WCa, p_WCb
///   environment.bt      the OctoMap the run used, when it had one
/// @throws LoadError naming the file that cannot be written.
void WriteViewerRunFiles(const Scenario& scenario, const RunResult& run, const std::string& dir);

}  // namespace craneguard::tools
