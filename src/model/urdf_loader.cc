#include "craneguard/model/urdf_loader.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string_view>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <console_bridge/console.h>
#include <tinyxml2.h>
#include <urdf_parser/urdf_parser.h>

#include "common/input_file.h"
#include "common/number_text.h"
#include "model/urdf_parse.h"
#include "model/urdf_xml_check.h"
#include "craneguard/common/error.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/model/package_resolver.h"

namespace craneguard {
namespace {

using internal::NumberText;

// urdfdom reports why it rejected a file only through console_bridge; keep the last error.
class CapturingOutputHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level < console_bridge::CONSOLE_BRIDGE_LOG_ERROR) return;
    if (!errors.empty()) errors += "; ";
    if (errors.size() < 2000) errors += text;
  }
  std::string errors;  // every error urdfdom reported, in order (it names the element first)
};

Eigen::Isometry3d ToIsometry(const urdf::Pose& pose) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() << pose.position.x, pose.position.y, pose.position.z;
  X.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return X;
}

struct CraneguardExtension {
  std::string tcp_link;
  std::vector<std::pair<std::string, int>> passive;  // joint name, line
};

CraneguardExtension ReadExtension(const tinyxml2::XMLDocument& doc, const std::string& path) {
  CraneguardExtension ext;
  const auto* robot = doc.FirstChildElement("robot");
  if (!robot) throw LoadError(path, "no <robot> element");
  for (const auto* cg = robot->FirstChildElement("craneguard"); cg; cg = cg->NextSiblingElement("craneguard")) {
    for (const auto* e = cg->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string where = path + ":" + std::to_string(e->GetLineNum());
      const std::string tag = e->Name();
      if (tag == "tcp") {
        const char* link = e->Attribute("link");
        if (!link) throw LoadError(where, "<tcp> needs a link attribute");
        ext.tcp_link = link;
      } else if (tag == "passive") {
        const char* joint = e->Attribute("joint");
        if (!joint) throw LoadError(where, "<passive> needs a joint attribute");
        ext.passive.emplace_back(joint, e->GetLineNum());
      } else {
        throw LoadError(where, "unknown element <" + tag + "> in <craneguard> (expected <tcp> or <passive>)");
      }
    }
  }
  return ext;
}

// "file.urdf:LINE" of the <TAG name="NAME"> element, or just the file when it is not found.
std::string ElementWhere(const tinyxml2::XMLDocument& doc, const std::string& path, const char* tag, const std::string& name) {
  if (const auto* robot = doc.FirstChildElement("robot"))
    for (const auto* e = robot->FirstChildElement(tag); e; e = e->NextSiblingElement(tag))
      if (const char* n = e->Attribute("name"); n && name == n) return path + ":" + std::to_string(e->GetLineNum());
  return path;
}

// A size the geometry needs: > 0 and at most kMaxModelLength_m, else an error naming the link.
void CheckSize(double v, const char* what, const std::string& where, const std::string& link_name) {
  if (!(v > 0 && v <= kMaxModelLength_m))
    throw LoadError(where, "link '" + link_name + "': " + what + " " + NumberText(v) + " must be a number > 0 m and at most " +
                               NumberText(kMaxModelLength_m) + " m");
}

// An origin: finite, its offset at most kMaxModelLength_m.
void CheckOrigin(const Eigen::Isometry3d& X, const std::string& what, const std::string& where) {
  if (!X.matrix().allFinite()) throw LoadError(where, what + " is not finite");
  if (!(X.translation().norm() <= kMaxModelLength_m))
    throw LoadError(where, what + " is " + NumberText(X.translation().norm()) + " m from its parent, beyond the " +
                               NumberText(kMaxModelLength_m) + " m a model may span (check the unit)");
}

