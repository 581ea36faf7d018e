// craneguard model-info URDF: joints, limits, links and their collision meshes.

#include <cmath>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "json_util.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard::tools {
namespace {

struct ModelInfoArgs {
  std::string urdf;
  std::vector<std::string> package_paths;
  std::string tcp;
  bool json = false;
};

std::string Limit(double v, JointType type) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream s;
  if (type == JointType::kPrismatic) s << std::fixed << std::setprecision(3) << v << " m";
  else s << std::fixed << std::setprecision(1) << v * 180.0 / M_PI << " deg";
  return s.str();
}

std::string Speed(double v, JointType type) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream s;
  if (type == JointType::kPrismatic) s << std::fixed << std::setprecision(3) << v << " m/s";
  else s << std::fixed << std::setprecision(1) << v * 180.0 / M_PI << " deg/s";
  return s.str();
}

void Run(const ModelInfoArgs& args) {
  UrdfLoadOptions options;
  options.package_paths = args.package_paths;
  options.tcp_link = args.tcp;
  const RobotModel model = LoadUrdf(args.urdf, options);
  if (args.json) {
    nlohmann::json j;
    j["name"] = model.name();
    j["file"] = args.urdf;
    j["num_positions"] = model.num_positions();
    j["num_actuated"] = model.num_actuated();
    j["tcp_link"] = model.link(model.tcp_link()).name;
    j["root_link"] = model.link(model.root_link()).name;
    j["joints"] = nlohmann::json::array();
    for (const auto& jt : model.joints()) {
      j["joints"].push_back({{"name", jt.name}, {"type", ToString(jt.type)}, {"passive", jt.passive},
                             {"parent", model.link(jt.parent_link).name}, {"child", model.link(jt.child_link).name},
                             {"lower", Number(jt.lower)}, {"upper", Number(jt.upper)},
                             {"max_velocity", Number(jt.max_velocity)}, {"q_index", jt.q_index},
                             {"axis", Vec3(jt.axis_J)}});
    }
    j["links"] = nlohmann::json::array();
    for (const auto& l : model.links()) {
      nlohmann::json meshes = nlohmann::json::array();
      for (const auto& s : l.collision_sources) meshes.push_back({{"source", s.description}, {"path", s.path}, {"triangles", s.triangles}});
      j["links"].push_back({{"name", l.name},
                            {"mesh", l.collision_sources.empty() ? nlohmann::json(nullptr) : nlohmann::json(l.collision_sources.front().description)},
                            {"triangles", l.collision_mesh.num_triangles()},
                            {"vertices", l.collision_mesh.num_vertices()},
                            {"area_m2", l.collision_mesh.empty() ? 0.0 : l.collision_mesh.Area()},
                            {"from_visual", l.collision_from_visual},
                            {"sources", meshes}});
    }
    j["warnings"] = model.warnings();
    std::cout << j.dump(2) << "\n";
    return;
  }
  for (const auto& w : model.warnings()) std::cerr << "craneguard: warning: " << args.urdf << ": " << w << "\n";
  std::cout << "robot " << model.name() << " (" << args.urdf << ")\n"
            << "  " << model.num_positions() << " movable joints: " << model.num_actuated() << " actuated, "
            << model.num_positions() - model.num_actuated() << " passive; TCP link '"
            << model.link(model.tcp_link()).name << "'\n\n";
  std::cout << std::left << std::setw(24) << "joint" << std::setw(11) << "type" << std::setw(9) << "role"
            << std::setw(14) << "lower" << std::setw(14) << "upper" << "max speed\n";
  for (const auto& jt : model.joints()) {
    std::cout << std::left << std::setw(24) << jt.name << std::setw(11) << ToString(jt.type) << std::setw(9)
              << (jt.is_movable() ? (jt.passive ? "passive" : "actuated") : "-") << std::setw(14)
              << Limit(jt.lower, jt.type) << std::setw(14) << Limit(jt.upper, jt.type) << Speed(jt.max_velocity, jt.type)
              << "\n";
  }
  std::cout << "\n" << std::left << std::setw(24) << "link" << std::setw(11) << "triangles" << std::setw(12) << "area m^2"
            << "collision geometry\n";
  for (const auto& l : model.links()) {
    std::string src;
    for (const auto& s : l.collision_sources) src += (src.empty() ? "" : ", ") + s.description;
    if (l.collision_from_visual) src += " (visual)";
    std::cout << std::left << std::setw(24) << l.name << std::setw(11) << l.collision_mesh.num_triangles()
              << std::setw(12) << std::fixed << std::setprecision(3) << (l.collision_mesh.empty() ? 0.0 : l.collision_mesh.Area())
              << (src.empty() ? "-" : src) << "\n";
  }
}

}  // namespace

void AddModelInfoCommand(CLI::App* app) {
  auto args = std::make_shared<ModelInfoArgs>();
  CLI::App* cmd = app->add_subcommand("model-info", "Show a robot description's joints, limits and link meshes");
  cmd->add_option("urdf", args->urdf, "URDF file")->required();
  cmd->add_option("--package-path", args->package_paths, "Folder to search for package:// URIs (repeatable)");
  cmd->add_option("--tcp", args->tcp, "Link whose origin is the TCP (overrides the URDF)");
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args] { Run(*args); });
}

}  // namespace craneguard::tools
