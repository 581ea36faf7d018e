// craneguard validate --certify / --report: the certified clearance lower bound against the true
// mesh clearance. The truth is the judge's computation — FCL between the link's mesh and the
// scene's true surfaces — or, for a real scan (no mesh exists), FCL between the link's mesh and
// every raw return of the file (the surface the scanner measured, before cropping's thinning).

#include "certify.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>

#include "json_util.h"
#include "time_stats.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/cloud_filters.h"
#include "craneguard/environment/environment.h"
#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard::tools {
namespace {

// The link, the scan's environments, and the truth they stand for.
struct Setup {
  std::string link;
  std::shared_ptr<TriangleMesh> link_mesh;
  SampledSurface sampled;
  Eigen::Vector3d centroid;
  EnvironmentModel scan_env;   // the filtered, thinned scan cloud (and its OctoMap)
  EnvironmentModel voxel_env;  // occupied voxel centres of the same map (scene only)
  ObjectGeometry truth;        // the scene's mesh, or a real scan's raw returns
  std::string truth_name;
  bool real_scan = false;
  Aabb area;  // W: the working area, the region the environment is responsible for
};

Setup MakeSetup(const CertifyArgs& args, bool want_voxels) {
  if (args.poses < 1) throw ArgumentError("--poses must be ≥ 1");
  if (!(args.margin > 0) || !std::isfinite(args.margin)) throw ArgumentError("--margin must be a finite number > 0 m");
  if (!std::isnan(args.range_noise) && !(args.range_noise >= 0 && std::isfinite(args.range_noise)))
    throw ArgumentError("--range-noise must be a finite number ≥ 0 m");
  if (args.env_cloud != "voxels" && args.env_cloud != "scan") throw ArgumentError("--env-cloud must be voxels or scan");
  Setup s;
  s.link = args.link;
  const RobotModel model = LoadUrdf(args.model);
  const int link_index = model.FindLink(args.link);
  if (link_index < 0) throw LoadError(args.model, "no link named '" + args.link + "'");
  if (model.link(link_index).collision_mesh.empty()) throw LoadError(args.model, "link '" + args.link + "' has no geometry");
  s.link_mesh = std::make_shared<TriangleMesh>(model.link(link_index).collision_mesh);
  s.sampled = SampleSurface(*s.link_mesh, {});
  s.centroid = s.sampled.cloud.points.cast<double>().rowwise().mean();

  EnvironmentOptions options;
  if (!args.env_file.empty()) {
    // A real scan: the noise is the user's statement; the truth is every return in the file.
    s.real_scan = true;
    options.range_noise.sigma_m = args.range_noise;
    options.build_octomap = false;
    s.scan_env = LoadEnvironment(args.env_file, options);
    const PointCloud raw = ReadPointCloud(args.env_file);
    s.truth = {"returns", SelectPoints(raw, InsideBox(raw, options.processing.working_area)), nullptr, nullptr, {}};
    s.truth_name = std::to_string(s.truth.points.size()) + " raw returns of " + std::filesystem::path(args.env_file).filename().string();
    s.area = options.processing.working_area;
  } else {
    const Scene scene = LoadScene(args.scene);
    options.processing = scene.processing;
    const Scan scan = SimulateScan(scene.CombinedMesh(), scene.scanner);
    s.scan_env = BuildEnvironment(scan, options, nullptr);
    if (want_voxels || args.env_cloud == "voxels") {
      EnvironmentOptions voxels = options;
      voxels.cloud_source = EnvironmentCloudSource::kOccupiedVoxels;
      s.voxel_env = BuildEnvironment(scan, voxels, nullptr);
    }
    s.truth = {"scene", {}, std::make_shared<TriangleMesh>(scene.CombinedMesh()), nullptr, {}};
    s.truth_name = "the scene's true surfaces (" + std::to_string(s.truth.mesh->num_triangles()) + " triangles)";
    s.area = scene.processing.working_area;
  }
  return s;
}

std::unique_ptr<DistanceBackend> MakePair(const std::string& backend, double margin, const ObjectGeometry& a,
                                          const ObjectGeometry& b, const std::string& source) {
  BackendConfig config;
  config.backend = backend;
  config.margin = margin;
  config.source = source;
  auto out = CreateBackend(config);
  out->AddObject(a);
  out->AddObject(b);
  out->AddPair(0, 1);
  return out;
}

// The seeded poses of `validate`: seven in ten put the link's extreme point at −0.1 … 2·margin +
// 0.3 m from a random environment point, from above or the side; the rest anywhere in the
// working area (a real scan: around its cloud). On a scene, a pose whose link leaves the working
// area (where the environment is cropped away) is drawn again.
std::vector<Eigen::Isometry3d> MakePoses(const Setup& s, const PointCloud& env, int count, uint64_t seed, double margin) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<Eigen::Index> pick(0, env.points.cols() - 1);
  std::uniform_real_distribution<double> target(-0.1, 2.0 * margin + 0.3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  const Aabb around = s.real_scan ? Aabb::Of(env.points).Inflated(1.0) : s.area;
  std::vector<Eigen::Isometry3d> poses;
  auto inside = [&](const Eigen::Isometry3d& X) {
    for (Eigen::Index i = 0; i < s.sampled.cloud.points.cols(); ++i)
      if (!s.area.Contains(X * s.sampled.cloud.points.col(i).cast<double>())) return false;
    return true;
  };
  for (int q = 0, attempts = 0; q < count; ++attempts) {
    if (attempts > 1000 * count) throw ArgumentError("the link '" + s.link + "' does not fit in the working area");
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = Eigen::Quaterniond(Eigen::Vector4d(g(rng), g(rng), g(rng), g(rng)).normalized()).toRotationMatrix();
    if (q % 10 < 7) {
      const Eigen::Vector3d e = env.points.col(pick(rng)).cast<double>();
      Eigen::Vector3d n(g(rng), g(rng), std::abs(g(rng)));
      n.normalize();
      double support = 0;  // how far the rotated link reaches towards −n from its centroid
      for (Eigen::Index i = 0; i < s.sampled.cloud.points.cols(); ++i)
        support = std::max(support, -(X.linear() * (s.sampled.cloud.points.col(i).cast<double>() - s.centroid)).dot(n));
      X.translation() = e + n * (target(rng) + support) - X.linear() * s.centroid;
    } else {
      for (int i = 0; i < 3; ++i) X.translation()[i] = around.min[i] + (around.max[i] - around.min[i]) * u(rng);
    }
    if (!s.real_scan && !inside(X)) continue;
    poses.push_back(X);
    ++q;
  }
  return poses;
}

// The certificate covers a link in space the scanner observed: every sample inside the working
// area (outside it the environment is cropped away) and none in an unknown cell of the map
// (inside a solid, or in the shadow behind an obstacle). A real scan's truth is its own returns,
// so every pose is in its domain.
bool InObservedSpace(const Setup& s, const Eigen::Isometry3d& X_WA) {
  if (s.real_scan) return true;
  for (Eigen::Index i = 0; i < s.sampled.cloud.points.cols(); ++i) {
    const Eigen::Vector3d p_W = X_WA * s.sampled.cloud.points.col(i).cast<double>();
    if (!s.area.Contains(p_W)) return false;
    if (s.scan_env.octree && CellAt(*s.scan_env.octree, p_W) == CellState::kUnknown) return false;
  }
  return true;
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Truths {
  std::vector<double> clearance;  // m, per pose; 0 when the meshes touch or interpenetrate
  std::vector<bool> in_domain;
  std::vector<double> us;
};

Truths ComputeTruths(const Setup& s, const std::vector<Eigen::Isometry3d>& poses) {
  // The judge's margin: large enough that every pose gets its true distance.
  const ObjectGeometry link_mesh{s.link, {}, s.link_mesh, nullptr, {}};
  auto judge = MakePair("fcl", 1e3, link_mesh, s.truth, "judge");
  Truths t;
  for (const auto& X : poses) {
    PairResult r;
    const auto t0 = std::chrono::steady_clock::now();
    judge->ComputeDistance(0, X, Eigen::Isometry3d::Identity(), 1e3, &r);
    t.us.push_back(1e6 * Seconds(t0));
    if (!r.within_margin()) throw std::runtime_error("the judge (fcl) failed on a pose: " + std::string(ToString(r.status)));
    t.clearance.push_back(std::max(0.0, r.distance));
    t.in_domain.push_back(InObservedSpace(s, X));
  }
  return t;
}

// One representation measured against the truth over the same poses.
struct RowStats {
  std::string representation, backend;
  double bound = 0;  // m: the stated bound, d − truth ≤ bound
  double max_over = -std::numeric_limits<double>::infinity();  // max (d − truth)
  double max_abs = 0;
  std::size_t compared = 0, violations = 0, false_negatives = 0;
  std::vector<double> us;
  std::vector<double> slack;  // truth − (d − bound), within the margin
};

RowStats Measure(const std::string& representation, const std::string& backend, double bound, DistanceBackend* b,
                 const std::vector<Eigen::Isometry3d>& poses, const Truths& truth, double margin) {
  RowStats row{representation, backend, bound, -std::numeric_limits<double>::infinity(), 0, 0, 0, 0, {}, {}};
  for (std::size_t i = 0; i < poses.size(); ++i) {
    PairResult r;
    const auto t0 = std::chrono::steady_clock::now();
    b->ComputeDistance(0, poses[i], Eigen::Isometry3d::Identity(), margin, &r);
    row.us.push_back(1e6 * Seconds(t0));
    if (!truth.in_domain[i]) continue;
    const double t = truth.clearance[i];
    ApplyClearanceBound({bound, 0}, margin, &r);
    if (t < r.clearance_lower_bound_m - 1e-9) ++row.violations;
    if (r.within_margin()) {
      const double d = std::max(0.0, r.distance);
      row.max_over = std::max(row.max_over, d - t);
      row.max_abs = std::max(row.max_abs, std::abs(d - t));
      row.slack.push_back(t - r.clearance_lower_bound_m);
      ++row.compared;
    } else if (t < margin - bound) {
      ++row.false_negatives;  // the truth is nearer than the bound can excuse, and the backend saw nothing
    }
  }
  if (row.compared == 0) row.max_over = 0;
  return row;
}

std::string Fixed(double v, int digits = 4) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

}  // namespace

void RunCertify(const CertifyArgs& args) {
  const Setup s = MakeSetup(args, false);
  const EnvironmentModel& env = args.env_cloud == "voxels" && !s.real_scan ? s.voxel_env : s.scan_env;
  const ClearanceBound env_bound = env.bound.Total();
  const ClearanceBound bound{s.sampled.covering_radius_m + env_bound.radius_m, kTermCoveringA | env_bound.terms};
  const std::vector<Eigen::Isometry3d> poses = MakePoses(s, s.scan_env.cloud, args.poses, args.seed, args.margin);
  const Truths truth = ComputeTruths(s, poses);
  const ObjectGeometry link_cloud{s.link, s.sampled.cloud, nullptr, nullptr, {}};
  const ObjectGeometry env_object{"environment", env.cloud, nullptr, nullptr, env_bound};
  auto backend = MakePair(args.backend, args.margin, link_cloud, env_object, "--backend");

  std::size_t in_domain = 0, violations = 0, outside_violations = 0, within = 0;
  std::vector<double> slack;
  double worst_slack = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    PairResult r;
    backend->ComputeDistance(0, poses[i], Eigen::Isometry3d::Identity(), args.margin, &r);
    ApplyClearanceBound(bound, args.margin, &r);
    const bool violated = !(truth.clearance[i] >= r.clearance_lower_bound_m - 1e-9);
    if (!truth.in_domain[i]) {
      outside_violations += violated;
      continue;
    }
    ++in_domain;
    violations += violated;
    if (r.within_margin()) {
      ++within;
      slack.push_back(truth.clearance[i] - r.clearance_lower_bound_m);
      worst_slack = std::min(worst_slack, slack.back());
    }
  }
  const TimeStats t = Summarize(slack);
  if (args.json) {
    nlohmann::json j;
    j["link"] = s.link;
    j["truth"] = s.truth_name;
    j["backend"] = args.backend;
    j["environment_cloud"] = s.real_scan ? "file" : args.env_cloud;
    j["environment_points"] = env.cloud.size();
    j["covering_radius_m"] = s.sampled.covering_radius_m;
    j["environment_bound_m"] = env_bound.radius_m;
    j["environment_terms"] = {{"spacing_m", env.bound.spacing_m},
                              {"voxel_m", env.bound.voxel_m},
                              {"noise_m", env.bound.noise.term_m()},
                              {"noise_confidence", env.bound.noise.known() ? nlohmann::json(env.bound.noise.confidence()) : nlohmann::json(nullptr)}};
    j["bound_m"] = bound.radius_m;
    j["terms"] = ClearanceTermsToString(bound.terms);
    j["poses"] = poses.size();
    j["in_domain"] = in_domain;
    j["within_margin"] = within;
    j["violations"] = violations;
    j["outside_domain_violations"] = outside_violations;
    j["tightness_m"] = {{"median", t.median}, {"p99", t.p99}, {"max", t.max}, {"min", Number(worst_slack)}};
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << std::fixed << std::setprecision(4) << "certified clearance bound: link '" << s.link << "' ("
              << s.sampled.cloud.size() << " points, proven covering radius " << s.sampled.covering_radius_m << " m) vs "
              << env.cloud.size() << " environment points (bound " << env_bound.radius_m << " m: spacing "
              << env.bound.spacing_m << ", voxel " << env.bound.voxel_m << ", noise " << env.bound.noise.term_m();
    if (env.bound.noise.known())
      std::cout << " = " << env.bound.noise.sigmas << " sigma, confidence " << std::setprecision(5) << env.bound.noise.confidence()
                << std::setprecision(4);
    else
      std::cout << " (not stated)";
    std::cout << ")\n"
              << "terms " << ClearanceTermsToString(bound.terms) << ", total " << bound.radius_m << " m; backend " << args.backend
              << "; truth: " << s.truth_name << "\n"
              << poses.size() << " poses, " << in_domain << " with the link in observed space, " << within
              << " of them within the " << args.margin << " m margin\n"
              << "violations (truth < bound): " << violations << "\n"
              << "tightness truth - bound: median " << t.median << " m, p99 " << t.p99 << " m, max " << t.max
              << " m, min " << (std::isfinite(worst_slack) ? worst_slack : 0.0) << " m\n"
              << "outside the observed space (not certified: the link meets space the scanner never saw): "
              << poses.size() - in_domain << " poses, " << outside_violations << " with truth < bound\n";
  }
  if (violations > 0)
    throw std::runtime_error("certification failed: the true clearance was below the certified bound on " +
                             std::to_string(violations) + " poses");
}

