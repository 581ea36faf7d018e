#include "craneguard/sim/live_perception.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/environment/cloud_filters.h"
#include "craneguard/sim/judge.h"
#include "geometry/cloud_kd_tree.h"

namespace craneguard {
namespace {

double Degrees(const internal::YamlReader& r, const std::string& key, double fallback_rad, double lo_deg, double hi_deg) {
  return r.Double(key, fallback_rad * 180 / M_PI, lo_deg, hi_deg, "deg") * M_PI / 180;
}

SpinningLidarConfig ReadLidar(const internal::YamlReader& r) {
  SpinningLidarConfig c;
  c.beams = r.Int("beams", c.beams, 1, 256);
  if (r.Has("elevation_deg")) {
    const std::vector<double> e = r.Doubles("elevation_deg");
    if (e.size() != 2 || !(e[0] >= -90 && e[1] <= 90 && e[0] <= e[1]))
      throw LoadError(r.Where("elevation_deg"), "expected [lowest, highest] beam elevation within [-90, 90] deg, lowest first");
    c.elevation_min = e[0] * M_PI / 180;
    c.elevation_max = e[1] * M_PI / 180;
  }
  c.rotation_rate_hz = r.Double("rotation_rate_hz", c.rotation_rate_hz, 1, 50, "Hz");
  c.azimuth_step = Degrees(r, "azimuth_step_deg", c.azimuth_step, 0.01, 10);
  c.min_range = r.Double("min_range", c.min_range, 0, 100, "m");
  c.max_range = r.Double("max_range", c.max_range, 0.1, 1000, "m");
  if (!(c.max_range > c.min_range)) throw LoadError(r.Where("max_range"), "must exceed min_range");
  c.range_noise_sigma = r.Double("range_noise_sigma", c.range_noise_sigma, 0, 1, "m");
  c.range_resolution = r.Double("range_resolution", c.range_resolution, 0, 1, "m");
  c.dropout_probability = r.Double("dropout", c.dropout_probability, 0, 0.5);
  c.seed = static_cast<uint64_t>(r.Int("seed", static_cast<int>(c.seed), 0, 1 << 30));
  return c;
}

}  // namespace

void PerceptionParams::Validate(const std::string& where) const {
  auto check = [&where](const char* key, double v, double lo, double hi) {
    if (!(v >= lo && v <= hi))
      throw LoadError(where + ": perception." + key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                                                        std::to_string(v));
  };
  check("resolution", resolution, 0.02, 0.5);
  check("self_filter_padding", self_filter_padding, 0, 0.5);
  check("start_free", start_free, 0, 2);
  check("merge_period", merge_period, 0.01, 2);
  check("map_max_range", map_max_range, 1e-3, 200);
}

PerceptionParams LoadPerceptionParams(const std::string& yaml_file) {
  const auto root = internal::YamlReader::LoadFile(yaml_file);
  PerceptionParams p;
  if (!root.Has("perception")) return p;
  const auto r = root.Child("perception");
  r.CheckKeys({"resolution", "self_filter_padding", "start_free", "merge_period", "map_max_range", "no_return_as_free", "fixed_scanner",
               "scanners"});
  p.enabled = true;
  p.resolution = r.Double("resolution", p.resolution, 0.02, 0.5, "m");
  p.self_filter_padding = r.Double("self_filter_padding", p.self_filter_padding, 0, 0.5, "m");
  p.start_free = r.Double("start_free", p.start_free, 0, 2, "m");
  p.merge_period = r.Double("merge_period", p.merge_period, 0.01, 2, "s");
  p.map_max_range = r.Double("map_max_range", p.map_max_range, 1e-3, 200, "m");
  p.no_return_as_free = r.Bool("no_return_as_free", p.no_return_as_free);
  if (r.Has("fixed_scanner")) {
    const std::string mode = r.String("fixed_scanner");
    if (mode != "repeat" && mode != "once") throw LoadError(r.Where("fixed_scanner"), "expected 'repeat' or 'once', got '" + mode + "'");
    p.fixed_scanner_repeats = mode == "repeat";
  }
  if (r.Has("scanners")) {
    const auto list = r.Child("scanners");
    if (!list.IsSequence()) throw LoadError(list.Where(), "expected a list of scanners");
    if (list.size() > 16) throw LoadError(list.Where(), "at most 16 scanners");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const auto s = list[i];
      s.CheckKeys({"name", "link", "pose", "pattern", "beams", "elevation_deg", "rotation_rate_hz", "azimuth_step_deg", "min_range",
                   "max_range", "range_noise_sigma", "range_resolution", "dropout", "seed"});
      const std::string pattern = s.String("pattern", "spinning");
      if (pattern != "spinning") throw LoadError(s.Where("pattern"), "a crane-mounted scanner is 'spinning', got '" + pattern + "'");
      MountedLidar m;
      m.name = s.String("name", "lidar" + std::to_string(i));
      m.link = s.String("link");
      m.X_LS = s.Has("pose") ? s.Pose("pose") : Eigen::Isometry3d::Identity();
      m.lidar = ReadLidar(s);
      p.scanners.push_back(m);
    }
  }
  return p;
}

