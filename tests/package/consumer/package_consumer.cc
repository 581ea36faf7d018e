// Against an installed craneguard: loads the bundled crane, builds a collision world on the eobb
// backend (a plugin the library finds beside itself) around one obstacle point, and prints the
// crane's distance to it and the folders plugins are searched in.
// Usage: package_consumer CRANE_URDF

#include <cmath>
#include <cstdio>
#include <exception>

#include "craneguard/distance/backend_config.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/world/collision_world.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: package_consumer CRANE_URDF\n");
    return 2;
  }
  try {
    using namespace craneguard;
    const RobotModel crane = LoadUrdf(argv[1]);
    PointCloud obstacle;
    obstacle.points.resize(3, 1);
    obstacle.points << 4.0f, 0.0f, 3.0f;  // 1.4 m above the tool centre point at q = 0
    CollisionRules rules;
    rules.self_collision = false;
    rules.points_per_link = 200;
    rules.environment_margin = kMaxMargin;
    CollisionWorld world(crane, rules, ObjectGeometry{"point", obstacle, nullptr, nullptr},
                         CreateBackend(ParseBackendConfig("distance: {backend: eobb, margin: 10}", "package_consumer")));
    if (world.Update(Eigen::VectorXd::Zero(crane.num_positions())) != WorldStatus::kOk) {
      std::fprintf(stderr, "package_consumer: the world update failed\n");
      return 1;
    }
    const double d = world.MinDistance();
    if (!std::isfinite(d) || d <= 0) {
      std::fprintf(stderr, "package_consumer: distance %g is not a positive number\n", d);
      return 1;
    }
    for (const auto& dir : BackendRegistry::DefaultSearchPath()) std::printf("plugin folder: %s\n", dir.c_str());
    std::printf("package_consumer: %s, %d links, distance to the point %.3f m (eobb)\n", crane.name().c_str(),
                crane.num_links(), d);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "package_consumer: %s\n", e.what());
    return 1;
  }
  return 0;
}
