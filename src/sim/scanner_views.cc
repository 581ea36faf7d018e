#include "craneguard/sim/scanner_views.h"

#include <algorithm>
#include <cmath>

#include "craneguard/common/error.h"

namespace craneguard {

ScannerViews::ScannerViews(const RobotModel& model, const std::vector<MountedLidar>& scanners) : model_(&model), kin_(model) {
  for (const MountedLidar& s : scanners) {
    Mount m;
    m.link = model.FindLink(s.link);
    if (m.link < 0) throw LoadError("perception.scanners." + s.name + ".link", "no link '" + s.link + "' in the crane model");
    m.X_LS = s.X_LS;
    m.elevation_min = s.lidar.elevation_min;
    m.elevation_max = s.lidar.elevation_max;
    m.min_range = s.lidar.min_range;
    m.max_range = s.lidar.max_range;
    m.beams = s.lidar.beams;
    mounts_.push_back(m);
  }
}

bool ScannerViews::Sees(const Mount& m, const Eigen::Isometry3d& X_WS, const Eigen::Vector3d& p_W, const ObservedSpace& space) const {
  const Eigen::Vector3d o_W = X_WS.translation();
  const Eigen::Vector3d d_W = p_W - o_W;
  const double range = d_W.norm();
  if (!(range >= m.min_range && range <= m.max_range) || range <= 0) return false;
  const Eigen::Vector3d d_S = X_WS.linear().transpose() * d_W;
  const double elevation = std::asin(std::clamp(d_S.z() / range, -1.0, 1.0));
  if (elevation < m.elevation_min - 1e-9 || elevation > m.elevation_max + 1e-9) return false;
  // A standing lidar's rows are fixed: 32 beams over 90° are 2.9° apart, 25 cm at 5 m, so a cell
  // between two rows is never crossed however long the crane waits. Seen only when a row passes
  // within half a cell of the point.
  if (m.beams > 1) {
    const double spacing = (m.elevation_max - m.elevation_min) / (m.beams - 1);
    const double row = m.elevation_min + spacing * std::round((elevation - m.elevation_min) / spacing);
    if (std::abs(elevation - row) * range > 0.5 * space.resolution()) return false;
  }
  // Half-cell steps up to the target's own cell: an occupied cell on the way shades it.
  const double step = 0.5 * space.resolution();
  const double reach = range - space.resolution();
  for (double s = step; s < reach; s += step)
    if (space.StateAt(o_W + d_W * (s / range)) == ObservedState::kOccupied) return false;
  return true;
}

int ScannerViews::Seen(const Eigen::VectorXd& q, const std::vector<Eigen::Vector3d>& targets_W, const ObservedSpace& space) const {
  if (ComputeForwardKinematics(*model_, q, &kin_) != KinematicsStatus::kOk) return 0;
  int seen = 0;
  for (const Eigen::Vector3d& p : targets_W)
    for (const Mount& m : mounts_)
      if (Sees(m, kin_.X_WL[static_cast<std::size_t>(m.link)] * m.X_LS, p, space)) {
        ++seen;
        break;
      }
  return seen;
}

}  // namespace craneguard