// One link's sampled cloud in its own frame with a k-d tree, for the self-filter.
struct LivePerception::CraneBody {
  int link = -1;
  Eigen::Matrix3Xf points_L;
  internal::CloudAdaptor adaptor{&points_L};
  internal::CloudKdTree tree{3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)};
  Eigen::Vector3d centre_L = Eigen::Vector3d::Zero();
  double radius = 0;  // bounding sphere of the points about centre_L
  double filter_radius = 0;  // covering radius + padding
  // Where the link stands now (PoseLinks): most returns are far from most links, and the sphere
  // test in W rejects them without transforming the point.
  Eigen::Isometry3d X_LW = Eigen::Isometry3d::Identity();
  Eigen::Vector3d centre_W = Eigen::Vector3d::Zero();
  explicit CraneBody(const Eigen::Matrix3Xf& p) : points_L(p) {}
};

LivePerception::LivePerception(const PerceptionParams& params, const RobotModel& model, const Scene& scene,
                               const std::vector<const LinkCloud*>& link_clouds, const std::vector<int>& start_free_links,
                               const Eigen::VectorXd& q0)
    : params_(params), model_(&model), space_(scene.processing.working_area, params.resolution), kin_(model), kin_t_(model) {
  std::vector<TriangleMesh> meshes;
  for (int l = 0; l < model.num_links(); ++l) {
    if (model.link(l).collision_mesh.empty()) continue;
    mesh_links_.push_back(l);
    meshes.push_back(model.link(l).collision_mesh);
  }
  movers_ = scene.moving;
  std::vector<TriangleMesh> mover_meshes;
  for (const MovingBody& b : movers_) mover_meshes.push_back(b.mesh_B);
  caster_ = std::make_unique<RayCaster>(scene.CombinedMesh(), meshes, mover_meshes);
  for (const LinkCloud* c : link_clouds) {
    if (!c || c->surface.cloud.empty()) continue;
    auto b = std::make_shared<CraneBody>(c->surface.cloud.points);
    b->tree.buildIndex();
    b->link = c->link;
    const Aabb box = Aabb::Of(b->points_L);
    b->centre_L = box.center();
    for (Eigen::Index i = 0; i < b->points_L.cols(); ++i)
      b->radius = std::max(b->radius, (b->points_L.col(i).cast<double>() - b->centre_L).norm());
    b->filter_radius = c->surface.covering_radius_m + params.self_filter_padding;
    bodies_.push_back(std::move(b));
  }
  for (const MountedLidar& m : params.scanners) {
    const int link = model.FindLink(m.link);
    if (link < 0) throw LoadError("perception.scanners." + m.name + ".link", "no link named '" + m.link + "' in the crane '" + model.name() + "'");
    lidars_.emplace_back(m.lidar);
    lidar_link_.push_back(link);
  }
  noise_.sigma_m = scene.scanner.range_noise_sigma;
  noise_.resolution_m = scene.scanner.range_resolution;
  for (const MountedLidar& m : params.scanners) {
    noise_.sigma_m = std::max(noise_.sigma_m, m.lidar.range_noise_sigma);
    noise_.resolution_m = std::max(noise_.resolution_m, m.lidar.range_resolution);
  }
  // The start: the site's declared-free space, the crane's own surroundings, the fixed scanner's
  // sweep with the crane standing in its beams, and one revolution of every lidar.
  for (const Aabb& box : scene.declared_free) space_.DeclareFree(box);
  CheckDeclaredFree(scene, "declared_free (scene '" + scene.file + "')");
  PoseLinks(q0);
  PoseMovers(0.0);
  if (params.start_free > 0) {
    for (const auto& b : bodies_) {
      if (std::find(start_free_links.begin(), start_free_links.end(), b->link) == start_free_links.end()) continue;
      const Eigen::Matrix3Xd p = kin_.X_WL[static_cast<std::size_t>(b->link)] * b->points_L.cast<double>();
      space_.DeclareFreeNear(p, params.start_free);
    }
    CheckDeclaredFree(scene, "perception.start_free");
  }
  const double no_return = params.no_return_as_free ? params.map_max_range : 0.0;
  space_.Insert(SelfFilter(SimulateScan(*caster_, scene.scanner)), params.map_max_range, no_return);
  for (std::size_t i = 0; i < lidars_.size(); ++i) {
    const double rev = 1.0 / lidars_[i].config().rotation_rate_hz;
    const Eigen::Isometry3d X_WS = kin_.X_WL[static_cast<std::size_t>(lidar_link_[i])] * params.scanners[i].X_LS;
    Scan s;
    SpinningLidar first(lidars_[i].config());
    first.Fire(0.0, rev, [&X_WS](double) { return X_WS; }, *caster_, &s);
    space_.Insert(SelfFilter(s), params.map_max_range, no_return);
  }
  if (params.fixed_scanner_repeats) {
    ScannerConfig sweeping = scene.scanner;
    sweeping.seed = scene.scanner.seed + 1;  // its later sweeps' noise is not the start sweep's again
    fixed_ = std::make_unique<TiltingScanner>(sweeping);
  }
  next_merge_t_ = params.merge_period;
  Rebuild();
  space_.RecordKindChanges();
  RecordHistory(0.0);
}

