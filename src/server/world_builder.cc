// CollisionService: the builder thread. Merges each completed update into the environment (or
// the live map), builds the next world set while queries go on, and hands it to the service
// thread, which adopts it between two requests.

#include "collision_service_internal.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"

namespace craneguard {

using internal::SecondsSince;

std::unique_ptr<CollisionService::WorldSet> CollisionService::BuildWorldSet(std::shared_ptr<const EnvironmentModel> environment) const {
  auto set = std::make_unique<WorldSet>();
  const ObjectGeometry geometry = EnvironmentGeometry(*environment);
  set->world = std::make_unique<CollisionWorld>(*model_, config_.scenario.collision, geometry, CreateBackend(config_.scenario.distance));
  set->world->SetMappedVolume(environment->mapped_volume_W);
  if (config_.monitor.enabled) {
    set->monitor = std::make_unique<CollisionWorld>(*model_, config_.scenario.collision, geometry, CreateBackend(config_.monitor.distance));
    set->monitor->SetMappedVolume(environment->mapped_volume_W);
  }
  set->environment = std::move(environment);
  return set;
}

void CollisionService::AdoptBuiltWorld() noexcept {
  if (built_.load(std::memory_order_acquire) == nullptr) return;
  WorldSet* fresh = built_.exchange(nullptr, std::memory_order_acq_rel);
  if (!fresh) return;
  WorldSet* old = current_.release();
  current_.reset(fresh);
  std::fill(disagreeing_.begin(), disagreeing_.end(), 0);
  disagreeing_pairs_ = 0;
  // The builder thread frees the old world, so the service thread does not pay for it.
  delete retired_.exchange(old);
  builder_wake_.notify_one();
}

void CollisionService::BuilderLoop(KinematicsData* kinematics_data) {
  KinematicsData& kinematics = *kinematics_data;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(builder_mutex_);
      builder_wake_.wait_for(lock, std::chrono::milliseconds(20),
                             [&] { return builder_state_.load() != kIdle || retired_.load() != nullptr; });
    }
    if (WorldSet* old = retired_.exchange(nullptr)) {
      // With a live map the next version's world is this one with the new environment (its
      // crane's clouds are kept: sampling them again would take longer than the merge).
      if (live_ && !spare_) spare_.reset(old);
      else delete old;
    }
    FlushLog();
    const int state = builder_state_.load();
    if (state == kStop) return;
    if (state != kPending) continue;
    builder_state_.store(kBuilding);
    const auto t0 = std::chrono::steady_clock::now();
    try {
      if (live_) {
        MergeIntoLiveMap(&kinematics);
      } else {
      Scan scan = BuiltScan(false);
      // The crane as it stood when the scan arrived, so its own returns are filtered out.
      PointCloud crane_W;
      if (ComputeForwardKinematics(*model_, building_.q, &kinematics) == KinematicsStatus::kOk) {
        std::size_t total = 0;
        for (const auto& c : crane_clouds_) total += c.surface.cloud.size();
        crane_W.points.resize(3, static_cast<Eigen::Index>(total));
        Eigen::Index k = 0;
        for (const auto& c : crane_clouds_) {
          const Eigen::Isometry3f X_WL = kinematics.X_WL[static_cast<std::size_t>(c.link)].cast<float>();
          for (Eigen::Index i = 0; i < c.surface.cloud.points.cols(); ++i) crane_W.points.col(k++) = X_WL * c.surface.cloud.points.col(i);
        }
      }
      // The new environment is checked before it replaces the live one: empty or larger than
      // server.max_environment_points, the update is rejected and the environment stays.
      const std::shared_ptr<const EnvironmentModel> previous = live_environment_->Current();
      auto check = [&](const EnvironmentModel& e) {
        if (e.cloud.empty()) throw LoadError("environment update", "the new environment has no points in the working area");
        if (e.cloud.size() > config_.max_environment_points)
          throw LoadError("environment update", "the new environment would have " + std::to_string(e.cloud.size()) +
                                                    " points, more than server.max_environment_points (" +
                                                    std::to_string(config_.max_environment_points) + ")");
      };
      if (building_.mode == protocol::ChunkMode::kReplace) {
        EnvironmentModel replaced = BuildEnvironment(scan, environment_options_, &crane_W);
        check(replaced);
        live_environment_ = std::make_unique<LiveEnvironment>(std::move(replaced), environment_options_);
      } else {
        live_environment_->Merge(scan, &crane_W);
        try {
          check(*live_environment_->Current());
        } catch (...) {
          live_environment_ = std::make_unique<LiveEnvironment>(EnvironmentModel(*previous), environment_options_);
          throw;
        }
      }
      const auto environment = live_environment_->Current();
      auto set = BuildWorldSet(environment);
      set->version = next_version_++;
      set->data_time = building_.completed_at;
      const std::size_t points = environment->cloud.size();
      delete built_.exchange(set.release(), std::memory_order_acq_rel);  // an unadopted older one is dropped
      environment_updates_.fetch_add(1);
      LogNow("environment update %u (%s, %zu scan points) built in %.3f s: %zu environment points", building_.update_id,
          building_.mode == protocol::ChunkMode::kReplace ? "replace" : "merge", building_.points.size() / 3, SecondsSince(t0), points);
      }
    } catch (const std::exception& e) {
      LogNow("environment update %u rejected: %s", building_.update_id, e.what());
    }
    int expected = kBuilding;
    builder_state_.compare_exchange_strong(expected, kIdle);
  }
}

