#include "craneguard/sim/people_separation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"

namespace craneguard {
namespace {
constexpr double kFloorLayer = 0.1;  // m above the working area's bottom: the ground's surface and its range noise
}  // namespace

void PeopleParams::Validate(const std::string& where) const {
  auto check = [&where](const char* key, double v, double lo, double hi) {
    if (!(v >= lo && v <= hi))
      throw LoadError(where + ": people." + key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v));
  };
  check("approach_speed", approach_speed, 0.1, 5);
  if (reaction_time >= 0) check("reaction_time", reaction_time, 0, 5);
  if (stopping_time >= 0) check("stopping_time", stopping_time, 0, 10);
  check("intrusion", intrusion, 0, 3);
  check("resume_after", resume_after, 0, 30);
  check("hidden_width", hidden_width, 0, 2);
  check("person_height", person_height, 0.5, 2.5);
}

PeopleParams LoadPeopleParams(const std::string& yaml_file) {
  const auto root = internal::YamlReader::LoadFile(yaml_file);
  PeopleParams p;
  if (!root.Has("people")) return p;
  const auto r = root.Child("people");
  r.CheckKeys({"enabled", "approach_speed", "reaction_time", "stopping_time", "intrusion", "resume_after", "hidden_width", "person_height"});
  p.enabled = r.Bool("enabled", p.enabled);
  p.approach_speed = r.Double("approach_speed", p.approach_speed, 0.1, 5, "m/s");
  if (r.Has("reaction_time")) p.reaction_time = r.Double("reaction_time", 0, 0, 5, "s");
  if (r.Has("stopping_time")) p.stopping_time = r.Double("stopping_time", 0, 0, 10, "s");
  p.intrusion = r.Double("intrusion", p.intrusion, 0, 3, "m");
  p.resume_after = r.Double("resume_after", p.resume_after, 0, 30, "s");
  p.hidden_width = r.Double("hidden_width", p.hidden_width, 0, 2, "m");
  p.person_height = r.Double("person_height", p.person_height, 0.5, 2.5, "m");
  return p;
}

SeparationTerms ResolveSeparation(const PeopleParams& p, double merge_period, double slowest_revolution_s, double control_period,
                                  double stop_ramp_time, double command_delay, double time_constant, double crane_speed) {
  SeparationTerms s;
  s.approach_speed = p.approach_speed;
  s.crane_speed = crane_speed;
  s.reaction_time = p.reaction_time >= 0 ? p.reaction_time : merge_period + slowest_revolution_s + control_period;
  s.stopping_time = p.stopping_time >= 0 ? p.stopping_time : stop_ramp_time + command_delay + 4 * time_constant;
  s.intrusion = p.intrusion;
  s.separation = (s.approach_speed + s.crane_speed) * (s.reaction_time + s.stopping_time) + s.intrusion;
  return s;
}

PeopleSeparation::PeopleSeparation(const RobotModel& model, const std::vector<int>& links, std::vector<Aabb> zones_W)
    : zones_W_(std::move(zones_W)) {
  for (int l : links) {
    const TriangleMesh& m = model.link(l).collision_mesh;
    if (m.empty()) continue;
    boxes_.push_back({l, Aabb{m.BoundsMin(), m.BoundsMax()}});
  }
}

void PeopleSeparation::SetArrived(const std::vector<Eigen::Vector3f>& centres_W) {
  cells_W_.clear();
  arrived_ = 0;
  AddCells(centres_W);
  arrived_ = cells_W_.size();
}

void PeopleSeparation::AddCells(const std::vector<Eigen::Vector3f>& centres_W) {
  for (const Eigen::Vector3f& c : centres_W) {
    const Eigen::Vector3d p = c.cast<double>();
    if (zones_W_.empty() || std::any_of(zones_W_.begin(), zones_W_.end(), [&p](const Aabb& z) { return z.Contains(p); }))
      cells_W_.push_back(c);
  }
}

void PeopleSeparation::SetFromMap(const ObservedSpace& map, const PeopleParams& params) {
  // Not the ground's surface layer: beams grazing the floor cross its cells and range noise
  // then puts floor hits into them, which reads as an arrival (measured in the people family:
  // a floor cell 1.36 m from the grabber stopped the crane from its first merge for 90 s). A
  // person who arrives is seen in the cells of their body above it.
  std::vector<Eigen::Vector3f> arrived = map.ArrivedCentres();
  const float floor_top = static_cast<float>(map.area().min.z() + kFloorLayer);
  arrived.erase(std::remove_if(arrived.begin(), arrived.end(), [floor_top](const Eigen::Vector3f& c) { return c.z() < floor_top; }),
                arrived.end());
  SetArrived(arrived);
  if (params.hidden_width > 0) {
    // A crouching person's body above the floor layer (the working area's bottom is the ground,
    // whose surface cells are occupied): one that fits in unobserved space could be there unseen.
    AddCells(map.HiddenPersonFrontier(params.hidden_width, kFloorLayer, kFloorLayer + params.person_height));
  }
}

double PeopleSeparation::Nearest(const KinematicsData& kin, int* link, Eigen::Vector3f* cell, bool* hidden) const noexcept {
  double best_sq = std::numeric_limits<double>::infinity();
  for (const LinkBox& b : boxes_) {
    const Eigen::Isometry3d X_LW = kin.X_WL[static_cast<std::size_t>(b.link)].inverse();
    for (const Eigen::Vector3f& c : cells_W_) {
      const Eigen::Vector3d p_L = X_LW * c.cast<double>();
      const double d_sq = (p_L - p_L.cwiseMax(b.box_L.min).cwiseMin(b.box_L.max)).squaredNorm();
      if (d_sq < best_sq) {
        best_sq = d_sq;
        if (link) *link = b.link;
        if (cell) *cell = c;
        if (hidden) *hidden = static_cast<std::size_t>(&c - cells_W_.data()) >= arrived_;
      }
    }
  }
  return std::sqrt(best_sq);
}

}  // namespace craneguard
