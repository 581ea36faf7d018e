#pragma once
/// @file
/// What the crane's own lidars would observe from a configuration, predicted from the live map:
/// the question "where must the crane stand to see that?" that guidance asks before it enters
/// space nobody has observed (docs/guidance.md, looking before entering).

#include <vector>

#include <Eigen/Core>

#include "craneguard/environment/observed_space.h"
#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/robot_model.h"
#include "craneguard/sim/live_perception.h"

namespace craneguard {

class ScannerViews {
 public:
  /// @throws LoadError naming the scanner when its link is not in the model.
  ScannerViews(const RobotModel& model, const std::vector<MountedLidar>& scanners);

  /// How many of `targets_W` some lidar would observe with the crane at q: each target within
  /// the lidar's range and vertical field of view, one of its rows of beams passing within half
  /// a map cell of it (a standing lidar's rows are fixed), the straight line to it crossing no cell the
  /// map has observed occupied (unobserved cells are crossed: a beam through them is what
  /// observes them). The crane's own links are not taken as occluders, so this is optimistic;
  /// the caller looks again after the crane has been there.
  int Seen(const Eigen::VectorXd& q, const std::vector<Eigen::Vector3d>& targets_W, const ObservedSpace& space) const;

 private:
  struct Mount {
    int link = -1;
    Eigen::Isometry3d X_LS = Eigen::Isometry3d::Identity();
    double elevation_min = 0, elevation_max = 0, min_range = 0, max_range = 0;
    int beams = 1;
  };
  bool Sees(const Mount& m, const Eigen::Isometry3d& X_WS, const Eigen::Vector3d& p_W, const ObservedSpace& space) const;

  const RobotModel* model_;
  std::vector<Mount> mounts_;
  mutable KinematicsData kin_;
};

}  // namespace craneguard
