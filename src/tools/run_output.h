#pragma once
// What a simulated run leaves behind: summary JSON, CSV logs and plots.

#include <string>

#include <nlohmann/json.hpp>

#include "craneguard/sim/scenario.h"

namespace craneguard::tools {

nlohmann::json Summary(const Scenario& s, const RunResult& run);
/// trajectory.csv, pairs.csv, timing.csv and environment.ply in `dir` (which must exist).
void WriteLogs(const RunResult& run, const std::string& dir);
/// path.png, clearance.png and timing.png from the logs in `dir` (scripts/plot_run.py).
void PlotRun(const std::string& dir);

}  // namespace craneguard::tools
