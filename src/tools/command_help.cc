#include "command_help.h"

#include <map>
#include <string>

#include "data_paths.h"

namespace craneguard::tools {
namespace {

struct CommandHelp {
  const char* description;
  const char* examples;  // DATA stands for the bundled data folder
};

const std::map<std::string, CommandHelp>& Helps() {
  static const std::map<std::string, CommandHelp> helps = {
      {"model-info",
       {"Loads a URDF as every command does (its meshes, package:// URIs, the <craneguard> element) and prints the\n"
        "joints with their type, role, limits and speed in force (a leader narrowed by its mimic joints' own limits\n"
        "says so, with the declared ones), the mimic joints, and each link's collision geometry. Load warnings go to\n"
        "stderr; --json prints them in the object.",
        "  craneguard model-info DATA/models/hiab_xs033/crane.urdf\n"
        "  craneguard model-info robot.urdf --package-path ~/ws/src --json"}},
      {"sample",
       {"Samples exactly N points on each link's collision surface (seeded, area-weighted, farthest-point refined)\n"
        "and prints each cloud's proven covering radius; -o writes one PLY, or a folder of one PLY per link.",
        "  craneguard sample DATA/models/hiab_xs033/crane.urdf -n 1000 -o links/\n"
        "  craneguard sample DATA/models/hiab_xs033/meshes/grabber.stl -o grabber.ply --json"}},
      {"scan",
       {"Simulates the scene's tilting scanner (or reads a real scan with --input), removes what is not an\n"
        "obstacle (outside the working area, the crane's own returns, closer than --spacing) and prints every\n"
        "removed point by reason; -o writes the environment cloud (PLY, double coordinates), --octomap the map.\n"
        "A georeferenced --input is kept to the millimetre; --base-pose places it in the crane's frame.",
        "  craneguard scan DATA/models/scenes/paper.yaml -o env.ply --octomap env.bt\n"
        "  craneguard scan --input room.pcd --units 0.001 -o env.ply\n"
        "  craneguard scan --input site_utm.ply --base-pose 512340.25 6712338.80 86.10 0 0 0.52 -o site.ply"}},
      {"query",
       {"Loads two objects, poses each one's own frame, and prints their distance, the closest points (in W and in\n"
        "each object's frame), the certified clearance lower bound and the query time over --repeat runs.",
        "  craneguard query DATA/models/hiab_xs033/meshes/grabber.stl env.ply --pose-a 3 0 1.2 0 0 0.3\n"
        "  craneguard query grabber.stl terrain_utm.ply --pose-a 512346.9 6712343.3 88.45 0 0 0.3 --json"}},
      {"validate",
       {"Poses a crane link at random near the environment and compares every backend with brute force (and a\n"
        "sample with the exact mesh distance); prints the error table. --certify checks the certified clearance\n"
        "bound against the true mesh clearance; --report writes the accuracy table per representation.",
        "  craneguard validate --queries 2000\n"
        "  craneguard validate --certify --report accuracy.md"}},
      {"simulate",
       {"Runs the scenario in closed loop: the controller on the collision world's distances, the simulated\n"
        "hydraulic crane, and a strict judge measuring the true clearance every simulation step. Prints each goal's\n"
        "outcome and the judge's verdict; -o writes summary.json, trajectory and link-pose logs, plots and\n"
        "viewer.html (craneguard view). Goals missed or a collision are results, not errors: see the summary.",
        "  craneguard simulate DATA/scenarios/paper.yaml -o run\n"
        "  craneguard simulate DATA/scenarios/paper.yaml --sweep 20 --csv sweep.csv\n"
        "  craneguard simulate DATA/scenarios/paper_fast.yaml --server 127.0.0.1:47800 --server-key DATA/configs/demo_keys/crane.key"}},
      {"bench",
       {"Times every distance method on the same clouds and poses: per query (the grabber against the\n"
        "environment at each density) and per control cycle (every pair along the scenario's path), with ratios\n"
        "to the first method. Speed depends on the machine: run it idle.",
        "  craneguard bench\n"
        "  craneguard bench --modes query --densities 1,10 --backends dualtree,eobb --json"}},
      {"serve",
       {"Holds the scenario's collision world and answers joint states with distance reports over UDP, merges\n"
        "scans sent to it, and checks its primary backend with a monitor (docs/protocol.md). Runs until SIGINT or\n"
        "SIGTERM (or --duration); logs to stderr. Only the clients in the configuration's table are answered.",
        "  craneguard serve DATA/configs/paper_server.yaml\n"
        "  craneguard serve my_server.yaml --address 192.168.0.10 --port 0"}},
      {"keygen",
       {"Writes a new random 32-byte key for client ID to FILE (mode 0600, never over an existing file); name it in\n"
        "the server configuration's clients table and give it to that client only.",
        "  craneguard keygen 4 crane4.key"}},
      {"status",
       {"Asks a collision server for its status and prints it as JSON: its flags, uptime, the environment's version\n"
        "and age, query times, backend and monitor, pairs, counters and rejected datagrams by reason.",
        "  craneguard status 127.0.0.1:47800 --key DATA/configs/demo_keys/crane.key"}},
      {"load",
       {"Sends joint states back to back and prints the requests answered, lost and flagged and the round-trip\n"
        "times (median, p99, max). Exits 1 when a reply was lost.",
        "  craneguard load 127.0.0.1:47800 --key DATA/configs/demo_keys/crane.key --requests 10000"}},
      {"send-scan",
       {"Sends a cloud file to a collision server as one environment update (merged, or --replace) and waits\n"
        "until the server has queued it. The datagrams carry float32 points in the crane's frame W: a\n"
        "georeferenced cloud needs --base-pose (the server scenario's environment.base_pose), and points or an\n"
        "origin farther than 16 km from the crane are refused before anything is sent.",
        "  craneguard send-scan 127.0.0.1:47800 scan.ply --origin 0.5 0 4.2 --key DATA/configs/demo_keys/scanner.key\n"
        "  craneguard send-scan 127.0.0.1:47800 site_utm.ply --origin 512341.0 6712339.5 90.3 \\\n"
        "      --base-pose 512340.25 6712338.80 86.10 0 0 0.52 --key scanner.key"}},
      {"merge-sweep",
       {"Combines the record files of a sharded sweep or campaign (simulate --sweep --shard, campaign --shard)\n"
        "into its table, refusing shards of different sweeps or a sweep not fully covered (unless --partial).",
        "  craneguard merge-sweep shard_*.json --csv runs.csv"}},
      {"campaign",
       {"Runs N seeded members of each scene family (whole scenarios drawn from a family file) and prints per\n"
        "family the runs, collisions, goals reached and why goals were missed (docs/scene_families.md).",
        "  craneguard campaign DATA/scenarios/families/boxes.yaml --runs 10\n"
        "  craneguard campaign DATA/scenarios/families/*.yaml --runs 150 --shard 1/20 --records shard1.json"}},
      {"view",
       {"Opens a run folder's 3D viewer page (the crane, the environment cloud, closest points, clearance over\n"
        "time) in the browser, writing viewer.html when it is missing or asked to (--rebuild); --serve serves the\n"
        "folder over HTTP instead (for a remote machine).",
        "  craneguard view run\n"
        "  craneguard view run --serve 8000 --no-open"}},
      {"hydraulics",
       {"Runs each scenario over a grid of hydraulic variants (valve lag, deadband, acceleration limit, damping,\n"
        "delay) with the strict judge and prints per scenario the collisions, goals reached and the smallest\n"
        "clearance; --csv writes one row per run.",
        "  craneguard hydraulics DATA/scenarios/paper.yaml --levels proof --jobs 2"}},
  };
  return helps;
}

std::string WithData(std::string text, const std::string& data) {
  for (std::size_t at = text.find("DATA/"); at != std::string::npos; at = text.find("DATA/", at + data.size()))
    text.replace(at, 4, data);
  return text;
}

}  // namespace

void AddCommandHelp(CLI::App* app) {
  const std::string data = DataDir();
  for (CLI::App* sub : app->get_subcommands({})) {
    const auto it = Helps().find(sub->get_name());
    if (it == Helps().end()) continue;
    sub->footer("\nDescription:\n" + std::string(it->second.description) + "\n\nExamples:\n" + WithData(it->second.examples, data) +
                "\n\nExit status: 0 on success; 1 on any error, with one line on stderr:\n"
                "  craneguard: error: WHERE: what is wrong   (WHERE names the file, line or key, or the option)\n"
                "Keys of scenario and scene files: docs/scenario.md; all commands: craneguard --help.\n");
  }
}

}  // namespace craneguard::tools
