// craneguard campaign FAMILY.yaml... --runs N: N members of each scene family (seeded generators,
// scenarios/families/), each run in closed loop and judged; the table per family. Shards and
// merges as a sweep does (--shard i/K --records F, then craneguard merge-sweep).

#include <filesystem>
#include <iostream>

#include "commands.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/scene_family.h"
#include "progress.h"
#include "run_folder.h"
#include "run_output.h"
#include "sweep.h"
#include "viewer_page.h"
#include "viewer_run_files.h"

namespace craneguard::tools {
namespace {

struct CampaignArgs {
  std::vector<std::string> families;
  int runs = 0;
  std::string shard;
  bool shard_given = false;  // --shard '' is an error, not the whole campaign
  std::string records;
  std::string csv;
  bool json = false;
  int only = -1;
  std::string output;
  bool list = false;
  bool no_guidance = false;
};

void Campaign(const CampaignArgs& args) {
  std::vector<SceneFamily> families;
  std::vector<RobotModel> models;
  for (const std::string& path : args.families) {
    families.push_back(SceneFamily::Load(path));
    models.push_back(LoadUrdf(families.back().base.model));
    for (std::size_t k = 0; k + 1 < families.size(); ++k)
      if (families[k].name == families.back().name)
        throw LoadError(path, "family name '" + families.back().name + "' is also " + families[k].file + "'s");
  }
  if (args.only >= args.runs) throw ArgumentError("--only: must be below --runs");
  const ShardSpec shard = args.shard_given ? ShardSpec::Parse(args.shard) : ShardSpec{};
  if (shard.count > args.runs) throw ArgumentError("--shard: more shards than runs");
  SweepMeta meta;
  meta.kind = "campaign";
  meta.runs = args.runs;
  meta.seed = families.front().seed;
  for (const SceneFamily& f : families) {
    meta.scenario += (meta.scenario.empty() ? "" : ",") + f.name;
    meta.variants.push_back(f.name);
    const std::string backend = f.backend.empty() ? f.base.distance.backend : f.backend;
    if (meta.backends.find(backend) == std::string::npos) meta.backends += (meta.backends.empty() ? "" : ",") + backend;
  }
  // The families, their scenarios and models are read: --csv or --records naming one of them, a
  // folder, a device or a path that cannot be written is refused before the first run.
  CheckOutputsWritable({args.csv, args.records});
  if (!args.output.empty() && args.only < 0) throw ArgumentError("-o: a campaign writes run folders only of the member --only K runs");
  if (args.only >= 0 && !args.output.empty() && !args.list)
    for (const SceneFamily& f : families) PrepareRunFolder(args.output + "/" + f.name);
  std::vector<SweepRecord> records;
  Progress progress("campaign", static_cast<std::size_t>(args.runs) * families.size(), args.json || args.list);
  std::size_t done = 0;
  for (int i = 0; i < args.runs; ++i) {
    if ((args.only >= 0 && i != args.only) || !shard.Contains(i)) {
      done += families.size();
      continue;
    }
    for (std::size_t f = 0; f < families.size(); ++f, ++done) {
      progress.Update(done);
      const FamilyMember member = DrawFamilyMember(families[f], models[f], i);
      if (args.list) {
        std::cout << member.description << "\n";
        continue;
      }
      RunOptions options;
      options.record = args.only >= 0 && !args.output.empty();
      options.map_history = options.record;  // the viewer's, written only with --only
      options.scene = &member.scene;
      options.guidance = !args.no_guidance;
      RunResult run;
      try {
        run = RunScenario(member.scenario, options);
      } catch (const LoadError& e) {
        run.failure = e.what();  // the generator's checks should make this impossible: reported as "error"
      }
      if (options.record) {
        const std::string dir = args.output + "/" + families[f].name;
        WriteLogs(run, dir);
        WriteFileAtomically(dir + "/summary.json", [&](std::ostream& out) { out << Summary(member.scenario, run).dump(2) << "\n"; });
        PlotRun(dir);
        WriteViewerRunFiles(member.scenario, run, dir);
        WriteViewerPage(dir, ViewerOptionsFromEnvironment());
        std::cerr << member.description << "\n";
      }
      SweepRecord record = RecordRun(i, families[f].name, run.backend.empty() ? member.scenario.distance.backend : run.backend,
                                     member.scenario, run);
      record.description = member.description;
      records.push_back(std::move(record));
    }
  }
  progress.Finish();
  if (args.list) return;
  FinishSweep(meta, shard, records, args.csv, args.records, args.json);
}

}  // namespace

void AddCampaignCommand(CLI::App* app) {
  auto args = std::make_shared<CampaignArgs>();
  CLI::App* cmd = app->add_subcommand("campaign", "Run N members of each scene family (scenarios/families/*.yaml) and print the table per family");
  cmd->add_option("families", args->families, "Scene family files (scenarios/families/*.yaml)")->required();
  cmd->add_option("--runs", args->runs, "Members of each family")->required()->check(CLI::Range(1, 1000000));
  CLI::Option* shard = cmd->add_option("--shard", args->shard, "Run only slice i of K (i/K, 1-based; member j is in slice j mod K + 1); merge with merge-sweep");
  cmd->add_option("--records", args->records, "Write every run as mergeable JSON (craneguard merge-sweep)");
  cmd->add_option("--csv", args->csv, "One row per run");
  cmd->add_flag("--json", args->json, "Print the table as JSON");
  cmd->add_option("--only", args->only, "Run only member K of each family, with logs, plots and viewer to -o DIR/FAMILY")->check(CLI::Range(0, 999999));
  cmd->add_option("-o,--output", args->output, "With --only: the run folders' parent");
  cmd->add_flag("--list", args->list, "Print what each member draws, run nothing");
  cmd->add_flag("--no-guidance", args->no_guidance, "No path search above the APF, even where the family's base scenario enables it");
  cmd->callback([args, shard] {
    args->shard_given = shard->count() > 0;
    Campaign(*args);
  });
}

}  // namespace craneguard::tools
