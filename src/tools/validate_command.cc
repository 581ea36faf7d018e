// craneguard validate: cross-validates distance backends on the same work. Every backend answers
// the same seeded link-vs-environment queries; brute force is the point truth, FCL's link mesh
// against the environment's OctoMap the mesh reference.

#include <chrono>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>

#include "commands.h"
#include "data_paths.h"
#include "option_ranges.h"
#include "json_util.h"
#include "progress.h"
#include "object_loading.h"
#include "craneguard/common/error.h"
#include "craneguard/world/collision_world.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/environment.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard::tools {
namespace {

struct ValidateArgs {
  std::string model;
  std::string scene;
  std::string env_file;
  std::string env_cloud = "voxels";
  std::string backends = "eobb,eobb_refined,dualtree,brute,fcl";
  std::string link = "grabber";
  int queries = 2000;
  int mesh_queries = 200;
  uint64_t seed = 1;
  double margin = 0.3;
  std::string csv;
  bool json = false;
};

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

struct BackendStats {
  std::string name;
  std::unique_ptr<DistanceBackend> backend;
  std::vector<double> us;
  std::vector<double> err_brute;  // |d - d_brute| where brute is within the margin
  double max_err_mesh = 0;
  std::size_t mesh_compared = 0;
  std::size_t false_negatives = 0;
  std::size_t queries = 0;
};

// A pose of the link that puts its extreme point toward the environment point e at about
// `target` metres from it along n: from penetration to beyond the margin.
Eigen::Isometry3d NearContactPose(const PointCloud& link, const Eigen::Vector3d& centroid, const Eigen::Vector3d& e,
                                  double target, std::mt19937_64* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Vector3d n(g(*rng), g(*rng), std::abs(g(*rng)));  // from above or the side, not under the floor
  n.normalize();
  const Eigen::Matrix3d R = Eigen::Quaterniond(Eigen::Vector4d(g(*rng), g(*rng), g(*rng), g(*rng)).normalized()).toRotationMatrix();
  double support = 0;  // how far the rotated link reaches towards -n from its centroid
  for (Eigen::Index i = 0; i < link.points.cols(); ++i)
    support = std::max(support, -(R * (link.points.col(i).cast<double>() - centroid)).dot(n));
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() = e + n * (target + support) - R * centroid;
  return X;
}

void Run(const ValidateArgs& args) {
  if (args.queries < 1) throw ArgumentError("--queries must be ≥ 1");
  if (!(args.margin > 0) || !std::isfinite(args.margin)) throw ArgumentError("--margin must be a finite number > 0 m");
  if (args.env_cloud != "voxels" && args.env_cloud != "scan") throw ArgumentError("--env-cloud must be voxels or scan");

  // The link: its mesh and its sampled cloud.
  const RobotModel model = LoadUrdf(args.model);
  const int link_index = model.FindLink(args.link);
  if (link_index < 0) throw LoadError(args.model, "no link named '" + args.link + "'");
  const Link& link = model.link(link_index);
  if (link.collision_mesh.empty()) throw LoadError(args.model, "link '" + args.link + "' has no geometry");
  const SampledSurface sampled = SampleSurface(link.collision_mesh, {});
  const Eigen::Vector3d centroid = sampled.cloud.points.cast<double>().rowwise().mean();

  // The environment: a cloud and a map.
  EnvironmentOptions options;
  options.cloud_source = args.env_cloud == "voxels" ? EnvironmentCloudSource::kOccupiedVoxels : EnvironmentCloudSource::kFilteredScan;
  EnvironmentModel env;
  if (!args.env_file.empty()) {
    env = LoadEnvironment(args.env_file, options);
  } else {
    const Scene scene = LoadScene(args.scene);
    options.processing = scene.processing;
    env = BuildEnvironment(SimulateScan(scene.CombinedMesh(), scene.scanner), options, nullptr);
  }
  const double voxel = env.octree ? env.octree->getResolution() : 0.0;
  // Compared with the map, the point backends must see every occupied voxel the map holds.
  if (env.octree && args.env_cloud == "voxels") {
    env.cloud = OccupiedVoxelCentres(*env.octree, {Eigen::Vector3d::Constant(-1e5), Eigen::Vector3d::Constant(1e5)}, false);
    env.bounds = Aabb::Of(env.cloud.points);
  }
  // Point distance vs the mesh reference: the link cloud lies within the covering radius of the
  // link's surface; an environment point (a voxel centre) within a half-diagonal of its voxel.
  const double bound = sampled.covering_radius_m + (args.env_cloud == "voxels" ? 0.5 * std::sqrt(3.0) * voxel
                                                                                : std::sqrt(3.0) * voxel + options.processing.min_spacing);

  const ObjectGeometry link_object{args.link, sampled.cloud, std::make_shared<TriangleMesh>(link.collision_mesh), nullptr};
  const ObjectGeometry env_object{"environment", env.cloud, nullptr, env.octree};
  auto make = [&](const std::string& name) {
    BackendConfig config;
    config.backend = name;
    config.margin = args.margin;
    config.source = "--backends";
    auto b = CreateBackend(config);
    b->AddObject(link_object);
    b->AddObject(env_object);
    b->AddPair(0, 1);
    return b;
  };
  std::vector<BackendStats> stats;
  for (const auto& name : SplitList(args.backends)) stats.push_back({name, make(name), {}, {}, 0, 0, 0, 0});
  auto brute = make("brute");
  std::unique_ptr<DistanceBackend> mesh_reference;
  if (env.octree) mesh_reference = make("fcl");

  std::unique_ptr<AtomicOutput> csv_file;  // committed only when every query is in
  if (!args.csv.empty()) csv_file = std::make_unique<AtomicOutput>(args.csv);
  std::ostream* csv = csv_file ? &csv_file->stream() : nullptr;
  if (csv) {
    *csv << "query,backend,status,distance_m,brute_distance_m,mesh_distance_m,query_us\n";
  }
  std::mt19937_64 rng(args.seed);
  std::uniform_int_distribution<Eigen::Index> pick(0, env.cloud.points.cols() - 1);
  std::uniform_real_distribution<double> target(-0.1, 2.0 * args.margin + 0.3);
  const int mesh_every = args.mesh_queries > 0 ? std::max(1, args.queries / args.mesh_queries) : 0;
  std::size_t within = 0, beyond = 0, penetrating = 0, mesh_checked = 0;
  Progress progress("validate", static_cast<std::size_t>(args.queries), args.json);
  for (int q = 0; q < args.queries; ++q) {
    progress.Update(static_cast<std::size_t>(q));
    // Seven in ten poses near contact, the rest anywhere around the environment.
    Eigen::Isometry3d X_WA;
    if (q % 10 < 7) {
      X_WA = NearContactPose(sampled.cloud, centroid, env.cloud.points.col(pick(rng)).cast<double>(), target(rng), &rng);
    } else {
      std::uniform_real_distribution<double> u(0.0, 1.0);
      std::normal_distribution<double> g(0.0, 1.0);
      X_WA = Eigen::Isometry3d::Identity();
      X_WA.linear() = Eigen::Quaterniond(Eigen::Vector4d(g(rng), g(rng), g(rng), g(rng)).normalized()).toRotationMatrix();
      const Aabb around = env.bounds.Inflated(1.0);
      for (int i = 0; i < 3; ++i) X_WA.translation()[i] = around.min[i] + (around.max[i] - around.min[i]) * u(rng);
    }
    const Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
    PairResult truth, mesh;
    brute->ComputeDistance(0, X_WA, X_WB, args.margin, &truth);
    (truth.within_margin() ? within : beyond)++;
    const bool with_mesh = mesh_reference && mesh_every > 0 && q % mesh_every == 0;
    if (with_mesh) {
      mesh_reference->ComputeDistance(0, X_WA, X_WB, args.margin, &mesh);
      ++mesh_checked;
      if (mesh.within_margin() && mesh.distance <= 0) ++penetrating;
    }
    for (auto& s : stats) {
      PairResult r;
      const auto t0 = std::chrono::steady_clock::now();
      s.backend->ComputeDistance(0, X_WA, X_WB, args.margin, &r);
      s.us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
      ++s.queries;
      if (truth.within_margin()) {
        if (!r.within_margin()) ++s.false_negatives;
        else if (r.distance > 0) s.err_brute.push_back(std::abs(r.distance - truth.distance));  // 0: a mesh backend's contact
      }
      // Against the mesh only where the surfaces do not interpenetrate: a point cloud has no
      // inside, so it cannot see penetration (counted apart).
      if (with_mesh && mesh.within_margin() && mesh.distance > 0 && r.within_margin()) {
        s.max_err_mesh = std::max(s.max_err_mesh, std::abs(r.distance - mesh.distance));
        ++s.mesh_compared;
      }
      if (csv) {
        *csv << q << ',' << s.name << ',' << ToString(r.status) << ',' << r.distance << ',' << truth.distance << ','
            << (with_mesh ? mesh.distance : std::nan("")) << ',' << s.us.back() << '\n';
      }
    }
  }
  progress.Finish();
  if (csv_file) csv_file->Commit();

  if (args.json) {
    nlohmann::json j;
    j["link"] = args.link;
    j["link_points"] = sampled.cloud.size();
    j["environment_points"] = env.cloud.size();
    j["voxel_m"] = voxel;
    j["covering_radius_m"] = sampled.covering_radius_m;
    j["margin_m"] = args.margin;
    j["queries"] = args.queries;
    j["within_margin"] = within;
    j["beyond_margin"] = beyond;
    j["mesh_checked"] = mesh_checked;
    j["mesh_penetrating"] = penetrating;
    j["backends"] = nlohmann::json::array();
    for (auto& s : stats) {
      const TimeStats t = Summarize(s.us);
      const TimeStats e = Summarize(s.err_brute);
      j["backends"].push_back({{"name", s.name},
                               {"queries", s.queries},
                               {"max_abs_error_vs_brute_m", e.max},
                               {"p99_abs_error_vs_brute_m", e.p99},
                               {"max_abs_error_vs_mesh_m", s.max_err_mesh},
                               {"mesh_compared", s.mesh_compared},
                               {"error_bound_m", bound},
                               {"false_negatives", s.false_negatives},
                               {"query_us", {{"median", t.median}, {"p99", t.p99}, {"max", t.max}, {"mean", t.mean}}}});
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << "link '" << args.link << "' (" << sampled.cloud.size() << " points, covering radius " << std::fixed
            << std::setprecision(4) << sampled.covering_radius_m << " m) vs environment (" << env.cloud.size()
            << " points, voxel " << voxel << " m); " << args.queries << " queries, " << within << " within the "
            << args.margin << " m margin\n"
            << "mesh reference on " << mesh_checked << " of them (" << penetrating
            << " interpenetrating, left out of the mesh error); error bound vs the mesh reference: " << bound << " m\n\n";
  std::cout << std::left << std::setw(14) << "backend" << std::right << std::setw(14) << "max err brute" << std::setw(14)
            << "p99 err brute" << std::setw(14) << "max err mesh" << std::setw(8) << "FN" << std::setw(12) << "median us"
            << std::setw(12) << "p99 us" << std::setw(12) << "max us" << "\n";
  for (auto& s : stats) {
    const TimeStats t = Summarize(s.us);
    const TimeStats e = Summarize(s.err_brute);
    std::cout << std::left << std::setw(14) << s.name << std::right << std::scientific << std::setprecision(2)
              << std::setw(14) << e.max << std::setw(14) << e.p99 << std::fixed << std::setprecision(4) << std::setw(14)
              << s.max_err_mesh << std::setw(8) << s.false_negatives << std::setprecision(1) << std::setw(12) << t.median
              << std::setw(12) << t.p99 << std::setw(12) << t.max << "\n";
  }
}

}  // namespace

void AddValidateCommand(CLI::App* app) {
  auto args = std::make_shared<ValidateArgs>();
  CLI::App* cmd = app->add_subcommand("validate", "Cross-validate distance backends against brute force and the mesh reference");
  cmd->add_option("--model", args->model, "URDF")->default_val(DefaultDataPath("models/hiab_xs033/crane.urdf"));
  cmd->add_option("--scene", args->scene, "Scene to scan for the environment")->default_val(DefaultDataPath("models/scenes/paper.yaml"));
  cmd->add_option("--env", args->env_file, "Environment file instead of a scene (cloud or OctoMap)");
  cmd->add_option("--env-cloud", args->env_cloud, "Environment points: voxels (occupied voxel centres) or scan")->capture_default_str();
  cmd->add_option("--backends", args->backends, "Comma-separated backend names")->capture_default_str();
  cmd->add_option("--link", args->link, "The crane link to pose")->capture_default_str();
  cmd->add_option("--queries", args->queries, "Number of poses")->capture_default_str()->check(Within(1, 10'000'000));
  cmd->add_option("--mesh-queries", args->mesh_queries, "Poses also checked against the (slow) mesh reference")->capture_default_str()->check(Within(0, 1'000'000));
  cmd->add_option("--seed", args->seed, "Random seed")->capture_default_str();
  cmd->add_option("--margin", args->margin, "Margin, m")->capture_default_str()->check(Within(1e-6, kMaxMargin));
  cmd->add_option("--csv", args->csv, "Write every query's result here");
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
