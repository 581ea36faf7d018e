#include "sweep_records.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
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
          {"below_d_safe", r.below_d_safe},
          {"time_below_d_safe_s", r.time_below_d_safe_s},
          {"people_breach", r.people_breach},
          {"protective_stops", r.protective_stops},
          {"end_stop_impacts", r.end_stop_impacts},
          {"accel_exceptions", r.accel_exceptions},
          {"accel_over_limit_other", r.accel_over_limit_other},
          {"peak_commanded_tcp_acceleration_outside_stops_m_s2", r.peak_commanded_tcp_acceleration_outside_stops},
          {"min_person_separation_m", std::isfinite(r.min_person_separation_m) ? nlohmann::json(r.min_person_separation_m) : nlohmann::json(nullptr)},
          {"stalled", r.stalled},
          {"judge_min_clearance_m", r.judge_min_clearance_m},
          {"query_median_us", r.query_median_us},
          {"query_p99_us", r.query_p99_us},
          {"failure", r.failure},
          {"path_ratio", r.path_ratio},
          {"joint_speed_reversals", r.joint_speed_reversals},
          {"approach_retreat_cycles", r.approach_retreat_cycles},
          {"peak_swing_rad", r.peak_swing_rad},
          {"goals", r.goals},
          {"goals_attempted", r.goals_attempted},
          {"goals_reached", r.goals_reached},
          {"refused", r.refused},
          {"reason", r.reason},
          {"description", r.description}};
}

namespace {

// A record file's numbers, each checked: nlohmann's get<int> reads 0.7 as 0 and 4294967296 as 0,
// and 1e300 as an int is undefined. A key absent from a file written before it existed reads as
// `fallback` (a required key has none).
struct RecordReader {
  const nlohmann::json& j;
  const std::string& where;
  const char* sep = ".";  // between `where` and a key: ": " after a file's name

  std::string Where(const char* key) const { return where + sep + key; }

