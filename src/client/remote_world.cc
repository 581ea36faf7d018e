#include "craneguard/client/remote_world.h"

#include "craneguard/common/error.h"

namespace craneguard {

std::vector<std::string> StatusNames(const protocol::StatusReply& status) {
  std::vector<std::string> names;
  std::string current;
  for (uint32_t i = 0; i < status.names_size; ++i) {
    if (status.names[i] == '\0') {
      names.push_back(current);
      current.clear();
    } else {
      current += status.names[i];
    }
  }
  return names;
}

RemoteWorld::RemoteWorld(const RobotModel& model, ServerClient* client, const CollisionRules* rules)
    : model_(&model), client_(client), kinematics_(model) {
  const std::string where = client->options().address + ":" + std::to_string(client->options().port);
  auto status = std::make_unique<protocol::StatusReply>();
  bool answered = false;
  for (int attempt = 0; attempt < 10 && !answered; ++attempt) answered = client->GetStatus(status.get());
  if (!answered) throw LoadError(where, "no collision server answers there");
  if (status->num_positions != model.num_positions())
    throw LoadError(where, "the server's model has " + std::to_string(status->num_positions) + " joint positions, this one " +
                               std::to_string(model.num_positions()));
  const std::vector<std::string> names = StatusNames(*status);
  if (names.size() != 2u + status->num_pairs) throw LoadError(where, "malformed pair list in the server's status");
  backend_ = names[0];
  monitor_ = names[1];
  for (std::size_t i = 2; i < names.size(); ++i) {
    const std::string& n = names[i];
    const auto slash = n.find('/');
    WatchedPair p;
    p.name = n;
    p.link_a = slash == std::string::npos ? -1 : model.FindLink(n.substr(0, slash));
    const std::string b = slash == std::string::npos ? "" : n.substr(slash + 1);
    p.link_b = b == "environment" ? -1 : model.FindLink(b);
    if (p.link_a < 0 || (b != "environment" && p.link_b < 0))
      throw LoadError(where, "the server watches pair '" + n + "', which names a link this model does not have");
    // The server applies the margins; the controller's safety filter also reads them, so they
    // are the same rules' values (as CollisionWorld assigns them) when the caller has the rules.
    p.margin = std::numeric_limits<double>::quiet_NaN();
    if (rules) {
      p.margin = p.link_b < 0 ? rules->environment_margin : rules->self_margin;
      for (const auto& [pair_name, m] : rules->pair_margins)
        if (pair_name == n) p.margin = m;
    }
    pairs_.push_back(p);
  }
  results_.resize(pairs_.size());
}

uint32_t RemoteWorld::Update(const Eigen::Ref<const Eigen::VectorXd>& q, double sample_age) noexcept {
  const uint32_t flags = client_->Query(q, sample_age, &report_);
  ComputeForwardKinematics(*model_, q, &kinematics_);
  const bool complete = report_.num_pairs == pairs_.size();
  for (std::size_t i = 0; i < results_.size(); ++i) {
    PairResult& r = results_[i];
    r = PairResult{};
    if (!complete) {
      r.status = DistanceStatus::kError;
      continue;
    }
    const protocol::PairRecord& rec = report_.pairs[i];
    r.status = static_cast<DistanceStatus>(rec.status);
    r.distance = rec.distance;
    r.clearance_lower_bound_m = rec.clearance_lower_bound;
    r.clearance_terms = rec.clearance_terms;
    r.p_WCa = Eigen::Vector3d(rec.p_WCa[0], rec.p_WCa[1], rec.p_WCa[2]);
    r.p_WCb = Eigen::Vector3d(rec.p_WCb[0], rec.p_WCb[1], rec.p_WCb[2]);
    r.nhat_BA_W = Eigen::Vector3d(rec.nhat_BA_W[0], rec.nhat_BA_W[1], rec.nhat_BA_W[2]);
    const WatchedPair& p = pairs_[i];
    r.p_ACa = kinematics_.X_WL[static_cast<std::size_t>(p.link_a)].inverse() * r.p_WCa;
    r.p_BCb = p.link_b < 0 ? r.p_WCb : Eigen::Vector3d(kinematics_.X_WL[static_cast<std::size_t>(p.link_b)].inverse() * r.p_WCb);
  }
  // A report without pairs carries its own reason (lost server, invalid joints); one with the
  // wrong number of pairs cannot be used.
  return complete || flags != 0 ? flags : protocol::kBackendError;
}

}  // namespace craneguard
