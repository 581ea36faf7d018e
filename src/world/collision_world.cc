#include "craneguard/world/collision_world.h"

#include <cmath>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/world/mapped_volume.h"

namespace craneguard {
namespace {
}  // namespace

CollisionRules LoadCollisionRules(const std::string& yaml_file, const std::string& section) {
  const auto root = internal::YamlReader::LoadFile(yaml_file);
  CollisionRules rules;
  if (!root.Has(section)) return rules;
  const auto r = root.Child(section);
  r.CheckKeys({"environment_links", "self_collision", "allowed", "environment_margin", "self_margin", "pair_margins",
               "points_per_link", "seed"});
  if (r.Has("environment_links")) {
    const auto list = r.Child("environment_links");
    if (!list.IsSequence()) throw LoadError(list.Where(), "expected a list of link names");
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (!list[i].node().IsScalar()) throw LoadError(list[i].Where(), "expected a link name");
      rules.environment_links.push_back(list[i].node().as<std::string>());
    }
  }
  rules.self_collision = r.Bool("self_collision", rules.self_collision);
  if (r.Has("allowed")) {
    const auto list = r.Child("allowed");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const auto p = list[i];
      if (!p.IsSequence() || p.size() != 2 || !p.node()[0].IsScalar() || !p.node()[1].IsScalar())
        throw LoadError(p.Where(), "expected a pair of link names [a, b]");
      rules.allowed.emplace_back(p.node()[0].as<std::string>(), p.node()[1].as<std::string>());
    }
  }
  auto margin = [&](const std::string& key, double fallback) {
    const double m = r.Double(key, fallback, 0.0, kMaxMargin, "m");
    if (!(m > 0)) throw LoadError(r.Where(key), "must be > 0 m, got " + std::to_string(m));
    return m;
  };
  rules.environment_margin = margin("environment_margin", rules.environment_margin);
  rules.self_margin = margin("self_margin", rules.self_margin);
  if (r.Has("pair_margins")) {
    const auto m = r.Child("pair_margins");
    for (const auto& key : m.Keys()) {
      const double v = m.Double(key, 0.0, 0.0, kMaxMargin, "m");
      if (!(v > 0)) throw LoadError(m.Where(key), "must be > 0 m");
      rules.pair_margins.emplace_back(key, v);
    }
  }
  rules.points_per_link = r.Int("points_per_link", rules.points_per_link, 1, kMaxSamplePoints);
  rules.seed = static_cast<uint64_t>(r.Int("seed", 1));
  return rules;
}

bool AreAdjacent(const RobotModel& model, int a, int b) {
  // Walk up from each link through geometry-less links to its first ancestor with geometry.
  auto effective_parent = [&](int l) {
    int p = l;
    do {
      const int j = model.link(p).parent_joint;
      if (j < 0) return -1;
      p = model.joint(j).parent_link;
    } while (model.link(p).collision_mesh.empty());
    return p;
  };
  return effective_parent(a) == b || effective_parent(b) == a;
}

