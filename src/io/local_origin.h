#pragma once
// Double-precision points → a float PointCloud, relative to a local origin when the coordinates
// are too large for float (georeferenced scans).

#include <vector>

#include "craneguard/geometry/point_cloud.h"

namespace craneguard::internal {

/// Beyond this many file units from the origin a float's step (≥ 6e-5 at 1000) starts to eat
/// into millimetres, so a cloud reaching farther is stored relative to a local origin.
inline constexpr double kLocalOriginThreshold = 1000.0;

/// The cloud of `xyz_W` (x0 y0 z0 x1 …, double, every value finite). When any coordinate exceeds
/// kLocalOriginThreshold in magnitude, the points are stored relative to the centre of their
/// bounds rounded to whole units (X_W_local a translation, exact in double); otherwise
/// X_W_local is identity and the points are the coordinates as given.
PointCloud CloudFromPointsInW(const std::vector<double>& xyz_W);

}  // namespace craneguard::internal
