#pragma once
// craneguard simulate --sweep N: seeded variations of a scenario and their statistics.

#include <string>

#include "craneguard/sim/scenario.h"

namespace craneguard::tools {

/// Runs `count` variations (obstacle size and position, goals, scanner position, backend), with
/// the safety layer on and off, prints a table (or JSON) and optionally writes a CSV.
/// With only ≥ 0, runs just variation `only` (the same draw as in the full sweep) and writes its
/// logs and plots to `output`.
void RunSweep(const Scenario& scenario, int count, uint64_t seed, const std::string& backends, const std::string& csv,
              bool json, int only = -1, const std::string& output = "");

}  // namespace craneguard::tools