void RunAccuracyReport(const CertifyArgs& args, const std::string& path) {
  if (!args.env_file.empty()) throw ArgumentError("--report compares with the scene's meshes: use --scene, not --env");
  const Setup s = MakeSetup(args, true);
  // The inputs are read: a report path naming one of them, a folder or a device, or one that cannot
  // be written, is refused before the measurements.
  if (path != "-") CheckOutputsWritable({path});
  const std::vector<Eigen::Isometry3d> poses = MakePoses(s, s.scan_env.cloud, args.poses, args.seed, args.margin);
  const Truths truth = ComputeTruths(s, poses);
  const double r_link = s.sampled.covering_radius_m;
  const ObjectGeometry link_cloud{s.link, s.sampled.cloud, nullptr, nullptr, {}};
  const ObjectGeometry link_mesh{s.link, {}, s.link_mesh, nullptr, {}};
  const ObjectGeometry scan_cloud{"scan", s.scan_env.cloud, nullptr, nullptr, {}};
  const ObjectGeometry voxel_cloud{"voxels", s.voxel_env.cloud, nullptr, nullptr, {}};
  const ObjectGeometry octree{"octomap", {}, nullptr, s.voxel_env.octree, {}};
  std::vector<RowStats> rows;
  {
    auto b = MakePair(args.backend, args.margin, link_cloud, scan_cloud, "--backend");
    rows.push_back(Measure("cloud vs cloud", args.backend, r_link + s.scan_env.bound.Total().radius_m, b.get(), poses, truth, args.margin));
  }
  {
    auto b = MakePair(args.backend, args.margin, link_cloud, voxel_cloud, "--backend");
    rows.push_back(Measure("cloud vs OctoMap voxels", args.backend, r_link + s.voxel_env.bound.Total().radius_m, b.get(), poses,
                           truth, args.margin));
  }
  {
    // FCL's boxes contain the returns, and the link is its mesh: only the noise separates the
    // measured distance from the truth in the dangerous direction.
    auto b = MakePair("fcl", args.margin, link_mesh, octree, "report");
    rows.push_back(Measure("mesh vs OctoMap", "fcl", s.voxel_env.bound.noise.term_m(), b.get(), poses, truth, args.margin));
  }
  {
    RowStats ref;
    ref.representation = "mesh vs mesh (the truth)";
    ref.backend = "fcl";
    ref.max_over = 0;
    ref.us = truth.us;
    for (std::size_t i = 0; i < poses.size(); ++i) ref.compared += truth.in_domain[i] && truth.clearance[i] <= args.margin;
    rows.push_back(ref);
  }
  std::size_t in_domain = 0;
  for (bool b : truth.in_domain) in_domain += b;

  std::ostringstream md;
  md << "# Accuracy per representation\n\n"
     << "Generated by `craneguard validate --report docs/accuracy.md` (defaults: link `" << s.link << "`, scene `"
     << std::filesystem::path(args.scene).filename().string() << "`, " << args.poses << " poses, seed " << args.seed << ", margin "
     << Fixed(args.margin, 2) << " m); `tests/tools/accuracy_report_test.cc` checks that this file matches what the command "
     << "prints, the time columns excepted.\n\n"
     << "The truth is the judge's: FCL between the link's mesh and " << s.truth_name << ". Poses: seven in ten put the link near "
     << "a scanned point (from 0.1 m inside to " << Fixed(2 * args.margin + 0.3, 1) << " m away), the rest anywhere in the "
     << "working area, every pose with the whole link inside the working area. Counted are the " << in_domain << " of " << poses.size() << " poses with the link in observed space (no sample in "
     << "an unknown map cell: inside a solid or in the shadow); the others meet space the scanner never saw, where no scan can certify anything.\n\n"
     << "- *max d − truth*: the most the representation over-states the clearance (the dangerous direction), within the margin.\n"
     << "- *stated bound*: what the representation says that can be; the certified lower bound is d − bound. Link: proven "
     << "covering radius " << Fixed(r_link) << " m; scan cloud: spacing " << Fixed(s.scan_env.bound.spacing_m) << " m + noise "
     << Fixed(s.scan_env.bound.noise.term_m()) << " m (4σ + half the range quantum); voxels: half-diagonal "
     << Fixed(s.voxel_env.bound.voxel_m) << " m + noise. FCL's boxes contain their returns, so mesh vs OctoMap needs only the "
     << "noise.\n"
     << "- *violations*: poses where the truth is below d − bound. *false negatives*: the truth is nearer than margin − bound "
     << "and the representation reports nothing within the margin.\n\n"
     << "| representation | backend | within margin | max d − truth (m) | max abs error (m) | stated bound (m) | violations | "
        "false negatives | median µs | p99 µs |\n"
     << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    const TimeStats t = Summarize(r.us);
    md << "| " << r.representation << " | " << r.backend << " | " << r.compared << " | " << Fixed(r.max_over) << " | "
       << Fixed(r.max_abs) << " | " << Fixed(r.bound) << " | " << r.violations << " | " << r.false_negatives << " | "
       << Fixed(t.median, 1) << " | " << Fixed(t.p99, 1) << " |\n";
  }
  if (path == "-") {
    std::cout << md.str();
    return;
  }
  // Atomically: a half-written table never replaces the committed one.
  WriteFileAtomically(path, [&](std::ostream& out) { out << md.str(); });
  std::cout << md.str();
}

}  // namespace craneguard::tools
