// craneguard sample URDF|MESH -n 1000 -o OUT: mesh surfaces to point clouds with their covering radius.

#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "option_ranges.h"
#include "json_util.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/model/urdf_loader.h"

namespace fs = std::filesystem;

namespace craneguard::tools {
namespace {

struct SampleArgs {
  std::string input;
  int n = 1000;
  std::string output;
  uint64_t seed = 1;
  std::string link;
  std::vector<std::string> package_paths;
  bool json = false;
  bool ascii = false;
};

bool IsUrdf(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  return ext == ".urdf" || ext == ".xml";
}

void Run(const SampleArgs& args) {
  if (args.n < 1) throw ArgumentError("-n " + std::to_string(args.n) + ": the sample count must be at least 1");
  SamplerOptions options;
  options.num_points = args.n;
  options.seed = args.seed;
  const auto start = std::chrono::steady_clock::now();

  std::vector<LinkCloud> clouds;
  if (IsUrdf(args.input)) {
    UrdfLoadOptions load;
    load.package_paths = args.package_paths;
    const RobotModel model = LoadUrdf(args.input, load);
    for (const auto& w : model.warnings()) std::cerr << "craneguard: warning: " << args.input << ": " << w << "\n";
    if (!args.link.empty()) {
      const int l = model.FindLink(args.link);
      if (l < 0) throw LoadError(args.input, "no link named '" + args.link + "'");
      if (model.link(l).collision_mesh.empty()) throw LoadError(args.input, "link '" + args.link + "' has no geometry to sample");
    }
    for (auto& c : SampleRobot(model, options))
      if (args.link.empty() || c.link_name == args.link) clouds.push_back(std::move(c));
    if (clouds.empty()) throw LoadError(args.input, "no link has collision or visual geometry to sample");
  } else {
    const TriangleMesh mesh = LoadMeshWithin(args.input, kMaxModelLength_m);
    try {
      clouds.push_back({-1, fs::path(args.input).stem().string(), SampleSurface(mesh, options)});
    } catch (const ArgumentError& e) {
      throw LoadError(args.input, e.what());
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  // One cloud goes to the named file; several go to a folder, one PLY per link.
  std::vector<std::string> files(clouds.size());
  if (!args.output.empty()) {
    const bool single = clouds.size() == 1 && fs::path(args.output).extension() == ".ply";
    if (!single) {
      std::error_code ec;
      fs::create_directories(args.output, ec);
      if (ec) throw LoadError(args.output, "cannot create output folder: " + ec.message());
    }
    for (std::size_t i = 0; i < clouds.size(); ++i)
      files[i] = single ? args.output : (fs::path(args.output) / (clouds[i].link_name + ".ply")).string();
    CheckOutputsWritable(files);  // one link's file that cannot be written leaves every other untouched
    for (std::size_t i = 0; i < clouds.size(); ++i) WritePly(files[i], clouds[i].surface.cloud, args.ascii);
  }

  std::size_t total = 0;
  double worst = 0.0;
  for (const auto& c : clouds) {
    total += c.surface.cloud.size();
    worst = std::max(worst, c.surface.covering_radius_m);
  }
  if (args.json) {
    nlohmann::json j;
    j["input"] = args.input;
    j["points"] = clouds.size() == 1 ? clouds[0].surface.cloud.size() : total;
    j["points_per_cloud"] = args.n;
    j["covering_radius_m"] = worst;
    j["seed"] = args.seed;
    j["seconds"] = seconds;
    j["clouds"] = nlohmann::json::array();
    for (std::size_t i = 0; i < clouds.size(); ++i) {
      const auto& c = clouds[i];
      j["clouds"].push_back({{"link", c.link_name}, {"points", c.surface.cloud.size()},
                             {"covering_radius_m", c.surface.covering_radius_m},
                             {"area_m2", c.surface.surface_area_m2},
                             {"file", files[i].empty() ? nlohmann::json(nullptr) : nlohmann::json(files[i])}});
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << std::left << std::setw(24) << "cloud" << std::setw(9) << "points" << std::setw(20) << "covering radius m"
            << "file\n";
  for (std::size_t i = 0; i < clouds.size(); ++i) {
    const auto& c = clouds[i];
    std::cout << std::left << std::setw(24) << c.link_name << std::setw(9) << c.surface.cloud.size() << std::setw(20)
              << std::fixed << std::setprecision(4) << c.surface.covering_radius_m << (files[i].empty() ? "-" : files[i])
              << "\n";
  }
  std::cout << "points " << (clouds.size() == 1 ? clouds[0].surface.cloud.size() : total) << ", covering radius "
            << std::setprecision(4) << worst << " m, " << std::setprecision(2) << seconds << " s\n";
}

}  // namespace

void AddSampleCommand(CLI::App* app) {
  auto args = std::make_shared<SampleArgs>();
  CLI::App* cmd = app->add_subcommand("sample", "Sample link meshes (URDF) or one mesh into point clouds");
  cmd->add_option("input", args->input, "URDF (.urdf/.xml) or mesh file (STL, OBJ, DAE, PLY, ...)")->required();
  cmd->add_option("-n,--points", args->n, "Points per cloud")->capture_default_str()->check(Within(1, kMaxSamplePoints));
  cmd->add_option("-o,--output", args->output, "Output .ply (one cloud) or folder (one PLY per link)");
  cmd->add_option("--seed", args->seed, "Random seed")->capture_default_str();
  cmd->add_option("--link", args->link, "Sample only this link of the URDF");
  cmd->add_option("--package-path", args->package_paths, "Folder to search for package:// URIs (repeatable)");
  cmd->add_flag("--ascii", args->ascii, "Write ASCII PLY instead of binary");
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