CollisionWorld::CollisionWorld(const RobotModel& model, const CollisionRules& rules, const ObjectGeometry& environment,
                               std::unique_ptr<DistanceBackend> backend)
    : model_(&model), backend_(std::move(backend)), kinematics_(model) {
  CG_THROW_UNLESS(backend_ != nullptr, "no backend");
  SamplerOptions sampling;
  sampling.num_points = rules.points_per_link;
  sampling.seed = rules.seed;
  clouds_ = SampleRobot(model, sampling);
  object_of_link_.assign(static_cast<std::size_t>(model.num_links()), -1);
  for (const auto& c : clouds_) {
    ObjectGeometry g{c.link_name, c.surface.cloud, std::make_shared<TriangleMesh>(model.link(c.link).collision_mesh), nullptr,
                     {c.surface.covering_radius_m, kTermCoveringA}};
    object_of_link_[static_cast<std::size_t>(c.link)] = backend_->AddObject(g);
  }
  if (environment.points.empty() && !environment.octree && !environment.mesh)
    throw ArgumentError("the environment '" + environment.name + "' is empty");
  environment_object_ = backend_->AddObject(environment);
  X_WE_ = environment.points.X_W_local;  // a georeferenced cloud's local origin
  spheres_.resize(static_cast<std::size_t>(model.num_links()));
  for (const auto& c : clouds_) {
    LinkSphere& s = spheres_[static_cast<std::size_t>(c.link)];
    s.cloud = &c;
    if (c.surface.cloud.empty()) continue;
    const Aabb box = Aabb::Of(c.surface.cloud.points);
    s.c_L = box.center();
    s.r = box.half_size().norm();
  }

  auto find = [&](const std::string& name) {
    const int l = model.FindLink(name);
    if (l < 0) throw LoadError("collision rules", "no link named '" + name + "' in robot '" + model.name() + "'");
    if (object_of_link_[static_cast<std::size_t>(l)] < 0) throw LoadError("collision rules", "link '" + name + "' has no geometry");
    return l;
  };
  auto margin_of = [&](const std::string& pair_name, double fallback) {
    for (const auto& [n, m] : rules.pair_margins)
      if (n == pair_name) return m;
    return fallback;
  };
  auto covering_of = [&](int link) {
    for (const auto& c : clouds_)
      if (c.link == link) return c.surface.covering_radius_m;
    return 0.0;
  };
  auto add = [&](int a, int b) {
    WatchedPair p;
    p.link_a = a;
    p.link_b = b;
    p.name = model.link(a).name + "/" + (b < 0 ? std::string("environment") : model.link(b).name);
    p.margin = margin_of(p.name, b < 0 ? rules.environment_margin : rules.self_margin);
    // d − r_A − r_B: each side's true surface is within its radius of the geometry measured.
    p.bound.radius_m = covering_of(a);
    p.bound.terms = kTermCoveringA;
    if (b < 0) {
      p.bound.radius_m += environment.bound.radius_m;
      p.bound.terms |= environment.bound.terms;
    } else {
      p.bound.radius_m += covering_of(b);
      p.bound.terms |= kTermCoveringB;
    }
    const ObjectId ob = b < 0 ? environment_object_ : object_of_link_[static_cast<std::size_t>(b)];
    backend_pair_.push_back(backend_->AddPair(object_of_link_[static_cast<std::size_t>(a)], ob));
    pairs_.push_back(p);
  };
  for (const auto& [n, m] : rules.pair_margins) {
    const auto slash = n.find('/');
    if (slash == std::string::npos) throw LoadError("collision rules", "pair margin '" + n + "' must be 'a/b'");
    find(n.substr(0, slash));
    if (n.substr(slash + 1) != "environment") find(n.substr(slash + 1));
  }
  if (rules.environment_links.empty()) {
    for (const auto& c : clouds_)
      if (c.link != model.root_link()) add(c.link, -1);
  } else {
    for (const auto& name : rules.environment_links) add(find(name), -1);
  }
  if (rules.self_collision) {
    std::vector<std::pair<int, int>> allowed;
    for (const auto& [x, y] : rules.allowed) allowed.emplace_back(find(x), find(y));
    for (std::size_t i = 0; i < clouds_.size(); ++i) {
      for (std::size_t k = 0; k < i; ++k) {
        // A is the link farther from the root, the one the controller moves away.
        const int a = clouds_[i].link, b = clouds_[k].link;
        if (AreAdjacent(model, a, b)) continue;
        bool skip = false;
        for (const auto& [x, y] : allowed) skip = skip || (x == a && y == b) || (x == b && y == a);
        // Links on the same rigid body (no movable joint between them) never move apart.
        const auto& ca = model.movable_chain(a);
        const auto& cb = model.movable_chain(b);
        if (ca == cb) skip = true;
        if (!skip) add(a, b);
      }
    }
  }
  results_.resize(pairs_.size());
}

void CollisionWorld::ReplaceEnvironment(const ObjectGeometry& environment) {
  backend_->UpdateObject(environment_object_, environment);
  X_WE_ = environment.points.X_W_local;
  for (auto& p : pairs_) {
    if (p.link_b >= 0) continue;
    const LinkCloud* c = link_cloud(p.link_a);
    p.bound.radius_m = (c ? c->surface.covering_radius_m : 0.0) + environment.bound.radius_m;
    p.bound.terms = kTermCoveringA | environment.bound.terms;
  }
}

void CollisionWorld::SetMappedVolume(const Aabb& box_W) {
  if (box_W.min.hasNaN() || box_W.max.hasNaN()) throw ArgumentError("the mapped volume has a NaN bound");
  mapped_volume_W_ = box_W;
}

const LinkCloud* CollisionWorld::link_cloud(int link) const {
  for (const auto& c : clouds_)
    if (c.link == link) return &c;
  return nullptr;
}

WorldStatus CollisionWorld::Update(const Eigen::Ref<const Eigen::VectorXd>& q) noexcept { return UpdateSubset(q, 0, 1); }

