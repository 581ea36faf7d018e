#pragma once
// A wall 6 m in front of a level scanner that fills its view (60° × 40° at 0.5°, no range
// noise): the scene the scan-defect and scan-filter tests share.

#include <cmath>

#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard::test {

struct WallAhead {
  TriangleMesh wall;  // its face at x = 6 m
  ScannerConfig scanner;
};

inline WallAhead WallAheadOfTheScanner() {
  WallAhead w;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  X_WB.translation() = Eigen::Vector3d(6.05, 0, 0);
  w.wall.Append(MakeBoxMesh(Eigen::Vector3d(0.1, 40, 40)), X_WB);
  ScannerConfig& s = w.scanner;
  s.field_of_view = 60 * M_PI / 180;
  s.angular_resolution = 0.5 * M_PI / 180;
  s.tilt_start = -20 * M_PI / 180;
  s.tilt_end = 20 * M_PI / 180;
  s.tilt_rate = 20 * M_PI / 180;
  s.range_noise_sigma = 0;
  return w;
}

}  // namespace craneguard::test
