#pragma once
// craneguard simulate --sweep N: seeded variations of a scenario and their statistics.

#include <string>

#include "craneguard/sim/scenario.h"
#include "sweep_records.h"

namespace craneguard::tools {

struct SweepOptions {
  int count = 0;                  ///< variations, ≥ 1
  uint64_t seed = 1;
  std::string backends;           ///< comma-separated, alternated over the variations
  std::string csv;                ///< one row per run, if not empty
  std::string records;            ///< the mergeable JSON document (craneguard merge-sweep), if not empty
  bool json = false;              ///< print the table as JSON
  int only = -1;                  ///< ≥ 0: run only this variation, logs and plots to `output`
  std::string output;
  ShardSpec shard;                ///< run only this slice of the variations
};

/// The record of one run: its outcome, goals, smoothness and query times.
SweepRecord RecordRun(int index, const std::string& variant, const std::string& backend, const Scenario& scenario, const RunResult& run);

/// Runs the variations (obstacle size and position, goals, scanner position, backend) of this
/// shard, with the safety layer on and off, prints the table (or JSON) and writes the CSV and
/// the records. Every shard draws every variation, so variation i is the same in any shard.
void RunSweep(const Scenario& scenario, const SweepOptions& options);

}  // namespace craneguard::tools
