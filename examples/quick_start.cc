// The C++ quick start of the README: a crane, a scan from a file, and every link's distance to it.
// Usage: quick_start CRANE.urdf SCAN (a PLY/PCD/XYZ cloud, georeferenced or not, or a .bt/.ot map)

#include <cstdio>
#include <exception>

#include "craneguard/distance/backend_config.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/environment.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/world/collision_world.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: quick_start CRANE.urdf SCAN\n");
    return 2;
  }
  try {
    using namespace craneguard;
    const RobotModel crane = LoadUrdf(argv[1]);
    EnvironmentOptions options;                                    // 3 cm thinning, the filtered scan as the cloud
    options.processing.working_area = UnboundedArea();             // keep every point (as `craneguard scan --input`)
    const EnvironmentModel scan = LoadEnvironment(argv[2], options);
    CollisionRules rules;                                          // every link against the scan within 0.3 m, link against link within 0.2 m
    CollisionWorld world(crane, rules, EnvironmentGeometry(scan),
                         CreateBackend(ParseBackendConfig("distance: {backend: dualtree}", "quick_start")));
    const Eigen::VectorXd q = Eigen::VectorXd::Zero(crane.num_positions());  // every joint at 0
    if (world.Update(q) != WorldStatus::kOk) std::printf("the update is not trusted: slow the crane down\n");
    for (std::size_t i = 0; i < world.pairs().size(); ++i) {
      const PairResult& r = world.results()[i];
      if (r.within_margin())
        std::printf("%-24s %.3f m (certified clearance >= %.3f m)\n", world.pairs()[i].name.c_str(), r.distance,
                    r.clearance_lower_bound_m);
    }
    std::printf("nearest: %.3f m over %zu pairs (+inf: none within its margin)\n", world.MinDistance(), world.pairs().size());
  } catch (const std::exception& e) {  // LoadError and ArgumentError name the file or key
    std::fprintf(stderr, "quick_start: %s\n", e.what());
    return 1;
  }
  return 0;
}
