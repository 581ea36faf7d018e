// CollisionService: loading the model, the environment and the worlds, starting the builder
// thread, and the state every reply carries (flags).

#include "collision_service_internal.h"

#include <algorithm>
#include <random>
#include <thread>

#include "craneguard/common/error.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard {

using protocol::Counter;

CollisionService::CollisionService(const ServerConfig& config, const Scene* scene) : config_(config) {
  model_ = std::make_shared<const RobotModel>(LoadUrdf(config_.scenario.model));
  CG_THROW_UNLESS(model_->num_positions() <= protocol::kMaxPositions,
                  config_.scenario.model + ": more joints than the protocol carries (" + std::to_string(protocol::kMaxPositions) + ")");
  const Scene loaded = scene ? *scene : LoadScene(config_.scenario.scene);
  environment_options_ = ScenarioEnvironmentOptions(config_.scenario, loaded);
  live_ = config_.scenario.perception.enabled;
  EnvironmentModel initial;
  if (live_) {
    // Nothing observed yet: the world starts with one point far outside the working area, and
    // every report says stale_environment until the first scan is merged.
    initial.cloud.points = (loaded.processing.working_area.max.array() + 1e3).cast<float>().matrix();
    initial.mapped_volume_W = loaded.processing.working_area;
  } else {
    initial = BuildScenarioEnvironment(config_.scenario, loaded);
  }
  start_time_ = SteadySeconds();
  live_environment_ = std::make_unique<LiveEnvironment>(std::move(initial), environment_options_);
  current_ = BuildWorldSet(live_environment_->Current());
  current_->version = next_version_++;
  current_->data_time = start_time_;
  const CollisionWorld& world = *current_->world;
  CG_THROW_UNLESS(world.pairs().size() <= static_cast<std::size_t>(protocol::kMaxPairs),
                  config_.file + ": more pairs than the protocol carries");
  for (int l = 0; l < model_->num_links(); ++l)
    if (const LinkCloud* c = world.link_cloud(l)) crane_clouds_.push_back(*c);
  link_box_L_.assign(static_cast<std::size_t>(model_->num_links()), Aabb{});
  for (const LinkCloud& c : crane_clouds_)
    link_box_L_[static_cast<std::size_t>(c.link)] = Aabb::Of(c.surface.cloud.points).Inflated(c.surface.covering_radius_m);
  for (const WatchedPair& p : world.pairs())
    if (p.link_b < 0 && std::find(watched_links_.begin(), watched_links_.end(), p.link_a) == watched_links_.end())
      watched_links_.push_back(p.link_a);
  if (live_) {
    const PerceptionParams& perception = config_.scenario.perception;
    std::vector<const LinkCloud*> clouds;
    for (const LinkCloud& c : crane_clouds_) clouds.push_back(&c);
    live_map_ = std::make_unique<LiveMap>(loaded.processing.working_area, perception.MapOptions(), clouds, PerceptionRangeNoise(perception, loaded));
    for (const Aabb& box : loaded.declared_free) live_map_->space().DeclareFree(box);
    if (config_.scenario.people.enabled) {
      separation_ = ScenarioSeparation(config_.scenario);
      separation_kept_ = true;
      people_template_ = std::make_unique<PeopleSeparation>(*model_, watched_links_, loaded.people_zones);
    }
  }

  // The names block of the status reply: backends, then pairs.
  auto add_name = [&](const std::string& n) {
    CG_THROW_UNLESS(names_size_ + n.size() + 1 <= names_.size(), config_.file + ": too many pair names for a status reply");
    std::copy(n.begin(), n.end(), names_.begin() + names_size_);
    names_size_ += static_cast<uint32_t>(n.size());
    names_[names_size_++] = '\0';
  };
  add_name(world.backend().name());
  add_name(current_->monitor ? current_->monitor->backend().name() : "");
  for (const auto& p : world.pairs()) add_name(p.name);

  q_ = Eigen::VectorXd::Zero(model_->num_positions());
  CG_THROW_UNLESS(!config_.clients.empty(), config_.file + ": no clients (server.clients): nobody could talk to the server");
  clients_.resize(config_.clients.size());
  for (const ClientConfig& c : config_.clients)
    if (c.key.demo)
      LogNow("client '%s' uses the DEMO key %s: anyone with craneguard's source can forge its datagrams; make your own keys "
             "(craneguard keygen) for a real crane", c.name.c_str(), c.key.file.c_str());
  q_lower_ = model_->lower_limits().array() - config_.limits.joint_limit_tolerance;
  q_upper_ = model_->upper_limits().array() + config_.limits.joint_limit_tolerance;
  disagreeing_.assign(world.pairs().size(), 0);
  for (UpdateBuffer* u : {&receiving_, &building_}) {
    u->received.assign(65536, 0);
    u->points.reserve(3 * config_.max_update_points);
    u->line.reserve(config_.max_update_points);
    u->origins_W.reserve(65536);
    u->line_kind.reserve(65536);
    u->q = q_;
  }
  std::random_device rd;
  session_ = static_cast<uint32_t>(rd()) | 1u;
  // The builder's kinematics are made here, not on its thread: a thread that starts late (a busy
  // machine) would otherwise allocate them while the service already answers its first cycles.
  auto kinematics = std::make_unique<KinematicsData>(*model_);
  builder_ = std::thread([this, k = std::move(kinematics)] { BuilderLoop(k.get()); });
}

CollisionService::~CollisionService() {
  builder_state_.store(kStop);
  builder_wake_.notify_one();
  if (builder_.joinable()) builder_.join();
  FlushLog();
  delete built_.exchange(nullptr);
  delete retired_.exchange(nullptr);
}

const CollisionWorld& CollisionService::world() const { return *current_->world; }
uint32_t CollisionService::environment_version() const { return current_->version; }
const EnvironmentModel& CollisionService::environment() const { return *current_->environment; }

uint32_t CollisionService::CurrentFlags(double now) const noexcept {
  uint32_t flags = 0;
  if (!have_joints_) flags |= protocol::kNoJoints;
  else if (joint_sample_age_ + (now - joint_received_at_) > config_.limits.joint_max_age) flags |= protocol::kStaleJoints;
  if (config_.limits.environment_max_age > 0 && now - current_->data_time > config_.limits.environment_max_age)
    flags |= protocol::kStaleEnvironment;
  if (live_ && current_->scans == 0) flags |= protocol::kStaleEnvironment;  // a live map nothing was merged into
  if (protective_stop_) flags |= protocol::kProtectiveStop;
  if (disagreeing_pairs_ > 0) flags |= protocol::kDisagreement;
  if (last_deadline_missed_) flags |= protocol::kDeadlineMissed;
  return flags;
}

}  // namespace craneguard
