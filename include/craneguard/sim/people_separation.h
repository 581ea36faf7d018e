#pragma once
/// @file
/// Speed and separation from people (docs/perception.md): what the crane keeps between its links
/// and any space where a person could have arrived unseen, and the protective stop that keeps it.
///
/// The live map cannot tell a person from a pallet. What it can tell is that something arrived
/// where a scan had seen nothing (ObservedSpace::ArrivedCentres); within the site's people zones
/// every such cell could be a person, approaching at v_h. The separation is ISO 13855's
/// S = v_h · (T_r + T_s) + v_r · (T_r + T_s) + C: a person's approach and the crane's own over the
/// reaction time T_r (a revolution until the person is scanned, the merge, a control cycle) and
/// the stopping time T_s (the command ramp, the valve delay, the hydraulics' lag), plus the
/// intrusion allowance C. When a link comes within S of an arrived cell the crane performs a
/// protective stop, and resumes by itself once every link has been clear of S for `resume_after`.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "craneguard/environment/observed_space.h"
#include "craneguard/geometry/box.h"
#include "craneguard/kinematics/kinematics.h"

namespace craneguard {

/// The scenario's `people:` section (docs/scenario.md lists every key with unit and range).
struct PeopleParams {
  bool enabled = true;          ///< with a live map, unless `people: {enabled: false}`
  double approach_speed = 1.6;  ///< m/s, v_h: ISO 13855's walking approach speed, [0.1, 5]
  double reaction_time = -1;    ///< s, T_r, [0, 5]; negative: derived (see Resolve)
  double stopping_time = -1;    ///< s, T_s, [0, 10]; negative: derived
  double intrusion = 0.85;      ///< m, C: ISO 13855's allowance for a detection coarser than 40 mm, [0, 3]
  double resume_after = 0.5;    ///< s clear of the separation before the crane moves again, [0, 30]
  /// m: unobserved space at least this wide on its level, up to person_height above the ground,
  /// could hide a person, who could step out of it: the separation is kept from its frontier too
  /// (ObservedSpace::HiddenPersonFrontier); [0, 2], 0 (the default): only what arrived counts.
  /// 0.3 m is the depth of the 0.5 × 0.3 m body the simulator's people have. Off by default: on
  /// the bundled scenes the shadow of the box, which no scanner sees from where the crane
  /// starts, would hold the crane at its start for good (docs/perception.md); a site that turns
  /// it on observes its people zones from scanners that see behind what stands in them.
  double hidden_width = 0.0;
  /// m: the height of a person hiding (crouched) that unobserved space must hold, above the
  /// ground's surface layer, [0.5, 2.5]
  double person_height = 1.0;

  /// @throws LoadError naming `where` and the key.
  void Validate(const std::string& where) const;
};

/// The optional `people:` section of a scenario file. @throws LoadError naming the key.
PeopleParams LoadPeopleParams(const std::string& yaml_file);

/// The numbers a run keeps, all resolved.
struct SeparationTerms {
  double approach_speed = 0, crane_speed = 0;  ///< m/s: v_h, and v_r (the TCP speed bound)
  double reaction_time = 0, stopping_time = 0;  ///< s
  double intrusion = 0;                         ///< m
  double separation = 0;                        ///< m, S
};

/// S from the parameters, deriving what they leave open: T_r = merge period + the slowest lidar's
/// revolution + a control period; T_s = the stop ramp + the command delay + 4 actuator time
/// constants (the lag settled to 2 %).
SeparationTerms ResolveSeparation(const PeopleParams& p, double merge_period, double slowest_revolution_s, double control_period,
                                  double stop_ramp_time, double command_delay, double time_constant, double crane_speed);

/// The distance from the watched links to the nearest arrived cell in a people zone.
class PeopleSeparation {
 public:
  /// `links`: the model links to keep apart (their collision meshes' boxes, in their frames).
  /// `zones_W`: where people may be; empty: everywhere.
  PeopleSeparation(const RobotModel& model, const std::vector<int>& links, std::vector<Aabb> zones_W);

  /// The arrived cells as the map stands (ObservedSpace::ArrivedCentres), kept if in a zone.
  void SetArrived(const std::vector<Eigen::Vector3f>& centres_W);
  /// Everything in the map a person could be (in a zone): what arrived, and, with
  /// params.hidden_width > 0, the frontier of unobserved space wide enough to hide one.
  void SetFromMap(const ObservedSpace& map, const PeopleParams& params);
  std::size_t arrived() const { return arrived_; }
  std::size_t hidden() const { return cells_W_.size() - arrived_; }

  /// The smallest distance from a watched link's box (posed by `kin`) to one of those cells'
  /// centres, m (+inf: none); the link, the cell, and whether it is hidden space (not an
  /// arrival) when finite. No allocation.
  double Nearest(const KinematicsData& kin, int* link, Eigen::Vector3f* cell, bool* hidden = nullptr) const noexcept;

 private:
  struct LinkBox {
    int link;
    Aabb box_L;
  };
  std::vector<LinkBox> boxes_;
  std::vector<Aabb> zones_W_;
  void AddCells(const std::vector<Eigen::Vector3f>& centres_W);
  std::vector<Eigen::Vector3f> cells_W_;  // the arrived cells first, then the hidden-space ones
  std::size_t arrived_ = 0;
};

}  // namespace craneguard
