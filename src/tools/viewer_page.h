#pragma once
// viewer.html: one self-contained page (three.js vendored in) that replays a run folder. It is
// built from the folder's files alone (viewer_run_files.h lists them), so `craneguard view DIR`
// can rebuild it for any run folder.

#include <cstddef>
#include <string>
#include <vector>

namespace craneguard::tools {

struct ViewerOptions {
  /// The page shows at most this many frames of the run (evenly spaced, the last cycle always
  /// included); its clearance chart keeps each window's minimum so no dip disappears. The run
  /// folder keeps every cycle.
  std::size_t max_frames = 2000;
  std::size_t max_cloud_points = 200000;  ///< environment points shown (evenly thinned above)
  std::size_t max_voxels = 100000;        ///< per voxel kind (occupied, unknown frontier)
  std::size_t max_map_intervals = 600000;  ///< live-map rows shown (every k-th above; 24 bytes each before base64)
  /// Folder holding three.min.js and examples/js/controls/OrbitControls.js (Debian's libjs-three).
  std::string three_dir = "/usr/share/javascript/three";
};

/// The defaults, with three_dir from the environment variable CRANEGUARD_THREE_DIR when set.
ViewerOptions ViewerOptionsFromEnvironment();

/// Which cycles of a run of `cycles` cycles become frames: every ceil(cycles / max_frames)-th,
/// plus the last. Empty for an empty run. @pre max_frames ≥ 2.
std::vector<std::size_t> FrameCycles(std::size_t cycles, std::size_t max_frames);

/// Reads the run folder `dir` and writes `dir`/viewer.html (atomically: a temporary file renamed).
/// @throws LoadError naming the file (and line) that is missing or malformed.
void WriteViewerPage(const std::string& dir, const ViewerOptions& options);

}  // namespace craneguard::tools
