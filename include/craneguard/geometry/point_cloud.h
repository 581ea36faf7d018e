#pragma once
/// @file
/// A point cloud: contiguous float coordinates, one column per point, in one named frame.

#include <cstddef>
#include <string>

#include <Eigen/Core>

namespace craneguard {

/// Points stored as a 3×N column-major float matrix (x0 y0 z0 x1 y1 z1 …), which keeps the
/// distance kernels' memory access linear. Units: meters. The frame is whatever the owner says
/// (a link frame L for sampled crane parts, the world W for scans).
struct PointCloud {
  Eigen::Matrix3Xf points;

  std::size_t size() const { return static_cast<std::size_t>(points.cols()); }
  bool empty() const { return points.cols() == 0; }
};

/// What a cloud reader found besides the points.
struct CloudReadReport {
  std::size_t points_in_file = 0;   ///< every point the header declared (organized: width×height)
  std::size_t dropped_non_finite = 0;  ///< points with a NaN or infinite coordinate, dropped
  std::string format;               ///< e.g. "pcd binary_compressed", "ply binary_little_endian"
};

}  // namespace craneguard
