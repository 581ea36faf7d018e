#pragma once
/// @file
/// The static world around the crane, from a scene YAML file (models/scenes/*.yaml): primitives
/// and meshes with poses, the laser scanner, the working area and the processing settings.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "craneguard/environment/moving_body.h"
#include "craneguard/geometry/box.h"
#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard {

/// The most rays one simulated scan may cast (a scanner section that asks for more is an error).
inline constexpr double kMaxScanRays = 50e6;

/// A tilting 2D laser scanner (SICK LMS511 class, the paper's section IV). Frame S: x forward,
/// y left, z up; the scan plane is S's x-y plane, tilted about S's y axis by the encoder angle.
struct ScannerConfig {
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();  ///< the tilt axis frame in W
  Eigen::Vector3d p_SO_tilted = Eigen::Vector3d::Zero();   ///< optical centre O from the tilt axis, in the tilted frame
  double angular_resolution = 0.25 * M_PI / 180;  ///< rad between beams of one scan line
  double field_of_view = 190.0 * M_PI / 180;      ///< rad, centred on S's x axis
  double scan_rate_hz = 25.0;                     ///< scan lines per second
  double tilt_rate = 5.0 * M_PI / 180;            ///< rad/s of the tilt mechanism
  double tilt_start = -10.0 * M_PI / 180;         ///< rad, encoder angle of the first line (positive tilts the beam down)
  double tilt_end = 60.0 * M_PI / 180;            ///< rad, encoder angle of the last line
  double min_range = 0.7;                         ///< m; closer returns are dropped
  double max_range = 80.0;                        ///< m; no return beyond
  double range_noise_sigma = 0.006;               ///< m, Gaussian statistical error
  double range_resolution = 0.001;                ///< m, the quantum of the reported range
  /// Probability in [0, 0.5] that a beam which would hit gives no echo (dark, wet or glancing
  /// surfaces): the scanner reports it as a no-return beam.
  double dropout_probability = 0.0;
  /// Probability in [0, 0.1] that a beam returns a spurious echo short of the surface (dust,
  /// rain, mixed pixels), at a range uniform between min_range and the true one.
  double outlier_probability = 0.0;
  uint64_t seed = 1;

  /// Encoder angle step between lines: tilt_rate / scan_rate_hz (0.2° for the paper's setting).
  double tilt_step() const { return tilt_rate / scan_rate_hz; }
};

/// What unknown space counts as (environment/unknown_space.h, docs/unknown_space.md).
enum class UnknownSpace {
  kOff,     ///< unknown space is free (the paper's own experiment)
  kShadow,  ///< shadow behind observed surfaces counts as occupied (the default)
  kAll,     ///< every unknown frontier cell counts as occupied (the old conservative map)
};

/// Processing of a scan into the environment cloud and map.
struct EnvironmentProcessing {
  Aabb working_area{Eigen::Vector3d(-10, -10, -1), Eigen::Vector3d(10, 10, 10)};  ///< W; points outside are cropped, and its faces are a wall for the links (docs/unknown_space.md)
  double min_spacing = 0.03;      ///< m; downsample so no two points are closer
  double octomap_resolution = 0.05;  ///< m, leaf size of the OctoMap
  double octomap_max_range = 12.0;   ///< m; farther returns only carve free space up to this range
  bool no_return_as_free = true;     ///< beams with no echo carve free space up to octomap_max_range
  double self_filter_radius = 0.08;  ///< m; scan points this close to the crane's own cloud are removed
  /// Isolated-return filter (off by default): a scan point with fewer than
  /// `outlier_min_neighbours` other scan points within `outlier_radius` is removed as a spurious
  /// echo, from the cloud and the OctoMap alike. It removes real single returns too (a thin cable
  /// one beam hits), so the radius must exceed the scanner's point spacing on anything that must
  /// be avoided. Near the scanner, where beams are millimetres apart, echoes of neighbouring beams
  /// clump and stay. 0 m: off.
  double outlier_radius = 0.0;
  int outlier_min_neighbours = 2;
  /// Unknown cells of the working area behind observed surfaces count as occupied (kShadow, the
  /// default); kAll: every unknown cell next to free space (`conservative_unknown: true`); kOff.
  UnknownSpace unknown_space = UnknownSpace::kShadow;
};

struct SceneObject {
  std::string name;
  std::string type;        ///< "box", "cylinder", "plane" or "mesh"
  TriangleMesh mesh_W;     ///< its surface in W
  std::string source;      ///< the mesh file, for type "mesh"
};

struct Scene {
  std::string name;
  std::string file;
  std::vector<SceneObject> objects;
  ScannerConfig scanner;
  EnvironmentProcessing processing;
  /// Boxes in W the site knows to be free (`declared_free: [{min, max}, …]`): the live map
  /// (docs/perception.md) counts them free until a scan sees something there. Nothing else is
  /// free by implication.
  std::vector<Aabb> declared_free;
  /// People, vehicles and stacks that move or come and go (`moving:`): seen only by the live
  /// map's scanners (a scenario with them needs a `perception:` section), judged at every step.
  std::vector<MovingBody> moving;
  /// Where people may be (`people_zones: [{min, max}, …]`, W): the crane keeps its separation from
  /// whatever arrives there (sim/people_separation.h). Empty: the whole working area.
  std::vector<Aabb> people_zones;

  /// Every object's surface in one mesh, in W.
  TriangleMesh CombinedMesh() const;
};

/// @throws LoadError naming the file and key: unknown primitive or key, a missing mesh,
///         non-positive sizes or resolutions, a scanner inside an obstacle, a moving body whose
///         path is out of order or faster than its kind moves.
Scene LoadScene(const std::string& path);

}  // namespace craneguard
