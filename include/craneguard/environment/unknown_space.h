#pragma once
/// @file
/// What the crane may assume about the space its scanner did not see (docs/unknown_space.md).
///
/// Unknown cells of the map inside the working area are sorted into two kinds:
/// - shadow: the straight line from a sensor origin to the cell passes an occupied cell — the
///   cell lies behind a surface the scanner saw (the back of an obstacle, the floor behind it).
///   Anything could be there, attached to what was seen: it counts as occupied.
/// - never observed: no sensor ray reached it and nothing seen hides it (outside the field of
///   view, or hidden only by the crane itself, whose returns the self-filter removes). Filling it
///   invents obstacles where the crane stood or at the edge of the sensor's reach (the phantoms
///   of the fully conservative map), so it is not filled: it is counted, and a scenario whose
///   working area it covers says so (EnvironmentReport::never_observed_cells).
/// The working area's own boundary is not a frontier: cells outside it are never considered (the
/// crane's goals and the controller's world are the working area).
/// Only the frontier (unknown cells with a free face neighbour) needs points: the crane comes
/// from free space, so the frontier is the surface it could touch first.

#include <cstddef>
#include <string>
#include <vector>

#include <octomap/OcTree.h>

#include "craneguard/environment/scene.h"
#include "craneguard/geometry/box.h"
#include "craneguard/geometry/point_cloud.h"

namespace craneguard {

/// "off", "shadow", "all".
const char* ToString(UnknownSpace mode);
/// @throws LoadError naming `where` for anything but off, shadow or all.
UnknownSpace ParseUnknownSpace(const std::string& text, const std::string& where);

struct UnknownSpaceReport {
  std::size_t frontier_cells = 0;        ///< unknown cells in the area with a free face neighbour
  std::size_t shadow_cells = 0;          ///< of them, behind an observed surface (filled)
  std::size_t never_observed_cells = 0;  ///< of them, not behind anything seen (left free, counted)
};

/// Centres of the unknown frontier cells inside `area` that the mode counts as occupied. Without
/// sensor origins (a map from a file) every frontier cell counts as shadow.
/// The cells the shadow test's rays may cross in all, by default: seconds of work, and far more
/// than a crane's scene needs (each frontier cell's ray is its distance to the scanner over the
/// resolution: ~100 cells at 0.05 m).
inline constexpr std::size_t kMaxShadowRayCells = 200'000'000;

/// @throws LoadError naming `source` when the frontier inside the area has more than
///         `max_cells` (default kMaxCloudPoints) cells, or its rays to the sensor origins would
///         cross more than `max_ray_cells`; both are counted before any work is done.
PointCloud UnknownSpaceCentres(const octomap::OcTree& tree, const Aabb& area, const std::vector<Eigen::Vector3d>& origins_W,
                               UnknownSpace mode, UnknownSpaceReport* report = nullptr, const std::string& source = "the OctoMap",
                               std::size_t max_cells = 0, std::size_t max_ray_cells = kMaxShadowRayCells);

/// A few representative sensor origins (at least `spacing` m apart) of many scan lines.
std::vector<Eigen::Vector3d> DistinctOrigins(const std::vector<Eigen::Vector3d>& origins_W, double spacing = 0.5);

}  // namespace craneguard
