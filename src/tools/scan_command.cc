// craneguard scan SCENE.yaml -o env.ply --octomap env.bt: the simulated tilting laser scan of a
// scene, filtered into the environment cloud; or, with --input, the same filters on a real scan.

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "base_pose_option.h"
#include "commands.h"
#include "option_ranges.h"
#include "json_util.h"
#include "progress.h"
#include "craneguard/environment/scan_progress.h"
#include "craneguard/common/error.h"
#include "craneguard/environment/environment.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/kinematics/inverse_kinematics.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard::tools {
namespace {

struct ScanArgs {
  std::string scene;
  std::string input;
  std::string output;
  std::string octomap;
  double resolution = 0;
  double spacing = -1;
  bool voxels = false;
  bool conservative = false;
  bool json = false;
  std::string crane;
  std::vector<double> q;
  double units = 0;          // meters per file unit; 0: the format's own
  std::vector<double> area;  // xmin ymin zmin xmax ymax zmax, m in W; empty: the scene's, or none
  std::vector<double> base_pose;  // the crane's base in the --input file's frame; empty: the file is in W
};

// The working area: --area, else the scene's, else (a file scan without a scene) everything, so
// nothing is cropped that the user did not ask to crop.
Aabb WorkingArea(const ScanArgs& args, const Scene* scene) {
  if (!args.area.empty()) {
    if (args.area.size() != 6) throw ArgumentError("--area: 6 numbers expected (xmin ymin zmin xmax ymax zmax), got " + std::to_string(args.area.size()));
    const Aabb a{Eigen::Vector3d(args.area[0], args.area[1], args.area[2]), Eigen::Vector3d(args.area[3], args.area[4], args.area[5])};
    if (a.empty() || !a.min.array().isFinite().all() || !a.max.array().isFinite().all())
      throw ArgumentError("--area: min must be below max on every axis, all finite");
    return a;
  }
  if (scene) return scene->processing.working_area;
  return UnboundedArea();
}

// The crane standing in the scene at q (actuated joints; the grabber hangs plumb): its posed
// meshes join what the scanner sees, and its posed link clouds drive the self-filter.
void AddCrane(const ScanArgs& args, TriangleMesh* world_W, PointCloud* crane_points_W) {
  const RobotModel model = LoadUrdf(args.crane);
  if (static_cast<int>(args.q.size()) != model.num_actuated())
    throw ArgumentError("--q: " + std::to_string(model.num_actuated()) + " actuated joint values expected, got " +
                        std::to_string(args.q.size()));
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model.num_positions());
  for (const Joint& j : model.joints())
    if (j.actuated_index >= 0) q[j.q_index] = args.q[static_cast<std::size_t>(j.actuated_index)];
  SetPlumbPassiveAngles(model, &q);
  KinematicsData kin(model);
  if (ComputeForwardKinematics(model, q, &kin) != KinematicsStatus::kOk) throw ArgumentError("--q: not a finite joint vector");
  std::vector<float> xyz;
  for (const auto& c : SampleRobot(model, {})) {
    world_W->Append(model.link(c.link).collision_mesh, kin.X_WL[static_cast<std::size_t>(c.link)]);
    const Eigen::Matrix3Xf p = (kin.X_WL[static_cast<std::size_t>(c.link)] * c.surface.cloud.points.cast<double>()).cast<float>();
    xyz.insert(xyz.end(), p.data(), p.data() + p.size());
  }
  crane_points_W->points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
}

