#include "object_loading.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "craneguard/common/error.h"
#include "craneguard/environment/occupancy_map.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard::tools {

ObjectGeometry LoadObjectFile(const std::string& path, int mesh_samples, uint64_t seed) {
  // A caller's value, not the file's: said before the file is read, by its own name.
  CG_THROW_UNLESS(mesh_samples >= 1 && mesh_samples <= kMaxSamplePoints, "mesh_samples: the sample count must be in [1, ",
                  kMaxSamplePoints, "], got ", mesh_samples);
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  ObjectGeometry object;
  object.name = std::filesystem::path(path).filename().string();
  if (ext == ".ply" || ext == ".pcd" || ext == ".xyz" || ext == ".txt" || ext == ".csv" || ext == ".pts" || ext == ".3d" ||
      ext == ".dat") {
    object.points = ReadPointCloud(path);
    if (object.points.empty()) throw LoadError(path, "the cloud has no points");
  } else if (ext == ".bt" || ext == ".ot") {
    auto tree = LoadOctoMap(path);
    const Aabb everywhere{Eigen::Vector3d::Constant(-1e6), Eigen::Vector3d::Constant(1e6)};
    object.points = OccupiedVoxelCentres(*tree, everywhere, false, path);
    if (object.points.empty()) throw LoadError(path, "the map has no occupied cells");
    object.octree = tree;
    // A return lies inside its occupied voxel: within the half-diagonal of the centre.
    object.bound = {0.5 * std::sqrt(3.0) * tree->getResolution(), kTermEnvVoxel};
  } else {
    auto mesh = std::make_shared<TriangleMesh>(LoadMeshWithin(path, kMaxModelLength_m));
    SamplerOptions options;
    options.num_points = mesh_samples;
    options.seed = seed;
    try {
      const SampledSurface s = SampleSurface(*mesh, options);
      object.points = s.cloud;
      object.bound = {s.covering_radius_m, kTermCoveringA};
    } catch (const ArgumentError& e) {
      throw LoadError(path, e.what());
    }
    object.mesh = mesh;
  }
  return object;
}

}  // namespace craneguard::tools