TriangleMesh GeometryMesh(const urdf::Geometry& g, const std::string& urdf_path, PackageResolver* resolver,
                          GeometrySource* source, const std::string& link_name, const std::string& where) {
  switch (g.type) {
    case urdf::Geometry::BOX: {
      const auto& b = static_cast<const urdf::Box&>(g);
      CheckSize(b.dim.x, "box size x", where, link_name);
      CheckSize(b.dim.y, "box size y", where, link_name);
      CheckSize(b.dim.z, "box size z", where, link_name);
      source->description = "box " + NumberText(b.dim.x) + " " + NumberText(b.dim.y) + " " + NumberText(b.dim.z);
      return MakeBoxMesh({b.dim.x, b.dim.y, b.dim.z});
    }
    case urdf::Geometry::CYLINDER: {
      const auto& c = static_cast<const urdf::Cylinder&>(g);
      CheckSize(c.radius, "cylinder radius", where, link_name);
      CheckSize(c.length, "cylinder length", where, link_name);
      source->description = "cylinder r=" + NumberText(c.radius) + " l=" + NumberText(c.length);
      return MakeCylinderMesh(c.radius, c.length);
    }
    case urdf::Geometry::SPHERE: {
      const auto& s = static_cast<const urdf::Sphere&>(g);
      CheckSize(s.radius, "sphere radius", where, link_name);
      source->description = "sphere r=" + NumberText(s.radius);
      return MakeSphereMesh(s.radius);
    }
    case urdf::Geometry::MESH: {
      const auto& m = static_cast<const urdf::Mesh&>(g);
      for (const double k : {m.scale.x, m.scale.y, m.scale.z})
        if (!std::isfinite(k) || k == 0)
          throw LoadError(where, "link '" + link_name + "': mesh scale " + NumberText(m.scale.x) + " " +
                                     NumberText(m.scale.y) + " " + NumberText(m.scale.z) +
                                     " must be finite and non-zero");
      source->description = m.filename;
      source->path = resolver->Resolve(m.filename, urdf_path);
      TriangleMesh mesh;
      try {
        mesh = LoadMesh(source->path);
      } catch (const LoadError& e) {
        throw LoadError(where, "link '" + link_name + "': " + e.what());
      }
      const Eigen::Vector3d scale(m.scale.x, m.scale.y, m.scale.z);
      mesh.vertices = scale.asDiagonal() * mesh.vertices;
      if (mesh.vertices.cols() > 0) {
        const double reach_m = mesh.vertices.colwise().norm().maxCoeff();
        if (!(reach_m <= kMaxModelLength_m))
          throw LoadError(where, "link '" + link_name + "': mesh '" + m.filename + "' reaches " + NumberText(reach_m) +
                                     " m from the link after its scale, beyond the " + NumberText(kMaxModelLength_m) +
                                     " m a model may span (check the scale: a mesh in millimetres needs scale 0.001)");
      }
      return mesh;
    }
  }
  return {};
}

// True when any element below `e` (or `e`) is a xacro macro element (xacro:include, xacro:macro, …).
bool HasXacroElement(const tinyxml2::XMLElement* e, int depth = 0) {
  for (; e != nullptr; e = e->NextSiblingElement()) {
    if (std::string_view(e->Name()).starts_with("xacro:")) return true;
    if (depth < 64 && HasXacroElement(e->FirstChildElement(), depth + 1)) return true;
  }
  return false;
}

// urdfdom rejects xacro with "No link elements found" or "joint xml is not initialized
// correctly", which does not tell the user the file needs expanding first.
void RefuseXacro(const tinyxml2::XMLDocument& doc, const std::string& path) {
  const tinyxml2::XMLElement* root = doc.RootElement();
  const bool by_name = std::filesystem::path(path).extension() == ".xacro";
  // (Expanded URDFs keep the xmlns:xacro attribute, so the namespace alone proves nothing.)
  if (by_name || HasXacroElement(root)) {
    throw LoadError(path, "a xacro file (URDF with macros), which must be expanded to plain URDF first: run `xacro " +
                              std::filesystem::path(path).filename().string() +
                              " > robot.urdf` (ROS's xacro, or `pip install xacro`) and load robot.urdf");
  }
}

