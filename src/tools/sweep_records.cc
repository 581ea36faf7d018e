#include "sweep_records.h"

#include <algorithm>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "craneguard/common/error.h"
#include "time_stats.h"

namespace craneguard::tools {

ShardSpec ShardSpec::Parse(const std::string& text) {
  ShardSpec s;
  std::istringstream in(text);
  char slash = 0;
  if (!(in >> s.index >> slash >> s.count) || slash != '/' || !in.eof() || s.count < 1 || s.count > 100000 || s.index < 1 ||
      s.index > s.count)
    throw ArgumentError("--shard: expected i/K with 1 ≤ i ≤ K ≤ 100000, got '" + text + "'");
  return s;
}

nlohmann::json ToJson(const SweepRecord& r) {
  return {{"run", r.run},
          {"variant", r.variant},
          {"backend", r.backend},
          {"obstacle_dx", r.obstacle_dx},
          {"obstacle_dy", r.obstacle_dy},
          {"obstacle_scale", r.obstacle_scale},
          {"reached", r.reached},
          {"collided", r.collided},
          {"stalled", r.stalled},
          {"judge_min_clearance_m", r.judge_min_clearance_m},
          {"query_median_us", r.query_median_us},
          {"query_p99_us", r.query_p99_us},
          {"failure", r.failure},
          {"path_ratio", r.path_ratio},
          {"joint_speed_reversals", r.joint_speed_reversals},
          {"approach_retreat_cycles", r.approach_retreat_cycles},
          {"peak_swing_rad", r.peak_swing_rad}};
}

SweepRecord RecordFromJson(const nlohmann::json& j, const std::string& where) {
  try {
    SweepRecord r;
    r.run = j.at("run").get<int>();
    r.variant = j.at("variant").get<std::string>();
    r.backend = j.at("backend").get<std::string>();
    r.obstacle_dx = j.at("obstacle_dx").get<double>();
    r.obstacle_dy = j.at("obstacle_dy").get<double>();
    r.obstacle_scale = j.at("obstacle_scale").get<double>();
    r.reached = j.at("reached").get<bool>();
    r.collided = j.at("collided").get<bool>();
    r.stalled = j.at("stalled").get<bool>();
    r.judge_min_clearance_m = j.at("judge_min_clearance_m").get<double>();
    r.query_median_us = j.at("query_median_us").get<double>();
    r.query_p99_us = j.at("query_p99_us").get<double>();
    r.failure = j.at("failure").get<std::string>();
    r.path_ratio = j.value("path_ratio", 0.0);
    r.joint_speed_reversals = j.value("joint_speed_reversals", 0);
    r.approach_retreat_cycles = j.value("approach_retreat_cycles", 0);
    r.peak_swing_rad = j.value("peak_swing_rad", 0.0);
    return r;
  } catch (const nlohmann::json::exception& e) {
    throw LoadError(where, std::string("not a sweep record: ") + e.what());
  }
}

nlohmann::json SweepDocument(const SweepMeta& meta, const ShardSpec& shard, const std::vector<SweepRecord>& records) {
  nlohmann::json j;
  j["craneguard_sweep"] = 1;  // format version
  j["scenario"] = meta.scenario;
  j["runs"] = meta.runs;
  j["seed"] = meta.seed;
  j["backends"] = meta.backends;
  j["variants"] = meta.variants;
  j["redrawn_infeasible_goals"] = meta.redrawn_infeasible_goals;
  j["shard"] = {{"index", shard.index}, {"count", shard.count}};
  j["records"] = nlohmann::json::array();
  for (const auto& r : records) j["records"].push_back(ToJson(r));
  return j;
}

nlohmann::json SweepTable(const SweepMeta& meta, const std::vector<SweepRecord>& records) {
  nlohmann::json j;
  j["scenario"] = meta.scenario;
  j["runs"] = meta.runs;
  j["seed"] = meta.seed;
  j["backends"] = meta.backends;
  j["redrawn_infeasible_goals"] = meta.redrawn_infeasible_goals;
  j["variants"] = nlohmann::json::array();
  for (const std::string& name : meta.variants) {
    int runs = 0, success = 0, collisions = 0, stalled = 0, slow = 0, snaking_runs = 0, max_cycles = 0;
    double max_swing = 0;
    std::vector<double> clearance, query_median, query_p99, path_ratio;
    for (const auto& r : records) {
      if (r.variant != name) continue;
      ++runs;
      success += r.reached && !r.collided;
      collisions += r.collided;
      if (!r.reached) (r.stalled ? stalled : slow)++;
      clearance.push_back(r.judge_min_clearance_m);
      query_median.push_back(r.query_median_us);
      query_p99.push_back(r.query_p99_us);
      path_ratio.push_back(r.path_ratio);
      snaking_runs += r.approach_retreat_cycles > 0;
      max_cycles = std::max(max_cycles, r.approach_retreat_cycles);
      max_swing = std::max(max_swing, r.peak_swing_rad);
    }
    if (runs == 0) continue;
    std::sort(clearance.begin(), clearance.end());
    const TimeStats c = Summarize(clearance), qm = Summarize(query_median), qp = Summarize(query_p99);
    j["variants"].push_back({{"name", name},
                             {"runs", runs},
                             {"success", success},
                             {"collisions", collisions},
                             {"missed_goal_stalled", stalled},
                             {"missed_goal_slow", slow},
                             {"clearance_m", {{"min", clearance.front()}, {"p10", clearance[clearance.size() / 10]}, {"median", c.median}}},
                             {"query_us", {{"median_of_medians", qm.median}, {"max_p99", qp.max}}},
                             {"smoothness", {{"median_path_ratio", Summarize(path_ratio).median},
                                             {"runs_with_approach_retreat_cycles", snaking_runs},
                                             {"max_approach_retreat_cycles", max_cycles},
                                             {"max_peak_swing_rad", max_swing}}}});
  }
  return j;
}

void PrintSweepTable(const nlohmann::json& j) {
  std::cout << j["runs"].get<int>() << " variations of " << j["scenario"].get<std::string>()
            << " (obstacle ±20 % and ±0.3 m, goals ±0.3 m, scanner ±0.5 m; backends " << j["backends"].get<std::string>()
            << ")\n\n"
            << std::left << std::setw(24) << "variant" << std::right << std::setw(8) << "success" << std::setw(11) << "collisions"
            << std::setw(9) << "stalled" << std::setw(7) << "slow" << std::setw(12) << "min clear" << std::setw(12) << "p10 clear"
            << std::setw(12) << "med clear" << std::setw(13) << "query med us" << std::setw(13) << "query p99 max" << std::setw(11)
            << "path ratio" << std::setw(9) << "snaking" << "\n";
  for (const auto& v : j["variants"]) {
    std::cout << std::left << std::setw(24) << v["name"].get<std::string>() << std::right << std::setw(8) << v["success"].get<int>()
              << std::setw(11) << v["collisions"].get<int>() << std::setw(9) << v["missed_goal_stalled"].get<int>() << std::setw(7)
              << v["missed_goal_slow"].get<int>() << std::fixed << std::setprecision(3) << std::setw(12)
              << v["clearance_m"]["min"].get<double>() << std::setw(12) << v["clearance_m"]["p10"].get<double>() << std::setw(12)
              << v["clearance_m"]["median"].get<double>() << std::setprecision(1) << std::setw(13)
              << v["query_us"]["median_of_medians"].get<double>() << std::setw(13) << v["query_us"]["max_p99"].get<double>()
              << std::setprecision(2) << std::setw(11) << v["smoothness"]["median_path_ratio"].get<double>() << std::setw(9)
              << v["smoothness"]["runs_with_approach_retreat_cycles"].get<int>() << "\n";
  }
}

std::string SweepCsvHeader() {
  return "run,variant,backend,obstacle_dx,obstacle_dy,obstacle_scale,reached,collided,judge_min_clearance_m,stalled,query_median_us,failure,path_ratio,joint_speed_reversals,approach_retreat_cycles,peak_swing_rad\n";
}

std::string SweepCsvRow(const SweepRecord& r) {
  std::ostringstream row;
  std::string failure = r.failure;
  std::replace(failure.begin(), failure.end(), '"', '\'');
  row << r.run << ",\"" << r.variant << "\"," << r.backend << "," << r.obstacle_dx << "," << r.obstacle_dy << "," << r.obstacle_scale
      << "," << r.reached << "," << r.collided << "," << r.judge_min_clearance_m << "," << r.stalled << "," << r.query_median_us
      << ",\"" << failure << "\"," << r.path_ratio << "," << r.joint_speed_reversals << "," << r.approach_retreat_cycles << ","
      << r.peak_swing_rad << "\n";
  return row.str();
}

}  // namespace craneguard::tools
