#pragma once
// Turns a file named on the command line into a distance object: clouds, meshes and OctoMaps.

#include <memory>
#include <string>

#include "craneguard/distance/distance_backend.h"
#include "time_stats.h"

namespace craneguard::tools {

/// .ply/.pcd/.xyz/.txt/.csv: its points. .stl/.obj/.dae/.off: the mesh, and `mesh_samples` points
/// sampled on it (seeded). .bt/.ot: the map, and its occupied voxel centres as points.
/// @throws LoadError naming the file.
ObjectGeometry LoadObjectFile(const std::string& path, int mesh_samples = 1000, uint64_t seed = 1);

}  // namespace craneguard::tools
