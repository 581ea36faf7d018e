#pragma once
// Double-precision points → a float PointCloud, relative to a local origin when the coordinates
// are too large for float (georeferenced scans).

#include <string>
#include <vector>

#include "craneguard/geometry/point_cloud.h"

namespace craneguard::internal {

/// Beyond this many file units from the origin a float's step (≥ 6e-5 at 1000) starts to eat
/// into millimetres, so a cloud reaching farther is stored relative to a local origin.
inline constexpr double kLocalOriginThreshold = 1000.0;

/// A coordinate beyond this many file units is not a measurement in any unit a cloud is read in
/// (1e8 m is 15 Earth radii; sensors write FLT_MAX-like values for "no return"). Readers drop
/// such points and count them with the non-finite ones; it also keeps every float finite.
inline constexpr double kMaxCoordinateMagnitude = 1e8;

/// True when x is finite and within ±kMaxCoordinateMagnitude.
inline bool IsMeasuredCoordinate(double x) { return x >= -kMaxCoordinateMagnitude && x <= kMaxCoordinateMagnitude; }
inline bool IsMeasuredPoint(double x, double y, double z) {
  return IsMeasuredCoordinate(x) && IsMeasuredCoordinate(y) && IsMeasuredCoordinate(z);
}

/// A float keeps 1 mm only within ±16 km (its step there is 2 mm), so a cloud reaching farther
/// than this from its local origin, in meters, is refused rather than silently coarsened.
inline constexpr double kMaxLocalExtent_m = 16000.0;

/// The cloud of `xyz_W` (x0 y0 z0 x1 …, double, every value a measured coordinate). When any coordinate exceeds
/// kLocalOriginThreshold in magnitude, the points are stored relative to the centre of their
/// bounds rounded to whole units (X_W_local a translation, exact in double); otherwise
/// X_W_local is identity and the points are the coordinates as given.
PointCloud CloudFromPointsInW(const std::vector<double>& xyz_W);

/// Re-expresses `cloud`, whose points are in a file's frame F (cloud->X_W_local then places its
/// local origin in F), in W given X_WF: X_WF composed with the local origin in double (a UTM
/// site's 10⁶ m cancel there, to nanometres), each point rotated and moved in double, and stored
/// relative to a new whole-unit local origin by CloudFromPointsInW's rule (identity within
/// kLocalOriginThreshold of W's origin), so X_W_local stays a translation and float points keep
/// their millimetres. X_WF must be rigid and finite.
void ReexpressInW(const Eigen::Isometry3d& X_WF, PointCloud* cloud);

/// Throws LoadError naming `path` when a point of `cloud` (already in meters) lies farther than
/// kMaxLocalExtent_m from its local origin.
void CheckLocalExtent(const std::string& path, const PointCloud& cloud);

}  // namespace craneguard::internal
