#pragma once
/// @file
/// A point cloud: contiguous float coordinates, one column per point, in one named frame.

#include <cstddef>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace craneguard {

/// Points stored as a 3×N column-major float matrix (x0 y0 z0 x1 y1 z1 …), which keeps the
/// distance kernels' memory access linear. Units: meters. The frame is whatever the owner says
/// (a link frame L for sampled crane parts, the world W for scans).
///
/// Float holds about 7 digits: georeferenced coordinates (UTM: 10⁵–10⁶ m) would lose their
/// millimetres. Such clouds keep their points relative to a local origin: `points` are in a
/// frame "local" placed in the owner's frame by `X_W_local` (identity for every cloud that is
/// not far from its frame's origin, so code that ignores it stays right for those).
struct PointCloud {
  Eigen::Matrix3Xf points;  ///< in the local frame (= the owner's frame when X_W_local is identity)
  Eigen::Isometry3d X_W_local = Eigen::Isometry3d::Identity();  ///< the local frame in the owner's frame W

  std::size_t size() const { return static_cast<std::size_t>(points.cols()); }
  bool empty() const { return points.cols() == 0; }
  /// True when the points are stored relative to a local origin (X_W_local is not identity).
  bool has_local_origin() const { return !X_W_local.matrix().isIdentity(0.0); }
  /// Point i in the owner's frame W, in double.
  Eigen::Vector3d PointInW(Eigen::Index i) const { return X_W_local * points.col(i).cast<double>(); }
};

/// What a cloud reader found besides the points.
struct CloudReadReport {
  std::size_t points_in_file = 0;   ///< every point the header declared (organized: width×height)
  std::size_t dropped_non_finite = 0;  ///< points with a NaN, infinite or beyond-±1e8 ("no return") coordinate, dropped
  std::string format;               ///< e.g. "pcd binary_compressed", "ply binary_little_endian"
};

}  // namespace craneguard
