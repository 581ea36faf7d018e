#pragma once
// The records of a sweep and the table made from them. A sweep (or one shard of it) writes its
// records as JSON; `craneguard merge-sweep` combines shards into the table one unsharded run
// prints, because both build it from the records with the same function.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace craneguard::tools {

/// Which slice of a sweep a process runs: runs i with i mod count == index − 1 (round robin, so
/// slow and fast variations spread over the shards). index is 1-based, as Slurm's array ids.
struct ShardSpec {
  int index = 1;
  int count = 1;

  bool Contains(int run) const { return run % count == index - 1; }
  /// Parses "i/K" with 1 ≤ i ≤ K ≤ 100000. @throws ArgumentError naming --shard.
  static ShardSpec Parse(const std::string& text);
};

/// One run of one controller variant in one variation.
struct SweepRecord {
  int run = 0;
  std::string variant;
  std::string backend;
  double obstacle_dx = 0, obstacle_dy = 0, obstacle_scale = 1;
  bool reached = false, collided = false, stalled = false;
  double judge_min_clearance_m = 0;
  double query_median_us = 0, query_p99_us = 0;  ///< timing: the only fields that differ between reruns
  std::string failure;
  // Smoothness (GoalSmoothness over the run; the judge's peaks). Records written before these
  // existed read as 0.
  double path_ratio = 0;
  int joint_speed_reversals = 0;
  int approach_retreat_cycles = 0;
  double peak_swing_rad = 0;
};

/// What identifies a sweep: shards merge only when all of it agrees.
struct SweepMeta {
  std::string scenario;
  int runs = 0;
  uint64_t seed = 1;
  std::string backends;
  std::vector<std::string> variants;  ///< in table order
  int redrawn_infeasible_goals = 0;   ///< over the whole sweep (every shard draws every variation)
};

nlohmann::json ToJson(const SweepRecord& r);
SweepRecord RecordFromJson(const nlohmann::json& j, const std::string& where);

/// The mergeable document of a sweep or a shard: meta, shard and records.
nlohmann::json SweepDocument(const SweepMeta& meta, const ShardSpec& shard, const std::vector<SweepRecord>& records);

/// The statistics table (per variant) of a complete set of records.
nlohmann::json SweepTable(const SweepMeta& meta, const std::vector<SweepRecord>& records);
/// Prints the table as text.
void PrintSweepTable(const nlohmann::json& table);

/// The CSV header and one row, as `--csv` writes them.
std::string SweepCsvHeader();
std::string SweepCsvRow(const SweepRecord& r);

}  // namespace craneguard::tools
