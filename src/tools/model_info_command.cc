// craneguard model-info URDF: joints, limits, links and their collision meshes.

#include <algorithm>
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
                             {"declared_lower", Number(jt.declared_lower)}, {"declared_upper", Number(jt.declared_upper)},
                             {"declared_max_velocity", Number(jt.declared_max_velocity)}, {"narrowed_by", jt.narrowed_by},
                             {"axis", Vec3(jt.axis_J)},
                             {"mimic", jt.is_mimic() && jt.is_movable()
                                           ? nlohmann::json{{"joint", jt.mimic_joint}, {"multiplier", jt.mimic_multiplier},
                                                            {"offset", jt.mimic_offset}}
                                           : nlohmann::json(nullptr)}});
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
  int mimics = 0;
  std::size_t width = 24;  // the name column: the longest joint or link name, at least 23 characters
  for (const auto& jt : model.joints()) {
    mimics += jt.is_movable() && jt.is_mimic() ? 1 : 0;
    width = std::max(width, jt.name.size() + 2);
  }
  for (const auto& l : model.links()) width = std::max(width, l.name.size() + 2);
  const int w = static_cast<int>(width);
  std::cout << "robot " << model.name() << " (" << args.urdf << ")\n"
            << "  " << model.num_positions() << " movable joints: " << model.num_actuated() << " actuated, "
            << model.num_positions() - model.num_actuated() << " passive";
  if (mimics > 0) std::cout << "; " << mimics << " mimic joint" << (mimics == 1 ? "" : "s") << " following them";
  std::cout << "; TCP link '" << model.link(model.tcp_link()).name << "'\n\n";
  std::cout << std::left << std::setw(w) << "joint" << std::setw(11) << "type" << std::setw(9) << "role"
            << std::setw(14) << "lower" << std::setw(14) << "upper" << "max speed\n";
  for (const auto& jt : model.joints()) {
    const char* role = !jt.is_movable() ? "-" : jt.is_mimic() ? "mimic" : jt.passive ? "passive" : "actuated";
    std::cout << std::left << std::setw(w) << jt.name << std::setw(11) << ToString(jt.type) << std::setw(9) << role
              << std::setw(14) << Limit(jt.lower, jt.type) << std::setw(14) << Limit(jt.upper, jt.type)
              << Speed(jt.max_velocity, jt.type) << "\n";
  }
  if (mimics > 0) {
    std::cout << "\nmimic joints (position = multiplier * leader + offset)\n";
    for (const auto& jt : model.joints()) {
      if (!jt.is_movable() || !jt.is_mimic()) continue;
      std::cout << "  " << jt.name << " = " << jt.mimic_multiplier << " * " << jt.mimic_joint;
      if (jt.mimic_offset != 0) std::cout << (jt.mimic_offset < 0 ? " - " : " + ") << std::abs(jt.mimic_offset);
      const std::string& source = model.joint(model.joint_of_position(jt.source_q_index)).name;
      if (source != jt.mimic_joint) std::cout << "  (= " << jt.source_multiplier << " * " << source << " + " << jt.source_offset << ")";
      std::cout << "\n";
    }
    // A mimic joint's stop stops its leader: the leader's range and speed above are the ones in
    // force, narrowed from what the description declares.
    bool header = false;
    for (const auto& jt : model.joints()) {
      if (jt.narrowed_by.empty()) continue;
      if (!header) std::cout << "\nlimits narrowed so every mimic joint stays within its own (declared in the file)\n";
      header = true;
      std::string by;
      for (const auto& n : jt.narrowed_by) by += (by.empty() ? "" : ", ") + n;
      std::cout << "  " << jt.name << ": " << Limit(jt.lower, jt.type) << " to " << Limit(jt.upper, jt.type) << ", "
                << Speed(jt.max_velocity, jt.type) << " (declared " << Limit(jt.declared_lower, jt.type) << " to "
                << Limit(jt.declared_upper, jt.type) << ", " << Speed(jt.declared_max_velocity, jt.type) << "), by " << by << "\n";
    }
  }
  std::cout << "\n" << std::left << std::setw(w) << "link" << std::setw(11) << "triangles" << std::setw(12) << "area m^2"
            << "collision geometry\n";
  for (const auto& l : model.links()) {
    std::string src;
    for (const auto& s : l.collision_sources) src += (src.empty() ? "" : ", ") + s.description;
    if (l.collision_from_visual) src += " (visual)";
    std::cout << std::left << std::setw(w) << l.name << std::setw(11) << l.collision_mesh.num_triangles()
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
