// craneguard merge-sweep SHARD.json...: the table of a sweep that ran as K shards (on several
// cores or machines), equal to the table of the same sweep run in one process.

#include <algorithm>
#include <fstream>
#include <iostream>
#include <set>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "common/input_file.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "sweep_records.h"

namespace craneguard::tools {
namespace {

struct MergeArgs {
  std::vector<std::string> shards;
  std::string csv;
  std::string records;
  bool json = false;
  bool partial = false;
};

nlohmann::json ReadDocument(const std::string& path) {
  // The input gate: a regular file of a sane size, recorded so --records or --csv cannot replace it.
  const std::string text = internal::ReadInputFile(path, std::uintmax_t{1} << 30, "a sweep records file (.json)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw LoadError(path, std::string("not JSON: ") + e.what());
  }
  if (!j.is_object() || j.value("craneguard_sweep", 0) != 1)
    throw LoadError(path, "not a craneguard sweep record file (simulate --sweep N --records FILE writes one)");
  return j;
}

void Merge(const MergeArgs& args) {
  SweepMeta meta;
  nlohmann::json first;
  std::vector<SweepRecord> records;
  std::set<std::pair<int, std::string>> seen;
  for (const std::string& path : args.shards) {
    const nlohmann::json doc = ReadDocument(path);
    const SweepMeta doc_meta = SweepMetaFromJson(doc, path);
    const nlohmann::json* shard = doc.contains("shard") && doc["shard"].is_object() && doc["shard"].contains("count") ? &doc["shard"]["count"] : nullptr;
    if (!shard || !shard->is_number_unsigned() || shard->get<uint64_t>() < 1 || shard->get<uint64_t>() > 100000)
      throw LoadError(path + ": shard.count", "expected a whole number in [1, 100000]");
    // Shards of one sweep agree on everything that decides the variations.
    const nlohmann::json key = {doc_meta.kind, doc_meta.scenario, doc_meta.runs, doc_meta.seed, doc_meta.backends, doc_meta.variants,
                                *shard, doc_meta.redrawn_infeasible_goals};
    if (first.is_null()) {
      first = key;
      meta = doc_meta;
    } else if (key != first) {
      throw LoadError(path, "belongs to another sweep than " + args.shards.front() +
                                " (scenario, runs, seed, backends, variants or shard count differ)");
    }
    if (!doc.contains("records") || !doc["records"].is_array())
      throw LoadError(path + ": records", "expected the list of the shard's runs");
    const nlohmann::json& list = doc["records"];
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string where = path + ": records[" + std::to_string(i) + "]";
      SweepRecord rec = RecordFromJson(list[i], where);
      if (rec.run >= meta.runs) throw LoadError(where, "run " + std::to_string(rec.run) + " outside the sweep (runs: " + std::to_string(meta.runs) + ")");
      // A record of a variant the sweep does not have would count towards the runs present but
      // appear in no row of the table.
      if (std::find(meta.variants.begin(), meta.variants.end(), rec.variant) == meta.variants.end())
        throw LoadError(where, "variant '" + rec.variant + "' is not one of the sweep's variants");
      if (!seen.insert({rec.run, rec.variant}).second)
        throw LoadError(where, "run " + std::to_string(rec.run) + " (" + rec.variant + ") appears twice: a shard merged twice?");
      records.push_back(std::move(rec));
    }
  }
  const std::size_t expected = static_cast<std::size_t>(meta.runs) * meta.variants.size();
  if (records.size() != expected) {
    const std::string present = std::to_string(records.size()) + " of " + std::to_string(expected) + " runs present";
    if (!args.partial) throw ArgumentError("merge-sweep: " + present + ": a shard is missing (--partial: the table of those present)");
    // A campaign still running on a batch engine: the table of the shards done so far.
    std::cerr << "merge-sweep: partial: " << present << "; the table counts those only\n";
  }
  std::sort(records.begin(), records.end(), [](const SweepRecord& a, const SweepRecord& b) { return a.run < b.run; });
  // Within a run the variants keep their table order.
  std::stable_sort(records.begin(), records.end(), [&](const SweepRecord& a, const SweepRecord& b) {
    if (a.run != b.run) return a.run < b.run;
    auto pos = [&](const std::string& v) { return std::find(meta.variants.begin(), meta.variants.end(), v) - meta.variants.begin(); };
    return pos(a.variant) < pos(b.variant);
  });
  FinishSweep(meta, ShardSpec{}, records, args.csv, args.records, args.json);
}

}  // namespace

void AddMergeSweepCommand(CLI::App* app) {
  auto args = std::make_shared<MergeArgs>();
  CLI::App* cmd = app->add_subcommand("merge-sweep", "Combine the record files of a sharded sweep into its table");
  cmd->add_option("shards", args->shards, "Record files written by simulate --sweep N --shard i/K --records FILE")->required();
  cmd->add_option("--csv", args->csv, "Write one row per run, as simulate --sweep --csv does");
  cmd->add_option("--records", args->records, "Write the merged records (one unsharded document)");
  cmd->add_flag("--json", args->json, "Print the table as JSON");
  cmd->add_flag("--partial", args->partial, "Accept shards that do not cover the sweep (a campaign still running): the table of the runs present");
  cmd->callback([args] { Merge(*args); });
}

}  // namespace craneguard::tools