void LivePerception::RecordHistory(double t) {
  const Eigen::Vector3i dims = space_.dims();
  for (const CellKindChange& c : space_.TakeKindChanges()) {
    const uint64_t key = (static_cast<uint64_t>(c.cell.z()) * static_cast<uint64_t>(dims.y()) + static_cast<uint64_t>(c.cell.y())) *
                             static_cast<uint64_t>(dims.x()) + static_cast<uint64_t>(c.cell.x());
    if (const auto it = open_interval_.find(key); it != open_interval_.end()) {
      history_[it->second].to_s = t;
      open_interval_.erase(it);
    }
    const bool sparse = c.kind == CellKind::kFree || c.kind == CellKind::kDeclaredFree;
    if (c.kind == CellKind::kNone || (sparse && (c.cell.x() % 3 || c.cell.y() % 3 || c.cell.z() % 3))) continue;
    open_interval_[key] = history_.size();
    history_.push_back({c.centre_W, c.kind, t});
  }
}

// A simulation knows the true scene: what a scenario declares free must be free, or the run would
// trust a false statement. Every declared cell must lie clear of every object by more than the
// cell's half-diagonal (the whole cell is free).
void LivePerception::CheckDeclaredFree(const Scene& scene, const std::string& key) {
  const std::vector<Eigen::Vector3d> cells = space_.DeclaredFreeCentres();
  const double half = space_.cell_half_diagonal();
  for (const SceneObject& object : scene.objects) {
    const Aabb box = Aabb::Of(object.mesh_W.vertices.cast<float>()).Inflated(half);
    for (const Eigen::Vector3d& c : cells) {
      if (!box.Contains(c)) continue;
      const double d = Judge::SignedPointDistance(object.mesh_W, c);
      if (d > half) continue;
      std::ostringstream why;
      why << std::setprecision(3) << "declares free the cell at (" << c.x() << ", " << c.y() << ", " << c.z() << "), "
          << (d < 0 ? "inside" : "within " + std::to_string(d) + " m of") << " the scene's '" << object.name
          << "': what is declared free must be free (make it smaller, or the declared boxes clear of every object)";
      throw LoadError(key, why.str());
    }
  }
}

void LivePerception::PoseLinks(const Eigen::VectorXd& q) {
  ComputeForwardKinematics(*model_, q, &kin_);
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(mesh_links_.size());
  for (int l : mesh_links_) poses.push_back(kin_.X_WL[static_cast<std::size_t>(l)]);
  caster_->SetLinkPoses(poses);
  for (const auto& b : bodies_) {
    const Eigen::Isometry3d& X_WL = kin_.X_WL[static_cast<std::size_t>(b->link)];
    b->X_LW = X_WL.inverse();
    b->centre_W = X_WL * b->centre_L;
  }
}

void LivePerception::PoseMovers(double t) {
  if (movers_.empty()) return;
  std::vector<Eigen::Isometry3d> poses;
  std::vector<bool> present;
  for (const MovingBody& b : movers_) {
    poses.push_back(b.X_WB(t));
    present.push_back(b.PresentAt(t));
  }
  caster_->SetMoverPoses(poses, present);
}

bool LivePerception::OnCrane(const Eigen::Vector3d& p_W) const {
  for (const auto& b : bodies_) {
    const double reach = b->radius + b->filter_radius;
    if ((p_W - b->centre_W).squaredNorm() > reach * reach) continue;
    const Eigen::Vector3f q = (b->X_LW * p_W).cast<float>();
    unsigned index;
    float d_sq;
    b->tree.knnSearch(q.data(), 1, &index, &d_sq);
    if (d_sq <= static_cast<float>(b->filter_radius * b->filter_radius)) return true;
  }
  return false;
}

