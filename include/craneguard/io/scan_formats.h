#pragma once
/// @file
/// Scan formats of other toolkits: 3DTK's "uos" scans (scanNNN.3d with scanNNN.pose) and
/// OctoMap's plain-text scan graphs (scan.dat). Both become one cloud in craneguard's W (meters,
/// right-handed, z up), read in double (PointCloud::X_W_local for georeferenced data).

#include <string>

#include "craneguard/geometry/point_cloud.h"

namespace craneguard {

/// A 3DTK scan: one point per line, "x y z [more columns]", optionally after one header line
/// (older data sets start with the resolution); the pose beside it (same name, .pose: position
/// "x y z" then Euler angles "θx θy θz" in degrees, R = Rx·Ry·Rz as 3DTK's EulerToMatrix4), or
/// identity when there is none. 3DTK's frame is left-handed (x right, y up, z forward); it
/// becomes W by x_W = z, y_W = −x, z_W = y (3DTK's own right-handed convention), times
/// `unit_m` meters per file unit (3DTK's default is centimetres: 0.01).
/// @throws LoadError naming the file and line for a malformed point or pose line.
PointCloud Read3dtkScan(const std::string& path, double unit_m = 0.01, CloudReadReport* report = nullptr);

/// An OctoMap scan graph in its plain-text form (octomap's ScanGraph::readPlainASCII, e.g.
/// scan.dat): "NODE x y z roll pitch yaw" (m, rad; R = Rz(yaw)·Ry(pitch)·Rx(roll), as
/// octomath::Pose6D) then that scan's points "x y z" in the sensor frame; '#' starts a comment.
/// Every point is returned in W, times `unit_m`.
/// @throws LoadError naming the file and line for a malformed line or points before any NODE.
PointCloud ReadOctoMapScanGraph(const std::string& path, double unit_m = 1.0, CloudReadReport* report = nullptr);

}  // namespace craneguard
