#include "craneguard/sim/live_perception.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/environment/cloud_filters.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/judge.h"
#include "geometry/cloud_kd_tree.h"

namespace craneguard {
namespace {

// Rays a second one crane-mounted lidar may cast: above the densest real spinning lidars (128
// beams × 2048 firings × 20 Hz is 5.2·10⁶).
constexpr double kMaxLidarRaysPerSecond = 1e7;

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
  // Each key within its range, together they could still ask for 256 beams every 0.01° at 50 Hz:
  // 460 million rays a second, a run that never got past its first merge.
  const double rays_per_s = c.beams * (2 * M_PI / c.azimuth_step) * c.rotation_rate_hz;
  if (rays_per_s > kMaxLidarRaysPerSecond) {
    std::ostringstream what;
    what << "beams × 360° / azimuth_step_deg × rotation_rate_hz is " << std::scientific << std::setprecision(3) << rays_per_s
         << " rays a second, more than " << kMaxLidarRaysPerSecond << " (fewer beams, a coarser azimuth_step_deg or a lower rotation_rate_hz)";
    throw LoadError(r.Where(), what.str());
  }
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

LiveMapOptions PerceptionParams::MapOptions() const {
  LiveMapOptions o;
  o.resolution = resolution;
  o.self_filter_padding = self_filter_padding;
  o.map_max_range = map_max_range;
  o.no_return_as_free = no_return_as_free;
  return o;
}

RangeNoise PerceptionRangeNoise(const PerceptionParams& params, const Scene& scene) {
  RangeNoise noise;
  noise.sigma_m = scene.scanner.range_noise_sigma;
  noise.resolution_m = scene.scanner.range_resolution;
  for (const MountedLidar& m : params.scanners) {
    noise.sigma_m = std::max(noise.sigma_m, m.lidar.range_noise_sigma);
    noise.resolution_m = std::max(noise.resolution_m, m.lidar.range_resolution);
  }
  return noise;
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
      // On its link as a URDF's origins are: a sensor 1e300 m off aborted the ray caster.
      if (!(m.X_LS.translation().cwiseAbs().maxCoeff() <= kMaxModelLength_m))
        throw LoadError(s.Where("pose"), "the scanner must sit within " + std::to_string(static_cast<int>(kMaxModelLength_m)) +
                                             " m of its link's origin");
      m.lidar = ReadLidar(s);
      for (const MountedLidar& other : p.scanners)
        if (other.name == m.name) throw LoadError(s.Where("name"), "a second scanner named '" + m.name + "'");
      p.scanners.push_back(m);
    }
  }
  return p;
}

LivePerception::LivePerception(const PerceptionParams& params, const RobotModel& model, const Scene& scene,
                               const std::vector<const LinkCloud*>& link_clouds, const std::vector<int>& start_free_links,
                               const Eigen::VectorXd& q0, bool keep_raw_batches, bool keep_history)
    : params_(params), model_(&model), kin_(model), kin_t_(model), keep_raw_(keep_raw_batches), keep_history_(keep_history) {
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
  for (const MountedLidar& m : params.scanners) {
    const int link = model.FindLink(m.link);
    if (link < 0) throw LoadError("perception.scanners." + m.name + ".link", "no link named '" + m.link + "' in the crane '" + model.name() + "'");
    lidars_.emplace_back(m.lidar);
    lidar_link_.push_back(link);
  }
  map_ = std::make_unique<LiveMap>(scene.processing.working_area, params.MapOptions(), link_clouds, PerceptionRangeNoise(params, scene));
  // The start: the site's declared-free space, the crane's own surroundings, the fixed scanner's
  // sweep with the crane standing in its beams, and one revolution of every lidar.
  for (const Aabb& box : scene.declared_free) map_->space().DeclareFree(box);
  CheckDeclaredFree(scene, "declared_free (scene '" + scene.file + "')");
  PoseLinks(q0);
  PoseMovers(0.0);
  if (params.start_free > 0) {
    // An empty list would mean every link: the base and column stand on the ground.
    if (!start_free_links.empty()) map_->DeclareFreeAroundCrane(start_free_links, params.start_free);
    CheckDeclaredFree(scene, "perception.start_free");
  }
  const double no_return = params.no_return_as_free ? params.map_max_range : 0.0;
  const Scan start_sweep = SimulateScan(*caster_, scene.scanner);
  if (keep_raw_) raw_batches_.push_back(start_sweep);
  map_->space().Insert(map_->SelfFilter(start_sweep), params.map_max_range, no_return);
  for (std::size_t i = 0; i < lidars_.size(); ++i) {
    const double rev = 1.0 / lidars_[i].config().rotation_rate_hz;
    const Eigen::Isometry3d X_WS = kin_.X_WL[static_cast<std::size_t>(lidar_link_[i])] * params.scanners[i].X_LS;
    Scan s;
    SpinningLidar first(lidars_[i].config());
    first.Fire(0.0, rev, [&X_WS](double) { return X_WS; }, *caster_, &s);
    if (keep_raw_) raw_batches_.push_back(s);
    map_->space().Insert(map_->SelfFilter(s), params.map_max_range, no_return);
  }
  if (params.fixed_scanner_repeats) {
    ScannerConfig sweeping = scene.scanner;
    sweeping.seed = scene.scanner.seed + 1;  // its later sweeps' noise is not the start sweep's again
    fixed_ = std::make_unique<TiltingScanner>(sweeping);
  }
  next_merge_t_ = params.merge_period;
  Rebuild();
  if (keep_history_) {
    map_->space().RecordKindChanges();
    RecordHistory(0.0);
  }
}

void LivePerception::RecordHistory(double t) {
  const Eigen::Vector3i dims = map_->space().dims();
  for (const CellKindChange& c : map_->space().TakeKindChanges()) {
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
  const std::vector<Eigen::Vector3d> cells = map_->space().DeclaredFreeCentres();
  const double half = map_->space().cell_half_diagonal();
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
  map_->PoseCrane(kin_.X_WL);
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
  pending_.Append(map_->SelfFilter(fired));
  if (keep_raw_) raw_pending_.Append(fired);
  if (t1 + 1e-9 < next_merge_t_) return false;
  next_merge_t_ += params_.merge_period * std::max(1.0, std::floor((t1 - next_merge_t_) / params_.merge_period + 1));
  const double start = SteadySeconds();
  const ObservedSpaceUpdate u = map_->space().Insert(pending_, params_.map_max_range, params_.no_return_as_free ? params_.map_max_range : 0.0, t1);
  stats_.beams_traced += u.beams;
  stats_.cells_crossed += u.cells_crossed;
  pending_ = Scan{};
  Rebuild();
  if (keep_raw_) {
    raw_batches_.assign(1, std::move(raw_pending_));
    raw_pending_ = Scan{};
    raw_batch_time_ = t1;
  }
  stats_.merge_seconds.push_back(SteadySeconds() - start);
  ++stats_.merges;
  if (keep_history_) RecordHistory(t1);  // the viewer's record, not part of the merge
  return true;
}

void LivePerception::Rebuild() {
  map_->Rebuild();
  stats_.counts = map_->space().Counts();
  stats_.returns = map_->counts().returns;
  stats_.self_filtered = map_->counts().self_filtered;
}

}  // namespace craneguard