// The crane's own returns become beams known free up to short of the crane: the space between
// the scanner and the crane is observed free, the crane's surface is not an obstacle.
Scan LivePerception::SelfFilter(const Scan& scan) {
  Scan out;
  out.origins_W = scan.origins_W;
  out.encoder_angle = scan.encoder_angle;
  out.rays = scan.rays;
  out.range_noise = scan.range_noise;
  out.no_return_dir_W = scan.no_return_dir_W;
  out.no_return_line = scan.no_return_line;
  out.no_return_range_m.assign(out.no_return_dir_W.size(), std::numeric_limits<float>::infinity());
  double keep = 0;  // the largest removal radius: a removed return's beam is free up to it short
  for (const auto& b : bodies_) keep = std::max(keep, b->filter_radius);
  std::vector<float> xyz;
  xyz.reserve(3 * scan.points.size());
  for (Eigen::Index i = 0; i < scan.points.points.cols(); ++i) {
    const Eigen::Vector3d p = scan.points.PointInW(i);
    const int32_t line = scan.line[static_cast<std::size_t>(i)];
    ++stats_.returns;
    if (!OnCrane(p)) {
      xyz.insert(xyz.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
      out.line.push_back(line);
      continue;
    }
    ++stats_.self_filtered;
    const Eigen::Vector3d o = scan.origins_W[static_cast<std::size_t>(line)];
    const double range = (p - o).norm();
    if (range > keep && range > 0) {
      out.no_return_dir_W.push_back(((p - o) / range).cast<float>());
      out.no_return_line.push_back(line);
      out.no_return_range_m.push_back(static_cast<float>(range - keep));
    }
  }
  out.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  return out;
}

bool LivePerception::Advance(double t0, double t1, const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b) {
  if ((lidars_.empty() && !fixed_) || !(t1 > t0)) return false;
  // Occluders and the self-filter at the end of the interval (a control cycle: the links move
  // millimetres in it); each column's origin and direction from the mount's pose at its own time.
  PoseLinks(q_b);
  PoseMovers(t1);
  Scan fired;
  for (std::size_t i = 0; i < lidars_.size(); ++i) {
    const auto link = static_cast<std::size_t>(lidar_link_[i]);
    const Eigen::Isometry3d X_LS = params_.scanners[i].X_LS;
    lidars_[i].Fire(t0, t1, [&](double t) {
      const double s = std::clamp((t - t0) / (t1 - t0), 0.0, 1.0);
      ComputeForwardKinematics(*model_, (1 - s) * q_a + s * q_b, &kin_t_);
      return kin_t_.X_WL[link] * X_LS;
    }, *caster_, &fired);
  }
  if (fixed_) fixed_->Fire(t0, t1, *caster_, &fired);
  pending_.Append(SelfFilter(fired));
  if (t1 + 1e-9 < next_merge_t_) return false;
  next_merge_t_ += params_.merge_period * std::max(1.0, std::floor((t1 - next_merge_t_) / params_.merge_period + 1));
  const double start = SteadySeconds();
  const ObservedSpaceUpdate u = space_.Insert(pending_, params_.map_max_range, params_.no_return_as_free ? params_.map_max_range : 0.0, t1);
  stats_.beams_traced += u.beams;
  stats_.cells_crossed += u.cells_crossed;
  pending_ = Scan{};
  Rebuild();
  stats_.merge_seconds.push_back(SteadySeconds() - start);
  ++stats_.merges;
  RecordHistory(t1);  // the viewer's record, not part of the merge
  return true;
}

void LivePerception::Rebuild() {
  const uint64_t version = environment_.version;
  EnvironmentModel m;
  m.cloud = space_.EnvironmentCloud(&occupied_points_);
  m.point_seen_s = space_.EnvironmentSeenTimes();
  if (m.cloud.empty()) throw LoadError("perception", "the live map holds nothing the crane could touch (no free space observed or declared)");
  m.bounds = BoundsInW(m.cloud);
  m.mapped_volume_W = space_.area();
  m.bound.voxel_m = space_.cell_half_diagonal();
  m.bound.noise = noise_;
  m.unknown.frontier_cells = m.cloud.size() - occupied_points_;
  m.unknown.shadow_cells = m.unknown.frontier_cells;
  m.version = version + 1;
  m.built_at_s = SteadySeconds();
  environment_ = std::move(m);
  stats_.counts = space_.Counts();
}

}  // namespace craneguard
