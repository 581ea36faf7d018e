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
  /// Points in the dense check sample that estimates the covering radius.
  int check_points = 200000;
};

struct SampledSurface {
  PointCloud cloud;                ///< in the mesh's frame
  /// Largest distance from any surface point to its nearest sample (meters), estimated over a
  /// dense check sample plus every vertex. A cloud-to-cloud distance is within this (per side)
  /// of the mesh-to-mesh distance.
  double covering_radius_m = 0.0;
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