void Run(const ScanArgs& args) {
  const double start = SteadySeconds();
  // Every output is checked before any is written: a bad --octomap must not leave -o replaced.
  if (!args.octomap.empty()) {
    const std::string ext = std::filesystem::path(args.octomap).extension().string();
    if (ext != ".bt" && ext != ".ot") throw LoadError(args.octomap, "unknown OctoMap extension '" + ext + "' (expected .bt or .ot)");
  }
  EnvironmentOptions options;
  Scene scene;
  if (!args.scene.empty()) {
    scene = LoadScene(args.scene);
    options.processing = scene.processing;
  }
  options.processing.working_area = WorkingArea(args, args.scene.empty() ? nullptr : &scene);
  if (args.units != 0 && !(args.units > 0 && std::isfinite(args.units)))
    throw ArgumentError("--units " + std::to_string(args.units) + ": must be a positive number of meters per file unit");
  options.read.unit_m = args.units;
  options.X_FW = BasePose(args.base_pose);
  if (!args.base_pose.empty() && args.input.empty()) throw ArgumentError("--base-pose places an --input cloud; a simulated scan is in W already");
  if (args.resolution != 0) {
    if (!(args.resolution > 0)) throw ArgumentError("--resolution " + std::to_string(args.resolution) + ": must be > 0 m");
    options.processing.octomap_resolution = args.resolution;
  }
  if (args.spacing >= 0) options.processing.min_spacing = args.spacing;
  if (args.conservative) options.processing.unknown_space = UnknownSpace::kAll;
  options.cloud_source = args.voxels ? EnvironmentCloudSource::kOccupiedVoxels : EnvironmentCloudSource::kFilteredScan;
  options.build_octomap = !args.octomap.empty() || args.voxels;

  EnvironmentReport report;
  EnvironmentModel env;
  std::size_t rays = 0, lines = 0;
  if (!args.input.empty()) {
    PointCloud crane_points_W;
    if (!args.crane.empty()) {
      TriangleMesh unused;
      AddCrane(args, &unused, &crane_points_W);
    }
    env = LoadEnvironment(args.input, options, &report, args.crane.empty() ? nullptr : &crane_points_W);
  } else {
    if (args.scene.empty()) throw ArgumentError("give a SCENE.yaml to simulate, or --input FILE for a real scan");
    TriangleMesh world_W = scene.CombinedMesh();
    PointCloud crane_points_W;
    if (!args.crane.empty()) AddCrane(args, &world_W, &crane_points_W);
    Progress progress("scan", 0, args.json);
    const Scan scan = SimulateScanWithProgress(world_W, scene.scanner, [&progress](int done, int total) {
      progress.Update(static_cast<std::size_t>(done), static_cast<std::size_t>(total));
    });
    progress.Finish();
    rays = scan.rays;
    lines = scan.origins_W.size();
    env = BuildEnvironment(scan, options, args.crane.empty() ? nullptr : &crane_points_W, &report);
    if (env.cloud.empty())
      throw LoadError(args.scene, "the scan leaves no points for the environment: " + std::to_string(report.outside_working_area) + " of " +
                                      std::to_string(report.raw_points) + " returns outside the working area (" +
                                      (args.area.empty() ? "processing.working_area" : "--area") + "), " +
                                      std::to_string(report.self_filtered) + " self-filtered");
  }
  if (!args.octomap.empty() && !env.octree) throw ArgumentError("no OctoMap was built");
  // Both outputs writable (and neither an input) before the first is written.
  CheckOutputsWritable({args.output, args.octomap});
  if (!args.output.empty()) WritePly(args.output, env.cloud);
  if (!args.octomap.empty()) {
    SaveOctoMap(*env.octree, args.octomap);
  }
  const double seconds = SteadySeconds() - start;
  const Eigen::Vector3d lo = env.bounds.min, hi = env.bounds.max;
  const Aabb& area = options.processing.working_area;
  const bool bounded = area.min.array().isFinite().all() && area.max.array().isFinite().all();
  if (args.json) {
    nlohmann::json j;
    j["scene"] = args.scene.empty() ? nlohmann::json(nullptr) : nlohmann::json(args.scene);
    j["input"] = args.input.empty() ? nlohmann::json(nullptr) : nlohmann::json(args.input);
    j["rays"] = rays;
    j["scan_lines"] = lines;
    j["points_in_file"] = report.points_in_file;
    j["raw_points"] = report.raw_points;
    j["in_working_area"] = report.in_working_area;
    j["after_self_filter"] = report.after_self_filter;
    j["points"] = report.points;
    // Every point that did not reach the environment cloud, by the reason it was removed.
    j["removed"] = {{"non_finite", report.dropped_non_finite},
                    {"outside_working_area", report.outside_working_area},
                    {"self_filter", report.self_filtered},
                    {"isolated_returns", report.outliers},
                    {"thinning", report.thinned}};
    j["working_area"] = bounded ? nlohmann::json{{"min", Vec3(area.min)}, {"max", Vec3(area.max)}} : nlohmann::json(nullptr);
    j["min_spacing"] = report.voxelized ? nlohmann::json(nullptr) : nlohmann::json(options.processing.min_spacing);
    j["cloud"] = report.voxelized ? "occupied voxels" : "filtered scan";
    j["shadow_points"] = report.shadow_points;
    j["never_observed_cells"] = report.never_observed_cells;
    j["bounds_min"] = Vec3(lo);
    j["bounds_max"] = Vec3(hi);
    j["octomap_resolution"] = env.octree ? nlohmann::json(report.map_resolution) : nlohmann::json(nullptr);
    j["octomap_leaves"] = env.octree ? env.octree->getNumLeafNodes() : 0;
    j["build_seconds"] = report.seconds;
    j["seconds"] = seconds;
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << std::fixed << std::setprecision(3);
  if (rays) std::cout << "rays " << rays << " in " << lines << " scan lines\n";
  if (!args.input.empty()) std::cout << "file points " << report.points_in_file << "\n";
  std::cout << "raw points " << report.raw_points << ", in working area " << report.in_working_area << ", after self-filter "
            << report.after_self_filter << ", environment points " << report.points
            << (report.voxelized ? " (occupied voxel centres)" : "") << "\n";
  std::cout << "removed: " << report.dropped_non_finite << " non-finite, " << report.outside_working_area
            << " outside the working area";
  if (bounded) std::cout << " [" << area.min.transpose() << "] .. [" << area.max.transpose() << "] m";
  else std::cout << " (none given: nothing cropped)";
  std::cout << ", " << report.self_filtered << " self-filtered, ";
  if (options.processing.outlier_radius > 0) std::cout << report.outliers << " isolated returns, ";
  std::cout << report.thinned << " thinned";
  if (!report.voxelized) std::cout << " to " << options.processing.min_spacing << " m spacing";
  std::cout << "\n"
            << "unknown space: " << report.shadow_points << " shadow cells filled, " << report.never_observed_cells
            << " never-observed frontier cells left free\n"
            << "bounds [" << lo.transpose() << "] .. [" << hi.transpose() << "] m\n";
  if (env.octree) std::cout << "octomap " << env.octree->getNumLeafNodes() << " leaves at " << report.map_resolution << " m\n";
  std::cout << "time " << seconds << " s (filtering and map " << report.seconds << " s)\n";
}

}  // namespace