WorldStatus CollisionWorld::UpdateSubset(const Eigen::Ref<const Eigen::VectorXd>& q, int offset, int stride) noexcept {
  if (stride < 1) stride = 1;
  if (ComputeForwardKinematics(*model_, q, &kinematics_) != KinematicsStatus::kOk) {
    for (std::size_t i = 0; i < results_.size(); ++i) {
      results_[i] = PairResult{};
      results_[i].status = DistanceStatus::kInvalidInput;
      results_[i].clearance_terms = pairs_[i].bound.terms;
    }
    return WorldStatus::kBadJointVector;
  }
  WorldStatus status = WorldStatus::kOk;
  for (std::size_t i = static_cast<std::size_t>(std::max(offset, 0)); i < pairs_.size(); i += static_cast<std::size_t>(stride)) {
    const WatchedPair& p = pairs_[i];
    const Eigen::Isometry3d& X_WA = kinematics_.X_WL[static_cast<std::size_t>(p.link_a)];
    const Eigen::Isometry3d& X_WB = p.link_b < 0 ? X_WE_ : kinematics_.X_WL[static_cast<std::size_t>(p.link_b)];
    backend_->ComputeDistance(backend_pair_[i], X_WA, X_WB, p.margin, &results_[i]);
    ApplyClearanceBound(p.bound, p.margin, &results_[i]);
    if (p.link_b < 0 && !mapped_volume_W_.empty()) ApplyMappedBoundary(i);
    if (results_[i].status == DistanceStatus::kError || results_[i].status == DistanceStatus::kInvalidInput)
      status = WorldStatus::kBackendError;
    else if (results_[i].status == DistanceStatus::kBudgetExhausted && status == WorldStatus::kOk)
      status = WorldStatus::kBudgetExhausted;
  }
  return status;
}

void CollisionWorld::ApplyMappedBoundary(std::size_t i) noexcept {
  PairResult& r = results_[i];
  if (r.status != DistanceStatus::kWithinMargin && r.status != DistanceStatus::kBeyondMargin &&
      r.status != DistanceStatus::kBudgetExhausted)
    return;  // nothing computed: the pair is untrusted already
  const WatchedPair& p = pairs_[i];
  const LinkSphere& s = spheres_[static_cast<std::size_t>(p.link_a)];
  if (!s.cloud) return;
  const double covering = s.cloud->surface.covering_radius_m;
  const Eigen::Isometry3d& X_WA = kinematics_.X_WL[static_cast<std::size_t>(p.link_a)];
  // The wall wins where its certified clearance (signed − covering) is below the backend's
  // (which also subtracts the environment's own bound), and only within the margin.
  const double wins_below = std::min(r.clearance_lower_bound_m + covering, p.margin);
  BoundaryApproach b;
  if (!NearestBoundaryApproach(s.cloud->surface.cloud.points, X_WA, s.c_L, s.r, mapped_volume_W_, wins_below, &b)) return;
  if (r.status == DistanceStatus::kBudgetExhausted) {
    // Keep the status (the caller slows down for it) but never a bound above the wall's.
    r.clearance_lower_bound_m = b.signed_distance - covering;
    r.clearance_terms |= kTermMappedBoundary;
    return;
  }
  r.status = DistanceStatus::kWithinMargin;
  r.distance = std::max(b.signed_distance, 0.0);  // distances are ≥ 0; the bound below keeps the sign
  r.p_WCa = b.p_WCa;
  r.p_WCb = b.p_WCb;
  r.p_ACa = s.cloud->surface.cloud.points.col(b.index).cast<double>();
  r.p_BCb = X_WE_.inverse() * b.p_WCb;
  r.nhat_BA_W = b.nhat_W;
  r.index_a = b.index;
  r.index_b = -1;
  // The wall is exact: only A's sampling stands between the points and the link's surface.
  r.clearance_lower_bound_m = b.signed_distance - covering;
  r.clearance_terms = kTermCoveringA | kTermMappedBoundary;
}

double MinDistanceWithinMargin(const std::vector<PairResult>& results) noexcept {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& r : results)
    if (r.within_margin()) d = std::min(d, r.distance);
  return d;
}

double CollisionWorld::MinDistance() const noexcept { return MinDistanceWithinMargin(results_); }

double MinClearanceLowerBound(const std::vector<PairResult>& results) noexcept {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& r : results) {
    if (std::isnan(r.clearance_lower_bound_m)) return r.clearance_lower_bound_m;
    d = std::min(d, r.clearance_lower_bound_m);
  }
  return d;
}

double CollisionWorld::MinClearanceLowerBound() const noexcept { return craneguard::MinClearanceLowerBound(results_); }

}  // namespace craneguard
