// libFuzzer target for OctoMap files (.bt and .ot, read by LoadOctoMap over the octomap library)
// and what craneguard extracts from them: occupied voxel centres, the conservative frontier and
// the unknown space. The input is written to a file in the work folder the test gives
// (CRANEGUARD_FUZZ_WORKDIR), as .ot when it starts like one and .bt otherwise. A LoadError is the
// right answer to a bad file; a crash, a hang, a sanitizer report, another exception or a
// non-finite centre is a finding.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "craneguard/common/error.h"
#include "craneguard/environment/occupancy_map.h"
#include "craneguard/environment/unknown_space.h"

namespace {
std::string g_dir;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = std::getenv("CRANEGUARD_FUZZ_WORKDIR");
  g_dir = std::string(dir ? dir : ".") + "/fuzz/";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string path = g_dir + (text.rfind("# Octomap OcTree file", 0) == 0 ? "input.ot" : "input.bt");
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) {
    std::fprintf(stderr, "octomap_fuzzer: cannot write %s (is CRANEGUARD_FUZZ_WORKDIR set?)\n", path.c_str());
    std::abort();
  }
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  try {
    const auto tree = craneguard::LoadOctoMap(path);
    // A crane-sized area and an unbounded one: both must stay bounded in time and memory. The
    // cell budget is the library's logic at a size a fuzzer's time limit allows.
    constexpr std::size_t kCells = 200'000;
    const craneguard::Aabb yard{Eigen::Vector3d(-10, -10, -1), Eigen::Vector3d(10, 10, 10)};
    const craneguard::Aabb everywhere{Eigen::Vector3d::Constant(-1e6), Eigen::Vector3d::Constant(1e6)};
    for (const craneguard::Aabb& area : {yard, everywhere}) {
      const craneguard::PointCloud occupied = craneguard::OccupiedVoxelCentres(*tree, area, true, path, kCells);
      const craneguard::PointCloud shadow =
          craneguard::UnknownSpaceCentres(*tree, area, {Eigen::Vector3d(0, 0, 2)}, craneguard::UnknownSpace::kShadow, nullptr, path, kCells, 50 * kCells);
      if (!occupied.points.allFinite() || !shadow.points.allFinite()) {
        std::fprintf(stderr, "octomap_fuzzer: a non-finite voxel centre\n");
        std::abort();
      }
    }
  } catch (const craneguard::LoadError&) {
  }
  return 0;
}
