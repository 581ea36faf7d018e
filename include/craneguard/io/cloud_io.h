#pragma once
/// @file
/// Point cloud files: PLY (ascii, binary little/big endian), PCD (ascii, binary,
/// binary_compressed; any field layout containing x y z; organized clouds) and XYZ text.

#include <cstddef>
#include <string>

#include "craneguard/geometry/point_cloud.h"

namespace craneguard {

/// Limits every reader checks (with overflow-safe arithmetic, against the bytes present) before
/// it allocates anything: a header that declares more is an error naming the file.
inline constexpr std::size_t kMaxCloudPoints = 100'000'000;                  ///< 2.4 GB of double xyz while reading
inline constexpr std::size_t kMaxCloudFileBytes = std::size_t{8} << 30;     ///< 8 GiB
inline constexpr std::size_t kMaxPcdFieldCount = 65'536;                     ///< PCD COUNT per field, and fields
inline constexpr double kMaxCloudUnit_m = 1000.0;                            ///< the largest unit: a kilometre

struct CloudReadOptions {
  /// Meters per file unit; 0: the format's own (3DTK .3d: centimetres, 0.01; the rest meters).
  double unit_m = 0;
};

/// Reads a cloud, choosing the format by extension (.ply, .pcd, .xyz/.txt/.csv/.pts, 3DTK .3d
/// with its .pose, OctoMap scan graph .dat). Coordinates are read in double; a cloud far from
/// the origin (georeferenced) comes back relative to a local origin (PointCloud::X_W_local).
/// Points with a non-finite coordinate (organized PCD clouds use NaN for "no return") or one
/// beyond ±1e8 file units (FLT_MAX-like "no return" markers) are dropped and counted in
/// `report` as non-finite. Coordinates are kept as float relative to the local origin, which
/// keeps 1 mm within ±16 km: a cloud reaching farther from it is refused.
/// @throws LoadError naming the file (and line, where it has one) when it is missing, not a
///         regular file, has an unknown extension, a malformed header, no x/y/z fields, counts
///         beyond the limits above or the bytes present, a truncated body, or points reaching
///         farther than 16 km from their local origin (after the unit).
/// @throws ArgumentError for a negative or non-finite unit, or one above kMaxCloudUnit_m.
PointCloud ReadPointCloud(const std::string& path, CloudReadReport* report = nullptr, const CloudReadOptions& options = {});

PointCloud ReadPly(const std::string& path, CloudReadReport* report = nullptr);
PointCloud ReadPcd(const std::string& path, CloudReadReport* report = nullptr);
PointCloud ReadXyz(const std::string& path, CloudReadReport* report = nullptr);

/// Writes the points as a PLY vertex list (binary little endian unless `ascii`): float x y z,
/// or, for a cloud with a local origin, double x y z in W (so no millimetre is lost).
/// @throws LoadError naming the file when it cannot be written.
void WritePly(const std::string& path, const PointCloud& cloud, bool ascii = false);

/// Writes the points as a PCD v0.7 file with float fields x y z (DATA binary unless `ascii`),
/// unorganized (HEIGHT 1), VIEWPOINT identity. Atomic, as every writer.
/// @throws LoadError naming the file when it cannot be written.
void WritePcd(const std::string& path, const PointCloud& cloud, bool ascii = false);

}  // namespace craneguard
