#pragma once
/// @file
/// Mesh surface → point cloud with a bounded, reported covering radius.

#include <cstdint>
#include <string>
#include <vector>

#include "craneguard/geometry/point_cloud.h"
#include "craneguard/geometry/triangle_mesh.h"
#include "craneguard/model/robot_model.h"

namespace craneguard {

/// The most points one surface may be sampled into (its candidates and check sample grow with it).
inline constexpr int kMaxSamplePoints = 100'000;

struct SamplerOptions {
  int num_points = 1000;   ///< exactly this many points come out, 1..kMaxSamplePoints
  uint64_t seed = 1;       ///< same mesh + same seed → same points, on any platform
  /// Candidates drawn per output point before farthest-point selection; more gives a smaller
  /// covering radius at a linear cost.
  int candidates_per_point = 24;
  /// m; the proven covering radius is at most this above the exact one (covering_radius.h).
  double covering_tolerance_m = 2e-4;
};

struct SampledSurface {
  PointCloud cloud;                ///< in the mesh's frame
  /// Proven upper bound (m) on the distance from ANY surface point to its nearest sample, by
  /// conservative subdivision of every triangle (BoundCoveringRadius), within
  /// SamplerOptions::covering_tolerance_m of the exact value. A cloud-to-cloud distance minus
  /// this (per side) is a lower bound on the mesh-to-mesh distance.
  double covering_radius_m = 0.0;
  /// m; a distance some surface point really has to its nearest sample (the exact covering
  /// radius lies in [covering_radius_lower_m, covering_radius_m]).
  double covering_radius_lower_m = 0.0;
  double surface_area_m2 = 0.0;
};

/// Area-weighted random candidates, then farthest-point selection, which spreads the N samples
/// evenly and drives the covering radius down (corners and thin parts are not left bare).
/// @throws ArgumentError when num_points is outside 1..kMaxSamplePoints, or the mesh is empty or has zero area.
SampledSurface SampleSurface(const TriangleMesh& mesh, const SamplerOptions& options = {});

/// One link's sample, in the link frame L.
struct LinkCloud {
  int link = -1;
  std::string link_name;
  SampledSurface surface;
};

/// Samples every link with collision geometry. Each link's seed mixes options.seed with the link
/// name, so adding a link does not change the others' clouds.
std::vector<LinkCloud> SampleRobot(const RobotModel& model, const SamplerOptions& options = {});

}  // namespace craneguard
