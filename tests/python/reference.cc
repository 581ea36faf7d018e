// The C++ side of the Python tests: builds a scenario's collision world and controller the way the C
// API does, and prints what they answer for given joint vectors as JSON (doubles round-trip), so
// the tests compare the bindings' numbers with the library's own.
//
//   python_reference SCENARIO.yaml GX GY GZ Q0 Q1 ... [-- Q0 Q1 ...]...
// prints {"pairs": [...], "updates": [{"status", "distance", "p_WCa", "p_WCb", "clearance_lower_bound_m",
// "clearance_terms", "X_WL", "q_dot"}]}
// for each joint vector (q_dot: one controller step towards goal (GX, GY, GZ), with avoidance).

#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/model/urdf_loader.h"
#include "craneguard/sim/scenario.h"

using namespace craneguard;

namespace {

nlohmann::json Vec(const Eigen::Vector3d& v) {
  if (!v.allFinite()) return nullptr;
  return {v.x(), v.y(), v.z()};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::cerr << "usage: python_reference SCENARIO.yaml GX GY GZ Q... [-- Q...]...\n";
    return 2;
  }
  try {
    const Scenario scenario = Scenario::Load(argv[1]);
    const Eigen::Vector3d goal(std::atof(argv[2]), std::atof(argv[3]), std::atof(argv[4]));
    std::vector<std::vector<double>> qs(1);
    for (int i = 5; i < argc; ++i) {
      if (std::string(argv[i]) == "--") {
        qs.emplace_back();
      } else {
        qs.back().push_back(std::strtod(argv[i], nullptr));
      }
    }
    const RobotModel model = LoadUrdf(scenario.model);
    const EnvironmentModel environment = BuildScenarioEnvironment(scenario, LoadScene(scenario.scene));
    CollisionWorld world(model, scenario.collision, EnvironmentGeometry(environment), CreateBackend(scenario.distance));
    world.SetMappedVolume(environment.mapped_volume_W);
    ApfController controller(model, scenario.controller);
    nlohmann::json out;
    for (const auto& p : world.pairs()) out["pairs"].push_back(p.name);
    for (const auto& values : qs) {
      const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
      nlohmann::json u;
      u["status"] = static_cast<int>(world.Update(q));
      for (const PairResult& r : world.results()) {
        u["pair_status"].push_back(static_cast<int>(r.status));
        u["distance"].push_back(std::isfinite(r.distance) ? nlohmann::json(r.distance) : nlohmann::json(nullptr));
        u["p_WCa"].push_back(Vec(r.p_WCa));
        u["p_WCb"].push_back(Vec(r.p_WCb));
        u["clearance_lower_bound_m"].push_back(std::isfinite(r.clearance_lower_bound_m) ? nlohmann::json(r.clearance_lower_bound_m)
                                                                                        : nlohmann::json(nullptr));
        u["clearance_terms"].push_back(r.clearance_terms);
      }
      for (const auto& X : world.kinematics().X_WL) {
        nlohmann::json m;
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) m.push_back(X.matrix()(r, c));
        u["X_WL"].push_back(m);
      }
      Eigen::VectorXd q_dot = Eigen::VectorXd::Zero(model.num_actuated());
      controller.Step(world, q, goal, true, q_dot);
      for (Eigen::Index i = 0; i < q_dot.size(); ++i) u["q_dot"].push_back(q_dot[i]);
      out["updates"].push_back(u);
    }
    std::cout << out.dump() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "craneguard: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
