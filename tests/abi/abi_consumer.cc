// Creates and destroys, on the consumer's side of the library boundary, every kind of object the
// library allocates Eigen storage for: a cloud from ReadPointCloud, a PointOctree, a RobotModel.
// Built with -march=native against the installed package; a mismatch of Eigen's alignment or
// allocator between the two sides crashes in free() here.

#include <cstdio>
#include <cstdlib>
#include <string>

#include "craneguard/geometry/point_octree.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/model/urdf_loader.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: abi_consumer WORK_DIR CRANE_URDF\n");
    return 2;
  }
  const std::string dir = argv[1];
  for (int round = 0; round < 3; ++round) {
    craneguard::PointCloud mine;
    mine.points = Eigen::Matrix3Xf::Random(3, 1000 + round);  // allocated by the consumer
    craneguard::WritePly(dir + "/abi.ply", mine);
    craneguard::PointCloud cloud = craneguard::ReadPointCloud(dir + "/abi.ply");  // by the library
    if (cloud.size() != mine.size() || !cloud.points.isApprox(mine.points)) {
      std::fprintf(stderr, "abi_consumer: the cloud did not round-trip\n");
      return 1;
    }
    cloud.points.conservativeResize(3, 10);  // the consumer reallocates the library's storage
    craneguard::PointOctree octree(mine);
    craneguard::PointOctree copy = octree;  // the library's vectors copied and freed here
    craneguard::Aabb box;
    box.min = Eigen::Vector3d::Constant(-0.5);
    box.max = Eigen::Vector3d::Constant(0.5);
    int found[4096];
    if (copy.QueryBox(box, found, 4096) <= 0) {
      std::fprintf(stderr, "abi_consumer: the octree found nothing in its middle\n");
      return 1;
    }
  }
  const craneguard::RobotModel crane = craneguard::LoadUrdf(argv[2]);
  std::printf("abi_consumer: ok (%d links, aligned to %d bytes)\n", crane.num_links(), EIGEN_MAX_ALIGN_BYTES);
  return 0;
}
