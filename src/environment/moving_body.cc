#include "craneguard/environment/moving_body.h"

#include <algorithm>
#include <cmath>

namespace craneguard {

double MaxSpeed(MovingKind kind) {
  switch (kind) {
    case MovingKind::kPerson: return 1.6;
    case MovingKind::kVehicle: return 3.0;
    case MovingKind::kStack: return 3.0;
  }
  return 0;
}

const char* ToString(MovingKind kind) {
  switch (kind) {
    case MovingKind::kPerson: return "person";
    case MovingKind::kVehicle: return "vehicle";
    case MovingKind::kStack: return "stack";
  }
  return "?";
}

Eigen::Isometry3d MovingBody::X_WB(double t) const {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  if (path.empty()) return X;
  if (!(t > path.front().t)) {
    X.translation() = path.front().p_W;
    return X;
  }
  if (t >= path.back().t) {
    X.translation() = path.back().p_W;
    return X;
  }
  // The segment [a, a+1] holding t (the path is short: a scan is as good as a search).
  std::size_t a = 0;
  while (a + 2 < path.size() && path[a + 1].t <= t) ++a;
  const double s = (t - path[a].t) / (path[a + 1].t - path[a].t);
  X.translation() = (1 - s) * path[a].p_W + s * path[a + 1].p_W;
  return X;
}

double MovingBody::PeakSpeed() const {
  double peak = 0;
  for (std::size_t i = 1; i < path.size(); ++i)
    peak = std::max(peak, (path[i].p_W - path[i - 1].p_W).norm() / (path[i].t - path[i - 1].t));
  return peak;
}

TriangleMesh MovingBodyMesh(const Eigen::Vector3d& size) {
  TriangleMesh m;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0, 0, size.z() / 2);
  m.Append(MakeBoxMesh(size), X);
  return m;
}

}  // namespace craneguard
