// craneguard query --backend NAME A B --pose-a x y z r p y --pose-b ...: one distance query.

#include <chrono>
#include <iomanip>
#include <iostream>
#include <limits>

#include "commands.h"
#include "option_ranges.h"
#include "json_util.h"
#include "object_loading.h"
#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/world/collision_world.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/environment_bound.h"

namespace craneguard::tools {
namespace {

struct QueryArgs {
  std::string a, b;
  std::string backend;
  std::string config;
  std::vector<double> pose_a = {0, 0, 0, 0, 0, 0};
  std::vector<double> pose_b = {0, 0, 0, 0, 0, 0};
  double margin = 0;
  int samples = 1000;
  int repeat = 100;
  double range_noise = std::numeric_limits<double>::quiet_NaN();
  bool json = false;
};

Eigen::Isometry3d ParsePose(const std::vector<double>& v, const char* flag) {
  if (v.size() != 6) throw ArgumentError(std::string(flag) + ": expected 6 numbers: x y z roll pitch yaw (m, rad)");
  for (double x : v)
    if (!std::isfinite(x)) throw ArgumentError(std::string(flag) + ": every number must be finite");
  for (std::size_t i = 3; i < 6; ++i)
    if (std::abs(v[i]) > kMaxPoseAngle_rad)
      throw ArgumentError(std::string(flag) + ": roll, pitch and yaw must be within ±1e6 rad");
  return internal::PoseFromXyzRpy({v[0], v[1], v[2]}, {v[3], v[4], v[5]});
}

void Run(const QueryArgs& args) {
  BackendConfig config;
  if (!args.config.empty()) config = LoadBackendConfig(args.config);
  if (!args.backend.empty()) config.backend = args.backend;
  if (args.margin != 0) {
    if (!(args.margin > 0) || !std::isfinite(args.margin))
      throw ArgumentError("--margin " + std::to_string(args.margin) + ": must be a finite number > 0 m");
    config.margin = args.margin;
  }
  if (args.repeat < 1) throw ArgumentError("--repeat must be ≥ 1");
  const Eigen::Isometry3d X_WA = ParsePose(args.pose_a, "--pose-a");
  const Eigen::Isometry3d X_WB = ParsePose(args.pose_b, "--pose-b");
  auto backend = CreateBackend(config);
  const ObjectGeometry a = LoadObjectFile(args.a, args.samples);
  const ObjectGeometry b = LoadObjectFile(args.b, args.samples);
  try {
    backend->AddObject(a);
  } catch (const ArgumentError& e) {
    throw LoadError(args.a, e.what());
  }
  try {
    backend->AddObject(b);
  } catch (const ArgumentError& e) {
    throw LoadError(args.b, e.what());
  }
  const PairId pair = backend->AddPair(0, 1);
  // A georeferenced cloud's points are relative to its local origin: the pose places the file's frame.
  const Eigen::Isometry3d X_WA_points = X_WA * a.points.X_W_local, X_WB_points = X_WB * b.points.X_W_local;
  // The certified bound: each side's own radius (a mesh's proven covering radius, a map's voxel
  // half-diagonal), plus the stated range noise of a scanned (cloud or map) object.
  if (!std::isnan(args.range_noise) && !(args.range_noise >= 0 && std::isfinite(args.range_noise)))
    throw ArgumentError("--range-noise: must be a finite number ≥ 0 m");
  RangeNoise noise;
  noise.sigma_m = args.range_noise;
  auto side_bound = [&](const ObjectGeometry& o, uint32_t covering_bit) {
    ClearanceBound s = o.bound;
    if (s.terms & kTermCoveringA) s.terms = (s.terms & ~kTermCoveringA) | covering_bit;
    if (!o.mesh && noise.known()) {
      s.radius_m += noise.term_m();
      s.terms |= kTermEnvNoise;
    }
    return s;
  };
  const ClearanceBound bound_a = side_bound(a, kTermCoveringA), bound_b = side_bound(b, kTermCoveringB);
  const ClearanceBound bound{bound_a.radius_m + bound_b.radius_m, bound_a.terms | bound_b.terms};
  PairResult r;
  std::vector<double> us;
  for (int i = 0; i < args.repeat; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    backend->ComputeDistance(pair, X_WA_points, X_WB_points, config.margin, &r);
    us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  ApplyClearanceBound(bound, config.margin, &r);
  // The closest points in each object's own frame (a georeferenced cloud's file frame), not in
  // its local origin's.
  if (r.p_ACa.allFinite()) r.p_ACa = a.points.X_W_local * r.p_ACa;
  if (r.p_BCb.allFinite()) r.p_BCb = b.points.X_W_local * r.p_BCb;
  const TimeStats t = Summarize(us);
  if (args.json) {
    nlohmann::json j;
    j["backend"] = backend->name();
    j["status"] = ToString(r.status);
    j["distance_m"] = Number(r.distance);
    j["margin_m"] = config.margin;
    j["clearance_lower_bound_m"] = Number(r.clearance_lower_bound_m);
    j["clearance_terms"] = ClearanceTermsToString(r.clearance_terms);
    j["bound_a_m"] = bound_a.radius_m;
    j["bound_b_m"] = bound_b.radius_m;
    j["p_A_W"] = r.p_WCa.allFinite() ? Vec3(r.p_WCa) : nlohmann::json(nullptr);
    j["p_B_W"] = r.p_WCb.allFinite() ? Vec3(r.p_WCb) : nlohmann::json(nullptr);
    j["p_A_A"] = r.p_ACa.allFinite() ? Vec3(r.p_ACa) : nlohmann::json(nullptr);
    j["p_B_B"] = r.p_BCb.allFinite() ? Vec3(r.p_BCb) : nlohmann::json(nullptr);
    j["nhat_BA_W"] = r.nhat_BA_W.allFinite() ? Vec3(r.nhat_BA_W) : nlohmann::json(nullptr);
    j["index_a"] = r.index_a;
    j["index_b"] = r.index_b;
    j["points_a"] = a.points.size();
    j["points_b"] = b.points.size();
    j["examined_a"] = r.examined_a;
    j["examined_b"] = r.examined_b;
    j["query_us"] = t.median;
    j["query_us_stats"] = {{"median", t.median}, {"p99", t.p99}, {"max", t.max}, {"repeats", args.repeat}};
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << std::fixed << std::setprecision(6) << "backend " << backend->name() << ", status " << ToString(r.status)
            << ", margin " << config.margin << " m\n";
  if (r.within_margin() || std::isfinite(r.distance)) {
    std::cout << "distance " << r.distance << " m\n"
              << "closest point on A (" << args.a << "): " << r.p_WCa.transpose() << " m in W\n"
              << "closest point on B (" << args.b << "): " << r.p_WCb.transpose() << " m in W\n";
  }
  std::cout << "clearance lower bound " << r.clearance_lower_bound_m << " m (" << ClearanceTermsToString(r.clearance_terms)
            << ": A " << bound_a.radius_m << " m + B " << bound_b.radius_m << " m)\n";
  std::cout << std::setprecision(1) << "query " << t.median << " us median over " << args.repeat << " runs (p99 " << t.p99
            << ", max " << t.max << ")\n";
}

}  // namespace

void AddQueryCommand(CLI::App* app) {
  auto args = std::make_shared<QueryArgs>();
  CLI::App* cmd = app->add_subcommand("query", "Distance between two objects (clouds, meshes, OctoMaps) at given poses");
  cmd->add_option("a", args->a, "Object A: cloud (.ply .pcd .xyz), mesh (.stl .obj .dae) or OctoMap (.bt .ot)")->required();
  cmd->add_option("b", args->b, "Object B")->required();
  cmd->add_option("--backend", args->backend, "Backend name (eobb, brute, fcl, ...)");
  cmd->add_option("--config", args->config, "YAML file with a distance: section");
  // A pose places the object's own frame: for a georeferenced cloud its file's (UTM) frame, so
  // positions reach as far as a cloud's coordinates may; the angles are checked in ParsePose.
  const std::string pose_help = "x y z roll pitch yaw (m, rad): x y z within ±1e8 m (UTM-sized too), angles within ±1e6 rad";
  cmd->add_option("--pose-a", args->pose_a, "Pose of A's own frame (a cloud's file frame): " + pose_help)
      ->expected(6)->check(Within(-kMaxWorldCoordinate_m, kMaxWorldCoordinate_m));
  cmd->add_option("--pose-b", args->pose_b, "Pose of B's own frame: " + pose_help)
      ->expected(6)->check(Within(-kMaxWorldCoordinate_m, kMaxWorldCoordinate_m));
  cmd->add_option("--margin", args->margin, "Margin, m (default: the config's, else 0.3)")->check(Within(1e-6, kMaxMargin));
  cmd->add_option("--samples", args->samples, "Points sampled on a mesh object")->capture_default_str()->check(Within(1, kMaxSamplePoints));
  cmd->add_option("--repeat", args->repeat, "Repeat the query to time it")->capture_default_str()->check(Within(1, 10'000'000));
  cmd->add_option("--range-noise", args->range_noise,
                  "1-sigma range noise (m) of a scanned cloud/OctoMap object, added to its bound at 4 sigma")->check(Within(0, 1));
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
