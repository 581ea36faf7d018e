#include "run_folder.h"

#include <filesystem>
#include <system_error>
#include <vector>

#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"

namespace craneguard::tools {

void PrepareRunFolder(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir, ec)) throw LoadError(dir, "cannot create the run folder: " + (ec ? ec.message() : std::string("not a folder")));
  // Every file WriteLogs, the summary, WriteViewerRunFiles, WriteViewerPage and plot_run.py write
  // (live_map.csv and environment.bt only in some runs: a folder in their place is an error too).
  std::vector<std::string> files;
  for (const char* name : {"trajectory.csv", "pairs.csv", "timing.csv", "environment.ply", "summary.json", "link_poses.csv",
                           "closest_points.csv", "live_map.csv", "environment.bt", "run.json", "viewer.html", "path.png",
                           "clearance.png", "timing.png"})
    files.push_back(dir + "/" + name);
  CheckOutputsWritable(files);
  const std::string links = dir + "/links";
  if (fs::exists(fs::symlink_status(links, ec)) && !fs::is_directory(links, ec))
    throw LoadError(links, "is not a folder (the run's link meshes are written in it)");
}

}  // namespace craneguard::tools