  const nlohmann::json* Find(const char* key, bool required) const {
    if (!j.is_object()) throw LoadError(where, "expected a JSON object");
    const auto it = j.find(key);
    if (it == j.end()) {
      if (required) throw LoadError(Where(key), "missing (required)");
      return nullptr;
    }
    return &*it;
  }
  int64_t Whole(const char* key, int64_t fallback, int64_t lo, int64_t hi, bool required = false) const {
    const nlohmann::json* v = Find(key, required);
    if (!v) return fallback;
    // An integer, or a number with no fraction; anything else is an error naming the key.
    const bool whole = v->is_number_integer() || (v->is_number_float() && std::floor(v->get<double>()) == v->get<double>());
    const double d = v->is_number() ? v->get<double>() : 0.0;
    if (!whole || !(d >= static_cast<double>(lo) && d <= static_cast<double>(hi)) ||
        (v->is_number_unsigned() && v->get<uint64_t>() > static_cast<uint64_t>(hi)) ||
        (v->is_number_integer() && !v->is_number_unsigned() && (v->get<int64_t>() < lo || v->get<int64_t>() > hi)))
      throw LoadError(Where(key), "expected a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + v->dump());
    return v->is_number_integer() ? v->get<int64_t>() : static_cast<int64_t>(d);
  }
  int Count(const char* key, bool required = false) const { return static_cast<int>(Whole(key, 0, 0, 1'000'000'000, required)); }
  double Number(const char* key, double fallback, double lo, double hi, bool required = false) const {
    const nlohmann::json* v = Find(key, required);
    if (!v) return fallback;
    if (!v->is_number() || !(v->get<double>() >= lo && v->get<double>() <= hi)) {
      std::ostringstream range;
      range << "expected a number in [" << lo << ", " << hi << "], got " << v->dump();
      throw LoadError(Where(key), range.str());
    }
    return v->get<double>();
  }
  bool Flag(const char* key, bool fallback, bool required = false) const {
    const nlohmann::json* v = Find(key, required);
    if (!v) return fallback;
    if (!v->is_boolean()) throw LoadError(Where(key), "expected true or false, got " + v->dump());
    return v->get<bool>();
  }
  std::string Text(const char* key, bool required = false) const {
    const nlohmann::json* v = Find(key, required);
    if (!v) return "";
    if (!v->is_string()) throw LoadError(Where(key), "expected a string, got " + v->dump());
    return v->get<std::string>();
  }
};

// Lengths (an obstacle's offset, a clearance, a penetration) and times in a record: a crane's
// scale, far inside these bounds; beyond them a value is no measurement.
constexpr double kMaxRecordLength_m = 1e6;
constexpr double kMaxRecordTime_s = 1e9;

}  // namespace

SweepRecord RecordFromJson(const nlohmann::json& j, const std::string& where) {
  const RecordReader in{j, where};
  SweepRecord r;
  r.run = static_cast<int>(in.Whole("run", 0, 0, 999'999, true));
  r.variant = in.Text("variant", true);
  r.backend = in.Text("backend", true);
  r.obstacle_dx = in.Number("obstacle_dx", 0, -kMaxRecordLength_m, kMaxRecordLength_m, true);
  r.obstacle_dy = in.Number("obstacle_dy", 0, -kMaxRecordLength_m, kMaxRecordLength_m, true);
  r.obstacle_scale = in.Number("obstacle_scale", 1, 0, kMaxRecordLength_m, true);
  r.reached = in.Flag("reached", false, true);
  r.collided = in.Flag("collided", false, true);
  r.below_d_safe = in.Flag("below_d_safe", false);
  r.time_below_d_safe_s = in.Number("time_below_d_safe_s", 0.0, 0, kMaxRecordTime_s);
  r.people_breach = in.Flag("people_breach", false);
  r.protective_stops = in.Count("protective_stops");
  r.end_stop_impacts = in.Count("end_stop_impacts");
  r.accel_exceptions = in.Count("accel_exceptions");
  r.accel_over_limit_other = in.Count("accel_over_limit_other");
  r.peak_commanded_tcp_acceleration_outside_stops = in.Number("peak_commanded_tcp_acceleration_outside_stops_m_s2", 0.0, 0, 1e6);
  // null: no person was there (+inf, which JSON cannot hold).
  if (j.contains("min_person_separation_m") && !j["min_person_separation_m"].is_null())
    r.min_person_separation_m = in.Number("min_person_separation_m", 0, -kMaxRecordLength_m, kMaxRecordLength_m);
  r.stalled = in.Flag("stalled", false, true);
  r.judge_min_clearance_m = in.Number("judge_min_clearance_m", 0, -kMaxRecordLength_m, kMaxRecordLength_m, true);
  r.query_median_us = in.Number("query_median_us", 0, 0, kMaxRecordTime_s * 1e6, true);
  r.query_p99_us = in.Number("query_p99_us", 0, 0, kMaxRecordTime_s * 1e6, true);
  r.failure = in.Text("failure", true);
  r.path_ratio = in.Number("path_ratio", 0.0, 0, kMaxRecordLength_m);
  r.joint_speed_reversals = in.Count("joint_speed_reversals");
  r.approach_retreat_cycles = in.Count("approach_retreat_cycles");
  r.peak_swing_rad = in.Number("peak_swing_rad", 0.0, 0, kMaxRecordLength_m);
  r.goals = in.Count("goals");
  r.goals_attempted = in.Count("goals_attempted");
  r.goals_reached = in.Count("goals_reached");
  if (r.goals_reached > r.goals_attempted || r.goals_attempted > r.goals)
    throw LoadError(where, "goals_reached (" + std::to_string(r.goals_reached) + ") ≤ goals_attempted (" + std::to_string(r.goals_attempted) +
                               ") ≤ goals (" + std::to_string(r.goals) + ") does not hold");
  r.refused = in.Flag("refused", false);
  r.reason = in.Text("reason");
  r.description = in.Text("description");
  return r;
}

SweepMeta SweepMetaFromJson(const nlohmann::json& doc, const std::string& where) {
  const RecordReader in{doc, where, ": "};
  SweepMeta meta;
  meta.kind = in.Find("kind", false) ? in.Text("kind") : std::string("sweep");
  if (meta.kind != "sweep" && meta.kind != "campaign") throw LoadError(in.Where("kind"), "expected \"sweep\" or \"campaign\", got \"" + meta.kind + "\"");
  meta.scenario = in.Text("scenario", true);
  meta.runs = static_cast<int>(in.Whole("runs", 0, 1, 1'000'000, true));
  // Any 64-bit seed (--seed takes one).
  const nlohmann::json& seed = *in.Find("seed", true);
  if (!seed.is_number_unsigned()) throw LoadError(in.Where("seed"), "expected a whole number ≥ 0, got " + seed.dump());
  meta.seed = seed.get<uint64_t>();
  meta.backends = in.Text("backends", true);
  meta.redrawn_infeasible_goals = in.Count("redrawn_infeasible_goals", true);
  const nlohmann::json& variants = *in.Find("variants", true);
  if (!variants.is_array() || variants.empty()) throw LoadError(in.Where("variants"), "expected a non-empty list of names");
  for (const nlohmann::json& v : variants) {
    if (!v.is_string() || v.get<std::string>().empty()) throw LoadError(in.Where("variants"), "expected names, got " + v.dump());
    if (std::find(meta.variants.begin(), meta.variants.end(), v.get<std::string>()) != meta.variants.end())
      throw LoadError(in.Where("variants"), "'" + v.get<std::string>() + "' is named twice");
    meta.variants.push_back(v.get<std::string>());
  }
  return meta;
}

nlohmann::json SweepDocument(const SweepMeta& meta, const ShardSpec& shard, const std::vector<SweepRecord>& records) {
  nlohmann::json j;
  j["craneguard_sweep"] = 1;  // format version
  j["kind"] = meta.kind;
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
  j["kind"] = meta.kind;
  j["scenario"] = meta.scenario;
  j["runs"] = meta.runs;
  j["seed"] = meta.seed;
  j["backends"] = meta.backends;
  j["redrawn_infeasible_goals"] = meta.redrawn_infeasible_goals;
  j["variants"] = nlohmann::json::array();
  for (const std::string& name : meta.variants) {
    int runs = 0, success = 0, collisions = 0, below = 0, people_breaches = 0, protective_stops = 0, end_stop_runs = 0, stalled = 0, slow = 0,
        snaking_runs = 0, max_cycles = 0;
    int goals = 0, reachable = 0, goals_reached = 0, refused = 0;
    std::map<std::string, int> reasons;
    double max_swing = 0;
    std::vector<double> clearance, query_median, query_p99, path_ratio;
    for (const auto& r : records) {
      if (r.variant != name) continue;
      ++runs;
      success += r.reached && !r.collided && !r.below_d_safe && !r.people_breach && r.end_stop_impacts == 0;
      end_stop_runs += r.end_stop_impacts > 0;
      collisions += r.collided;
      below += r.below_d_safe;
      people_breaches += r.people_breach;
      protective_stops += r.protective_stops;
      if (!r.reached) (r.stalled ? stalled : slow)++;
      goals += r.goals;
      goals_reached += r.goals_reached;
      reachable += r.goals_attempted - (r.refused ? 1 : 0);
      refused += r.refused;
      if (!r.reached && !r.reason.empty()) ++reasons[r.reason];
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
                             {"runs_below_d_safe", below},
                             {"runs_moving_near_people", people_breaches},
                             {"protective_stops", protective_stops},
                             {"runs_with_end_stop_impact", end_stop_runs},
                             {"goals", goals},
                             {"goals_refused_unreachable", refused},
                             {"goals_reachable_attempted", reachable},
                             {"goals_reached", goals_reached},
                             {"stopped_by_reason", reasons},
                             {"missed_goal_stalled", stalled},
                             {"missed_goal_slow", slow},
                             {"clearance_m", {{"min", clearance.front()}, {"p10", clearance[clearance.size() / 10]}, {"median", c.median}}},
                             {"query_us", {{"median_of_medians", qm.median}, {"max_p99", qp.max}}},
                             {"smoothness", {{"median_path_ratio", Summarize(path_ratio).median},
                                             {"runs_with_approach_retreat_cycles", snaking_runs},
                                             {"max_approach_retreat_cycles", max_cycles},
                                             {"max_peak_swing_rad", max_swing}}}});
  }
  // Every run that missed a goal or touched anything, with what was drawn: the campaign's
  // failures are studied from this list (simulate/campaign --only K writes their logs).
  j["failures"] = nlohmann::json::array();
  for (const auto& r : records) {
    if (r.reached && !r.collided && !r.below_d_safe && !r.people_breach && r.end_stop_impacts == 0) continue;
    j["failures"].push_back({{"run", r.run},
                             {"variant", r.variant},
                             {"collided", r.collided},
                             {"below_d_safe", r.below_d_safe},
                             {"time_below_d_safe_s", r.time_below_d_safe_s},
                             {"people_breach", r.people_breach},
                             {"end_stop_impacts", r.end_stop_impacts},
                             {"reason", r.reason},
                             {"failure", r.failure},
                             {"judge_min_clearance_m", r.judge_min_clearance_m},
                             {"description", r.description}});
  }
  return j;
}

void PrintCampaignTable(const nlohmann::json& j) {
  std::cout << "Campaign: " << j["runs"].get<int>() << " members of each family (seed " << j["seed"].get<uint64_t>() << ", backend "
            << j["backends"].get<std::string>() << ")\n\n"
            << "| family | runs | goals reached / reachable | refused (unreachable) | stopped, by reason | collisions | runs below d_safe | "
               "end-stop impacts | min clearance m | median path ratio | runs with approach-retreat | max swing rad |\n"
            << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& v : j["variants"]) {
    std::ostringstream reasons;
    for (const auto& [name, count] : v["stopped_by_reason"].items()) reasons << (reasons.tellp() > 0 ? ", " : "") << name << " " << count.get<int>();
    const int reachable = v["goals_reachable_attempted"].get<int>(), reached = v["goals_reached"].get<int>();
    std::cout << std::fixed << "| " << v["name"].get<std::string>() << " | " << v["runs"].get<int>() << " | " << reached << " / " << reachable
              << " (" << std::setprecision(1) << (reachable > 0 ? 100.0 * reached / reachable : 100.0) << " %) | "
              << v["goals_refused_unreachable"].get<int>() << " | " << (reasons.tellp() > 0 ? reasons.str() : "–") << " | "
              << v["collisions"].get<int>() << " | " << v.value("runs_below_d_safe", 0) << " | " << v.value("runs_with_end_stop_impact", 0)
              << " | " << std::setprecision(3)
              << v["clearance_m"]["min"].get<double>() << " | " << std::setprecision(2) << v["smoothness"]["median_path_ratio"].get<double>() << " | "
              << v["smoothness"]["runs_with_approach_retreat_cycles"].get<int>() << " | " << std::setprecision(3)
              << v["smoothness"]["max_peak_swing_rad"].get<double>() << " |\n";
  }
  if (!j["failures"].empty()) {
    std::cout << "\nMissed, touched, below d_safe or into an end stop:\n";
    for (const auto& f : j["failures"])
      std::cout << "  " << f["variant"].get<std::string>() << " #" << f["run"].get<int>() << (f["collided"].get<bool>() ? " COLLIDED" : "")
                << (f.value("below_d_safe", false) ? " BELOW d_safe" : "")
                << (f.value("end_stop_impacts", 0) > 0 ? " END-STOP IMPACT" : "")
                << " clearance " << std::setprecision(3) << f["judge_min_clearance_m"].get<double>() << " m: " << f["failure"].get<std::string>()
                << "\n    " << f["description"].get<std::string>() << "\n";
  }
}

void PrintSweepTable(const nlohmann::json& j) {
  if (j.value("kind", std::string("sweep")) == "campaign") {
    PrintCampaignTable(j);
    return;
  }
  std::cout << j["runs"].get<int>() << " variations of " << j["scenario"].get<std::string>()
            << " (obstacle ±20 % and ±0.3 m, goals ±0.3 m, scanner ±0.5 m; backends " << j["backends"].get<std::string>()
            << ")\n\n"
            << std::left << std::setw(24) << "variant" << std::right << std::setw(8) << "success" << std::setw(11) << "collisions"
            << std::setw(10) << "<d_safe" << std::setw(9) << "stalled" << std::setw(7) << "slow" << std::setw(12) << "min clear" << std::setw(12) << "p10 clear"
            << std::setw(12) << "med clear" << std::setw(13) << "query med us" << std::setw(13) << "query p99 max" << std::setw(11)
            << "path ratio" << std::setw(9) << "snaking" << "\n";
  for (const auto& v : j["variants"]) {
    std::cout << std::left << std::setw(24) << v["name"].get<std::string>() << std::right << std::setw(8) << v["success"].get<int>()
              << std::setw(11) << v["collisions"].get<int>() << std::setw(10) << v.value("runs_below_d_safe", 0) << std::setw(9)
              << v["missed_goal_stalled"].get<int>() << std::setw(7)
              << v["missed_goal_slow"].get<int>() << std::fixed << std::setprecision(3) << std::setw(12)
              << v["clearance_m"]["min"].get<double>() << std::setw(12) << v["clearance_m"]["p10"].get<double>() << std::setw(12)
              << v["clearance_m"]["median"].get<double>() << std::setprecision(1) << std::setw(13)
              << v["query_us"]["median_of_medians"].get<double>() << std::setw(13) << v["query_us"]["max_p99"].get<double>()
              << std::setprecision(2) << std::setw(11) << v["smoothness"]["median_path_ratio"].get<double>() << std::setw(9)
              << v["smoothness"]["runs_with_approach_retreat_cycles"].get<int>() << "\n";
  }
}

void FinishSweep(const SweepMeta& meta, const ShardSpec& shard, const std::vector<SweepRecord>& records, const std::string& csv,
                 const std::string& records_path, bool json) {
  CheckOutputsWritable({csv, records_path});  // neither is written unless both can be
  if (!csv.empty())
    WriteFileAtomically(csv, [&](std::ostream& out) {
      out << SweepCsvHeader();
      for (const auto& r : records) out << SweepCsvRow(r);
    });
  if (!records_path.empty())
    WriteFileAtomically(records_path, [&](std::ostream& out) { out << SweepDocument(meta, shard, records).dump(1) << "\n"; });
  const nlohmann::json table = SweepTable(meta, records);
  if (json)
    std::cout << table.dump(2) << "\n";
  else
    PrintSweepTable(table);
}

std::string SweepCsvHeader() {
  return "run,variant,backend,obstacle_dx,obstacle_dy,obstacle_scale,reached,collided,judge_min_clearance_m,stalled,query_median_us,failure,path_ratio,joint_speed_reversals,approach_retreat_cycles,peak_swing_rad,below_d_safe,time_below_d_safe_s\n";
}

std::string SweepCsvRow(const SweepRecord& r) {
  std::ostringstream row;
  std::string failure = r.failure;
  std::replace(failure.begin(), failure.end(), '"', '\'');
  row << r.run << ",\"" << r.variant << "\"," << r.backend << "," << r.obstacle_dx << "," << r.obstacle_dy << "," << r.obstacle_scale
      << "," << r.reached << "," << r.collided << "," << r.judge_min_clearance_m << "," << r.stalled << "," << r.query_median_us
      << ",\"" << failure << "\"," << r.path_ratio << "," << r.joint_speed_reversals << "," << r.approach_retreat_cycles << ","
      << r.peak_swing_rad << "," << r.below_d_safe << "," << r.time_below_d_safe_s << "\n";
  return row.str();
}

}  // namespace craneguard::tools
