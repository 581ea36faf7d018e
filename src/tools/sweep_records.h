#pragma once
// The records of a sweep and the table made from them. A sweep (or one shard of it) writes its
// records as JSON; `craneguard merge-sweep` combines shards into the table one unsharded run
// prints, because both build it from the records with the same function.

#include <cstdint>
#include <limits>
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
  /// The judge saw a true clearance below the filter's d_safe: a failure, beside a collision.
  /// Records written before these existed read as false / 0.
  bool below_d_safe = false;
  double time_below_d_safe_s = 0;
  /// Speed and separation: a moving link within the intrusion allowance of a person (a failure,
  /// beside a collision), the protective stops the run made, and the closest approach to a person
  /// (m; +inf without people). Records written before these existed read as false / 0 / +inf.
  bool people_breach = false;
  int protective_stops = 0;
  double min_person_separation_m = std::numeric_limits<double>::infinity();
  /// Arrivals at a joint's end stop faster than its cushioning is for (a failure); records
  /// written before it existed read 0.
  int end_stop_impacts = 0;
  /// Cycles whose commanded TCP acceleration went over p_ddot_max: on a protective stop (the
  /// filter's hard brake or safety stop, a stop ramp, the people separation's stop: the documented
  /// exceptions) and on none (`other`), and the peak outside the stops (m/s²). Records written
  /// before these existed read 0.
  int accel_exceptions = 0, accel_over_limit_other = 0;
  double peak_commanded_tcp_acceleration_outside_stops = 0;
  double query_median_us = 0, query_p99_us = 0;  ///< timing: the only fields that differ between reruns
  std::string failure;
  // Smoothness (GoalSmoothness over the run; the judge's peaks). Records written before these
  // existed read as 0.
  double path_ratio = 0;
  int joint_speed_reversals = 0;
  int approach_retreat_cycles = 0;
  double peak_swing_rad = 0;
  // Goals (campaigns count reachable goals): the scenario's goals, those attempted, reached, and
  // whether the first missed one was refused as unreachable; why it was missed (ShortName).
  // Records written before these existed read as 0 / "".
  int goals = 0, goals_attempted = 0, goals_reached = 0;
  bool refused = false;
  std::string reason;
  std::string description;  ///< what was drawn (campaign members), for the failure list
};

/// What identifies a sweep: shards merge only when all of it agrees.
struct SweepMeta {
  std::string kind = "sweep";  ///< "sweep" (one scenario varied) or "campaign" (scene families)
  std::string scenario;
  int runs = 0;
  uint64_t seed = 1;
  std::string backends;
  std::vector<std::string> variants;  ///< in table order
  int redrawn_infeasible_goals = 0;   ///< over the whole sweep (every shard draws every variation)
};

nlohmann::json ToJson(const SweepRecord& r);
/// One record of a records file, `where` naming it (the file and the record's index). Every count
/// is a whole number and every measure a finite number within its range, or a LoadError names the
/// key: a record file is input like any other.
SweepRecord RecordFromJson(const nlohmann::json& j, const std::string& where);
/// What a records file says of its sweep (kind, scenario, runs, seed, backends, variants and the
/// redrawn goals), checked as RecordFromJson checks a record: runs 1..1 000 000, variants distinct
/// non-empty names.
SweepMeta SweepMetaFromJson(const nlohmann::json& doc, const std::string& where);

/// The mergeable document of a sweep or a shard: meta, shard and records.
nlohmann::json SweepDocument(const SweepMeta& meta, const ShardSpec& shard, const std::vector<SweepRecord>& records);

/// The statistics table (per variant) of a complete set of records.
nlohmann::json SweepTable(const SweepMeta& meta, const std::vector<SweepRecord>& records);
/// Prints the table as text.
void PrintSweepTable(const nlohmann::json& table);

/// What a sweep, a campaign or a merge ends with: the CSV (if `csv` is not empty), the records
/// document (if `records_path` is not empty), and the table printed as text or JSON.
void FinishSweep(const SweepMeta& meta, const ShardSpec& shard, const std::vector<SweepRecord>& records, const std::string& csv,
                 const std::string& records_path, bool json);

/// The CSV header and one row, as `--csv` writes them.
std::string SweepCsvHeader();
std::string SweepCsvRow(const SweepRecord& r);

}  // namespace craneguard::tools