// A movable joint's <mimic>: its leader is another movable joint of the robot, its numbers are
// finite, and following leaders from it ends at an independent joint (no loop). Errors name the
// file and line of the mimic joint (RobotModel resolves the chain).
void CheckMimic(const urdf::ModelInterface& robot, const tinyxml2::XMLDocument& doc, const std::string& path, const Joint& j) {
  const std::string where = ElementWhere(doc, path, "joint", j.name);
  if (j.passive) throw LoadError(where, "joint '" + j.name + "' mimics '" + j.mimic_joint + "' and cannot also be passive");
  if (!std::isfinite(j.mimic_multiplier) || !std::isfinite(j.mimic_offset))
    throw LoadError(where, "joint '" + j.name + "': <mimic> multiplier " + NumberText(j.mimic_multiplier) + " and offset " +
                               NumberText(j.mimic_offset) + " must be finite");
  std::vector<std::string> chain{j.name};
  for (urdf::JointConstSharedPtr at = robot.getJoint(j.name); at && at->mimic;) {
    const std::string& leader = at->mimic->joint_name;
    if (leader == at->name)
      throw LoadError(ElementWhere(doc, path, "joint", at->name), "joint '" + at->name + "' mimics itself");
    const urdf::JointConstSharedPtr next = robot.getJoint(leader);
    if (!next)
      throw LoadError(ElementWhere(doc, path, "joint", at->name),
                      "joint '" + at->name + "': <mimic joint=\"" + leader + "\"> names no joint of the robot");
    if (next->type == urdf::Joint::FIXED)
      throw LoadError(ElementWhere(doc, path, "joint", at->name), "joint '" + at->name + "' mimics '" + leader + "', a fixed joint");
    const bool loop = std::find(chain.begin(), chain.end(), leader) != chain.end();
    chain.push_back(leader);
    if (loop) {
      std::string text;
      for (const auto& n : chain) text += (text.empty() ? "" : " -> ") + n;
      throw LoadError(where, "the mimic chain from joint '" + j.name + "' comes back on itself (" + text + ")");
    }
    at = next;
  }
}

}  // namespace

RobotModel LoadUrdf(const std::string& path, const UrdfLoadOptions& options) {
  return internal::ParseUrdf(internal::ReadInputFile(path, internal::kMaxUrdfBytes, "a URDF file"), path, options);
}