Scan CollisionService::BuiltScan(bool free_beams) const {
  Scan scan;
  std::vector<float> xyz;
  xyz.reserve(building_.points.size());
  for (std::size_t i = 0; i < building_.line.size(); ++i) {
    const int32_t line = building_.line[i];
    const Eigen::Vector3f p(building_.points[3 * i], building_.points[3 * i + 1], building_.points[3 * i + 2]);
    if (building_.line_kind[static_cast<std::size_t>(line)] == static_cast<uint8_t>(protocol::ChunkKind::kReturns)) {
      xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
      scan.line.push_back(line);
      continue;
    }
    if (!free_beams) continue;  // the ends of beams that met nothing are no obstacle
    const Eigen::Vector3d d = p.cast<double>() - building_.origins_W[static_cast<std::size_t>(line)];
    const double range = d.norm();
    if (!(range > 0)) continue;
    scan.no_return_dir_W.push_back((d / range).cast<float>());
    scan.no_return_line.push_back(line);
    scan.no_return_range_m.push_back(static_cast<float>(range));
  }
  scan.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  scan.origins_W = building_.origins_W;
  scan.encoder_angle.assign(scan.origins_W.size(), 0.0);
  scan.rays = scan.points.size() + scan.no_return_dir_W.size();
  return scan;
}

void CollisionService::MergeIntoLiveMap(KinematicsData* kinematics) {
  const auto t0 = std::chrono::steady_clock::now();
  // Without the crane's pose its own returns would be taken for obstacles and, at the first
  // update, free space declared around a crane that is not there.
  if (!building_.q_known)
    throw LoadError("environment update", "no joint state had arrived: the crane's own returns cannot be filtered out (send joints first)");
  if (ComputeForwardKinematics(*model_, building_.q, kinematics) != KinematicsStatus::kOk)
    throw LoadError("environment update", "the crane's joints at the update could not be posed, so its own returns cannot be filtered");
  live_map_->PoseCrane(kinematics->X_WL);
  // The site's start check: the crane stood in clear space when the first scan arrived (its
  // links' insides are never observed, nor the space they shade right around them).
  if (live_scans_ == 0) live_map_->DeclareFreeAroundCrane(watched_links_, config_.scenario.perception.start_free);
  const Scan filtered = live_map_->SelfFilter(BuiltScan(true));
  const double captured = std::isfinite(building_.captured_at) ? building_.captured_at : building_.completed_at;
  const ObservedSpaceUpdate u = live_map_->Merge(filtered, captured - start_time_);
  const EnvironmentModel& e = live_map_->environment();
  if (e.cloud.size() > config_.max_environment_points)
    throw LoadError("environment update", "the live map would give " + std::to_string(e.cloud.size()) +
                                              " environment points, more than server.max_environment_points (" +
                                              std::to_string(config_.max_environment_points) + "): coarsen perception.resolution or raise the limit");
  ++live_scans_;
  std::unique_ptr<WorldSet> set;
  auto environment = std::make_shared<const EnvironmentModel>(e);
  if (spare_) {
    set = std::move(spare_);
    const ObjectGeometry geometry = EnvironmentGeometry(*environment);
    set->world->ReplaceEnvironment(geometry);
    set->world->SetMappedVolume(environment->mapped_volume_W);
    if (set->monitor) {
      set->monitor->ReplaceEnvironment(geometry);
      set->monitor->SetMappedVolume(environment->mapped_volume_W);
    }
    set->environment = std::move(environment);
  } else {
    set = BuildWorldSet(std::move(environment));
  }
  set->version = next_version_++;
  set->data_time = captured;
  set->scans = live_scans_;
  set->observed = live_map_->space().Observations();
  if (people_template_) {
    set->people = std::make_unique<PeopleSeparation>(*people_template_);
    set->people->SetFromMap(live_map_->space(), config_.scenario.people);
  }
  const std::size_t arrived = set->people ? set->people->arrived() : 0;
  delete built_.exchange(set.release(), std::memory_order_acq_rel);  // an unadopted older one is dropped
  environment_updates_.fetch_add(1);
  LogNow("environment update %u (live map, %zu beams, %zu cells changed) merged in %.3f s: %zu occupied and %zu unobserved-frontier points, %zu arrived cells",
         building_.update_id, u.beams, u.changed, SecondsSince(t0), live_map_->occupied_points(), e.cloud.size() - live_map_->occupied_points(), arrived);
}

}  // namespace craneguard