void AddScanCommand(CLI::App* app) {
  auto args = std::make_shared<ScanArgs>();
  CLI::App* cmd = app->add_subcommand("scan", "Simulate a tilting laser scan of a scene (or load a real one) and filter it");
  cmd->add_option("scene", args->scene, "Scene YAML (models/scenes/*.yaml)");
  cmd->add_option("--input", args->input,
                  "A real scan instead: PLY, PCD, XYZ/CSV, 3DTK .3d, OctoMap scan graph .dat/.graph, or an OctoMap .bt/.ot "
                  "(nothing is cropped unless a scene or --area gives a working area)");
  cmd->add_option("-o,--output", args->output, "Environment cloud (.ply)");
  cmd->add_option("--octomap", args->octomap, "OctoMap to write (.bt or .ot)");
  cmd->add_option("--resolution", args->resolution, "OctoMap resolution, m (overrides the scene)")->check(Within(0.005, 10));
  cmd->add_option("--spacing", args->spacing, "Minimum point spacing, m (overrides the scene)")->check(Within(0, 10));
  cmd->add_flag("--voxels", args->voxels, "Use occupied voxel centres as the environment cloud");
  cmd->add_flag("--conservative", args->conservative, "Treat unknown voxels bordering free space as occupied");
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->add_option("--crane", args->crane, "Put this crane (URDF) in the scene and filter its own points out");
  cmd->add_option("--q", args->q, "The crane's actuated joint values, e.g. --q 0.9 0.6 -1.2 0.4")->check(Within(-1e3, 1e3));
  cmd->add_option("--area", args->area,
                  "Working area XMIN YMIN ZMIN XMAX YMAX ZMAX, m: points outside are cropped (default: the scene's; "
                  "with --input and no scene, nothing is cropped)")
      ->expected(6)
      ->check(Within(-1e8, 1e8));
  AddBasePoseOption(cmd, &args->base_pose, "an --input cloud is placed in W, in double, and written there");
  cmd->add_option("--units", args->units,
                  "Meters per unit of the --input file, e.g. 0.001 for millimetres (default: the format's own: 3DTK .3d "
                  "centimetres, everything else meters)")
      ->check(Within(1e-6, kMaxCloudUnit_m));
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