RobotModel internal::ParseUrdf(const std::string& xml, const std::string& path, const UrdfLoadOptions& options) {

  // expat first: urdfdom's XML parser must see only well-formed UTF-8 (urdf_xml_check.h).
  internal::CheckUrdfXml(xml, path);
  // tinyxml2 reads the <craneguard> extension and the lines of elements, which urdfdom does not.
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.c_str(), xml.size()) != tinyxml2::XML_SUCCESS) {
    throw LoadError(path + ":" + std::to_string(doc.ErrorLineNum()),
                    std::string("not well-formed XML: ") + doc.ErrorName() + (doc.ErrorStr() ? std::string(" (") + doc.ErrorStr() + ")" : ""));
  }
  RefuseXacro(doc, path);
  const CraneguardExtension ext = ReadExtension(doc, path);

  CapturingOutputHandler capture;
  console_bridge::OutputHandler* previous = console_bridge::getOutputHandler();
  console_bridge::useOutputHandler(&capture);
  const urdf::ModelInterfaceSharedPtr urdf_model = urdf::parseURDF(xml);
  console_bridge::useOutputHandler(previous);
  if (!urdf_model) throw LoadError(path, "not a valid URDF: " + (capture.errors.empty() ? "rejected by urdfdom" : capture.errors));

  std::vector<Link> links;
  std::map<std::string, int> link_index;
  for (const auto& [name, l] : urdf_model->links_) {
    link_index[name] = static_cast<int>(links.size());
    links.push_back(Link{name, -1, {}, {}, false});
  }

  std::set<std::string> passive_names;
  for (const auto& [name, line] : ext.passive) {
    if (!urdf_model->getJoint(name))
      throw LoadError(path + ":" + std::to_string(line), "<passive joint=\"" + name + "\"> names no joint of the robot");
    passive_names.insert(name);
  }

  std::vector<Joint> joints;
  std::vector<std::string> mimic_warnings;
  for (const auto& [name, uj] : urdf_model->joints_) {
    const std::string where = ElementWhere(doc, path, "joint", name);
    Joint j;
    j.name = name;
    switch (uj->type) {
      case urdf::Joint::FIXED: j.type = JointType::kFixed; break;
      case urdf::Joint::REVOLUTE: j.type = JointType::kRevolute; break;
      case urdf::Joint::CONTINUOUS: j.type = JointType::kContinuous; break;
      case urdf::Joint::PRISMATIC: j.type = JointType::kPrismatic; break;
      default:
        throw LoadError(path, "joint '" + name + "': floating and planar joints are not supported (use fixed, revolute, continuous or prismatic)");
    }
    j.parent_link = link_index.at(uj->parent_link_name);
    j.child_link = link_index.at(uj->child_link_name);
    j.X_PJ = ToIsometry(uj->parent_to_joint_origin_transform);
    j.axis_J << uj->axis.x, uj->axis.y, uj->axis.z;
    CheckOrigin(j.X_PJ, "joint '" + name + "': <origin>", where);
    if (!j.axis_J.allFinite()) throw LoadError(where, "joint '" + name + "': <axis> is not finite");
    if (j.is_movable() && j.axis_J.norm() < 1e-12) throw LoadError(where, "joint '" + name + "' has a zero axis");
    j.lower = -std::numeric_limits<double>::infinity();
    j.upper = std::numeric_limits<double>::infinity();
    j.max_velocity = std::numeric_limits<double>::infinity();
    if (uj->limits) {
      if (j.type == JointType::kRevolute || j.type == JointType::kPrismatic) {
        j.lower = uj->limits->lower;
        j.upper = uj->limits->upper;
        if (!(j.lower <= j.upper))
          throw LoadError(where, "joint '" + name + "': lower limit " + NumberText(j.lower) + " above upper limit " + NumberText(j.upper));
        if (j.type == JointType::kPrismatic && !(std::abs(j.lower) <= kMaxModelLength_m && std::abs(j.upper) <= kMaxModelLength_m))
          throw LoadError(where, "joint '" + name + "': prismatic limits " + NumberText(j.lower) + " .. " + NumberText(j.upper) +
                                     " m reach beyond the " + NumberText(kMaxModelLength_m) + " m a model may span");
      }
      if (!(uj->limits->velocity >= 0))
        throw LoadError(where, "joint '" + name + "': velocity limit " + NumberText(uj->limits->velocity) +
                                   " must be ≥ 0 (0: none given)");
      if (uj->limits->velocity > 0) j.max_velocity = uj->limits->velocity;
    }
    j.passive = passive_names.count(name) > 0;
    if (j.passive && !j.is_movable()) throw LoadError(path, "joint '" + name + "' is fixed and cannot be passive");
    if (uj->mimic && j.is_movable()) {
      j.mimic_joint = uj->mimic->joint_name;
      j.mimic_multiplier = uj->mimic->multiplier;
      j.mimic_offset = uj->mimic->offset;
      CheckMimic(*urdf_model, doc, path, j);
    } else if (uj->mimic) {
      mimic_warnings.push_back("joint '" + name + "' is fixed; its <mimic> is ignored");
    }
    joints.push_back(j);
  }

  std::vector<std::string> warnings = std::move(mimic_warnings);
  if (options.load_geometry) {
    PackageResolver resolver(options.package_paths, options.use_ros_package_path);
    for (const auto& [name, ul] : urdf_model->links_) {
      Link& link = links[static_cast<std::size_t>(link_index[name])];
      // Missing visual meshes only matter to viewers; note them when collision geometry exists.
      for (const auto& v : ul->visual_array) {
        if (!v || !v->geometry || v->geometry->type != urdf::Geometry::MESH) continue;
        const auto& m = static_cast<const urdf::Mesh&>(*v->geometry);
        std::string resolved;
        try {
          resolved = resolver.Resolve(m.filename, path);
        } catch (const LoadError&) {
        }
        if ((resolved.empty() || !internal::PathExists(resolved)) && !ul->collision_array.empty())
          warnings.push_back("link '" + name + "': visual mesh '" + m.filename + "' not found; collision geometry is used");
      }
      // urdfdom drops a <collision> or <visual> whose geometry it cannot read (a NaN scale, a
      // malformed number) and goes on: count them in the XML, and refuse a link that lost one.
      {
        std::size_t xml_collision = 0, xml_visual = 0;
        if (const auto* robot = doc.FirstChildElement("robot"))
          for (const auto* e = robot->FirstChildElement("link"); e; e = e->NextSiblingElement("link"))
            if (const char* n = e->Attribute("name"); n && name == n) {
              for (const auto* c = e->FirstChildElement("collision"); c; c = c->NextSiblingElement("collision")) ++xml_collision;
              for (const auto* v = e->FirstChildElement("visual"); v; v = v->NextSiblingElement("visual")) ++xml_visual;
            }
        std::size_t read_collision = 0, read_visual = 0;
        for (const auto& c : ul->collision_array) read_collision += c && c->geometry ? 1 : 0;
        for (const auto& v : ul->visual_array) read_visual += v && v->geometry ? 1 : 0;
        if (read_collision < xml_collision || read_visual < xml_visual)
          throw LoadError(ElementWhere(doc, path, "link", name),
                          "link '" + name + "': a <" + (read_collision < xml_collision ? "collision" : "visual") +
                              "> geometry is invalid" + (capture.errors.empty() ? "" : " (" + capture.errors + ")"));
      }
      bool from_visual = false;
      std::vector<std::pair<const urdf::Geometry*, urdf::Pose>> geoms;
      for (const auto& c : ul->collision_array)
        if (c && c->geometry) geoms.emplace_back(c->geometry.get(), c->origin);
      if (geoms.empty()) {
        for (const auto& v : ul->visual_array)
          if (v && v->geometry) geoms.emplace_back(v->geometry.get(), v->origin);
        from_visual = !geoms.empty();
      }
      const std::string link_where = ElementWhere(doc, path, "link", name);
      for (const auto& [g, origin] : geoms) {
        GeometrySource source;
        CheckOrigin(ToIsometry(origin), "link '" + name + "': a geometry <origin>", link_where);
        const TriangleMesh part = GeometryMesh(*g, path, &resolver, &source, name, link_where);
        source.triangles = part.num_triangles();
        link.collision_mesh.Append(part, ToIsometry(origin));
        link.collision_sources.push_back(source);
      }
      link.collision_from_visual = from_visual;
      if (from_visual) warnings.push_back("link '" + name + "' has no <collision>; its <visual> geometry is used");
    }
  }

  std::string tcp = options.tcp_link.empty() ? ext.tcp_link : options.tcp_link;
  if (!tcp.empty() && !link_index.count(tcp)) throw LoadError(path, "TCP link '" + tcp + "' is not a link of the robot");
  try {
    RobotModel model(urdf_model->getName(), std::move(links), std::move(joints), tcp);
    for (auto& w : warnings) model.AddWarning(std::move(w));
    return model;
  } catch (const ArgumentError& e) {
    throw LoadError(path, e.what());
  }
}

}  // namespace craneguard
