// Robot models (URDF + meshes), forward kinematics and link sampling.

#include <memory>
#include <optional>

#include "bindings.h"
#include "conversions.h"
#include "craneguard/common/error.h"
#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/surface_sampler.h"
#include "craneguard/model/urdf_loader.h"

namespace craneguard::python {

namespace {

SamplerOptions MakeSamplerOptions(int num_points, uint64_t seed, int candidates_per_point, double covering_tolerance_m) {
  SamplerOptions o;
  o.num_points = num_points;
  o.seed = seed;
  o.candidates_per_point = candidates_per_point;
  o.covering_tolerance_m = covering_tolerance_m;
  return o;
}

int LinkIndex(const RobotModel& model, const py::handle& link) {
  if (py::isinstance<py::str>(link)) {
    const std::string name = link.cast<std::string>();
    const int i = model.FindLink(name);
    if (i < 0) throw ArgumentError("link '" + name + "': not a link of " + model.name());
    return i;
  }
  const int i = link.cast<int>();
  if (i < 0 || i >= model.num_links())
    throw ArgumentError("link " + std::to_string(i) + ": out of range [0, " + std::to_string(model.num_links()) + ")");
  return i;
}

// Forward kinematics at q; @throws ArgumentError naming the size or the non-finite value.
KinematicsData PosedKinematics(const RobotModel& model, const py::handle& q_object, const py::handle& X_WR) {
  const Eigen::VectorXd q = VectorFromPython(q_object, "q");
  KinematicsData data(model);
  if (!X_WR.is_none()) data.X_WR = PoseFromPython(X_WR, "X_WR");
  switch (ComputeForwardKinematics(model, q, &data)) {
    case KinematicsStatus::kOk: break;
    case KinematicsStatus::kWrongSize:
      throw ArgumentError("q: expected " + std::to_string(model.num_positions()) + " joint positions, got " + std::to_string(q.size()));
    default: throw ArgumentError("q: every joint position must be finite");
  }
  return data;
}

}  // namespace

void BindModel(py::module_& m) {
  py::class_<Joint>(m, "Joint", "A joint of the robot model (read-only).")
      .def_readonly("name", &Joint::name)
      .def_property_readonly("type", [](const Joint& j) { return std::string(ToString(j.type)); }, "'fixed', 'revolute', 'continuous' or 'prismatic'.")
      .def_readonly("parent_link", &Joint::parent_link, "Index of the parent link.")
      .def_readonly("child_link", &Joint::child_link, "Index of the child link.")
      .def_property_readonly("X_PJ", [](const Joint& j) { return PoseToNumpy(j.X_PJ); }, "4×4 pose of the joint frame J in the parent link frame P.")
      .def_property_readonly("axis_J", [](const Joint& j) { return Vector3ToNumpy(j.axis_J); }, "Unit axis in J.")
      .def_readonly("lower", &Joint::lower, "rad or m, in force; -inf for continuous joints. A leader's is narrowed so its mimic joints keep their own limits.")
      .def_readonly("upper", &Joint::upper, "rad or m, in force; +inf for continuous joints.")
      .def_readonly("max_velocity", &Joint::max_velocity, "rad/s or m/s, in force; +inf when the description gives none.")
      .def_readonly("declared_lower", &Joint::declared_lower, "rad or m, as the description declares it (before narrowing).")
      .def_readonly("declared_upper", &Joint::declared_upper, "rad or m, as the description declares it.")
      .def_readonly("declared_max_velocity", &Joint::declared_max_velocity, "rad/s or m/s, as the description declares it.")
      .def_readonly("narrowed_by", &Joint::narrowed_by, "The mimic joints whose own limits narrowed this joint's range or speed.")
      .def_readonly("passive", &Joint::passive, "Not actuated; read from a sensor (the grabber's free swing axes).")
      .def_readonly("q_index", &Joint::q_index, "Position in the full joint vector q; -1 for fixed and mimic joints.")
      .def_readonly("actuated_index", &Joint::actuated_index, "Position in the actuated subset (q_dot); -1 for fixed, passive or mimic joints.")
      .def_property_readonly("mimic_joint", [](const Joint& j) -> std::optional<std::string> {
        if (!j.is_movable() || !j.is_mimic()) return std::nullopt;
        return j.mimic_joint;
      }, "The joint a mimic joint follows (URDF <mimic>), or None.")
      .def_readonly("mimic_multiplier", &Joint::mimic_multiplier, "A mimic joint's position is multiplier * leader + offset.")
      .def_readonly("mimic_offset", &Joint::mimic_offset, "rad or m.")
      .def("__repr__", [](const Joint& j) { return "<craneguard.Joint '" + j.name + "' " + ToString(j.type) + ">"; });

  py::class_<GeometrySource>(m, "GeometrySource", "One file or primitive of a link's collision geometry.")
      .def_readonly("description", &GeometrySource::description, "The URI, or e.g. 'box 0.1 0.2 0.3'.")
      .def_readonly("path", &GeometrySource::path, "Resolved file path; empty for primitives.")
      .def_readonly("triangles", &GeometrySource::triangles);

  py::class_<Link>(m, "Link", "A link of the robot model (read-only).")
      .def_readonly("name", &Link::name)
      .def_readonly("parent_joint", &Link::parent_joint, "Index of the joint above it; -1 for the root.")
      .def_readonly("collision_mesh", &Link::collision_mesh, "All collision geometry in the link frame L, meters.")
      .def_readonly("collision_sources", &Link::collision_sources)
      .def_readonly("collision_from_visual", &Link::collision_from_visual, "No <collision>, so the <visual> geometry stands in.")
      .def("__repr__", [](const Link& l) { return "<craneguard.Link '" + l.name + "'>"; });

  py::class_<RobotModel, std::shared_ptr<RobotModel>>(m, "RobotModel", "A loaded robot: links, joints, limits, collision meshes. Immutable.")
      .def_property_readonly("name", &RobotModel::name)
      .def_property_readonly("num_links", &RobotModel::num_links)
      .def_property_readonly("num_joints", &RobotModel::num_joints)
      .def_property_readonly("num_positions", &RobotModel::num_positions, "Size of the full joint vector q (actuated and passive).")
      .def_property_readonly("num_actuated", &RobotModel::num_actuated, "Number of actuated joints (the size of q_dot commands).")
      .def_property_readonly("tcp_link", [](const RobotModel& r) { return r.link(r.tcp_link()).name; }, "Name of the tool-centre-point link G.")
      .def_property_readonly("root_link", [](const RobotModel& r) { return r.link(r.root_link()).name; })
      .def_property_readonly("links", &RobotModel::links, "Every Link, in model order.")
      .def_property_readonly("joints", &RobotModel::joints, "Every Joint, parents before children.")
      .def_property_readonly("link_names", [](const RobotModel& r) {
        std::vector<std::string> n;
        for (const Link& l : r.links()) n.push_back(l.name);
        return n;
      }, "Link names in model order (the rows of link_poses).")
      .def_property_readonly("position_names", [](const RobotModel& r) {
        std::vector<std::string> n;
        for (int i = 0; i < r.num_positions(); ++i) n.push_back(r.joint(r.joint_of_position(i)).name);
        return n;
      }, "The joint of each entry of q.")
      .def_property_readonly("actuated_names", [](const RobotModel& r) {
        std::vector<std::string> n(static_cast<std::size_t>(r.num_actuated()));
        for (const Joint& j : r.joints())
          if (j.actuated_index >= 0) n[static_cast<std::size_t>(j.actuated_index)] = j.name;
        return n;
      }, "The joint of each entry of a q_dot command.")
      .def_property_readonly("lower_limits", [](const RobotModel& r) { return VectorToNumpy(r.lower_limits()); }, "Over the full q (-inf where unlimited).")
      .def_property_readonly("upper_limits", [](const RobotModel& r) { return VectorToNumpy(r.upper_limits()); }, "Over the full q (+inf where unlimited).")
      .def_property_readonly("velocity_limits", [](const RobotModel& r) { return VectorToNumpy(r.velocity_limits()); }, "Over the full q.")
      .def_property_readonly("warnings", &RobotModel::warnings, "Non-fatal problems met while loading.")
      .def("find_link", &RobotModel::FindLink, py::arg("name"), "Index of the link with that name, or -1.")
      .def("find_joint", &RobotModel::FindJoint, py::arg("name"), "Index of the joint with that name, or -1.")
      .def("link", [](const RobotModel& r, const py::handle& l) { return r.link(LinkIndex(r, l)); }, py::arg("link"),
           "The Link with that name or index (a copy).")
      .def("__repr__", [](const RobotModel& r) {
        return "<craneguard.RobotModel '" + r.name() + "': " + std::to_string(r.num_links()) + " links, " + std::to_string(r.num_positions()) +
               " positions, " + std::to_string(r.num_actuated()) + " actuated>";
      });

  m.def("load_robot", [](const std::string& path, std::vector<std::string> package_paths, bool use_ros_package_path, std::string tcp_link,
                          bool load_geometry) {
          UrdfLoadOptions o;
          o.package_paths = std::move(package_paths);
          o.use_ros_package_path = use_ros_package_path;
          o.tcp_link = std::move(tcp_link);
          o.load_geometry = load_geometry;
          return std::make_shared<RobotModel>(LoadUrdf(path, o));
        }, py::arg("path"), py::arg("package_paths") = std::vector<std::string>{}, py::arg("use_ros_package_path") = true,
        py::arg("tcp_link") = "", py::arg("load_geometry") = true,
        R"doc(Loads a robot from a URDF file and its collision meshes (assimp). package:// URIs are found in
package_paths, ROS_PACKAGE_PATH and the URDF's own package. tcp_link overrides the file's
<craneguard><tcp/> element. Raises LoadError naming the file (and line, element or URI).)doc");

  m.def("forward_kinematics", [](const RobotModel& model, const py::handle& q, const py::handle& X_WR) {
          const KinematicsData data = PosedKinematics(model, q, X_WR);
          py::array_t<double> poses({static_cast<py::ssize_t>(model.num_links()), py::ssize_t{4}, py::ssize_t{4}});
          for (int i = 0; i < model.num_links(); ++i)
            Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(poses.mutable_data(i)) = data.X_WL[static_cast<std::size_t>(i)].matrix();
          return poses;
        }, py::arg("model"), py::arg("q"), py::arg("X_WR") = py::none(),
        "X_WL of every link for the full joint vector q: an (num_links, 4, 4) array (rows follow model.link_names). X_WR places the root in W (identity by default). Raises ArgumentError for a wrong size or non-finite q.");
  m.def("tcp_position", [](const RobotModel& model, const py::handle& q, const py::handle& X_WR) {
          return Vector3ToNumpy(TcpPosition(model, PosedKinematics(model, q, X_WR)));
        }, py::arg("model"), py::arg("q"), py::arg("X_WR") = py::none(), "p_WG, the tool centre point in W for q.");
  m.def("tcp_jacobian", [](const RobotModel& model, const py::handle& q, const py::handle& X_WR) {
          const KinematicsData data = PosedKinematics(model, q, X_WR);
          Eigen::Matrix3Xd J(3, model.num_actuated());
          ComputeTcpJacobian(model, data, J);
          py::array_t<double> a({py::ssize_t{3}, static_cast<py::ssize_t>(model.num_actuated())});
          Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>>(a.mutable_data(), 3, model.num_actuated()) = J;
          return a;
        }, py::arg("model"), py::arg("q"), py::arg("X_WR") = py::none(), "J_G (3 × num_actuated): the TCP velocity per actuated joint velocity.");

  py::class_<SampledSurface>(m, "SampledSurface", "A mesh surface sampled into exactly N points.")
      .def_readonly("cloud", &SampledSurface::cloud, "The points, in the mesh's frame.")
      .def_readonly("covering_radius_m", &SampledSurface::covering_radius_m,
                    "Proven upper bound on the distance from any surface point to its nearest sample, m (conservative\n"
                    "subdivision of every triangle, within covering_tolerance_m of the exact value).")
      .def_readonly("covering_radius_lower_m", &SampledSurface::covering_radius_lower_m,
                    "A distance some surface point really has to its nearest sample, m (the exact radius lies between).")
      .def_readonly("surface_area_m2", &SampledSurface::surface_area_m2);
  py::class_<LinkCloud>(m, "LinkCloud", "One link's sample, in the link frame L.")
      .def_readonly("link", &LinkCloud::link, "Model link index.")
      .def_readonly("link_name", &LinkCloud::link_name)
      .def_readonly("surface", &LinkCloud::surface)
      .def_property_readonly("cloud", [](const LinkCloud& l) -> const PointCloud& { return l.surface.cloud; }, py::return_value_policy::reference_internal,
                             "The link's points (surface.cloud).")
      .def("__repr__", [](const LinkCloud& l) {
        return "<craneguard.LinkCloud '" + l.link_name + "': " + std::to_string(l.surface.cloud.size()) + " points, covering radius " +
               std::to_string(l.surface.covering_radius_m) + " m>";
      });

  m.def("sample_surface", [](const TriangleMesh& mesh, int num_points, uint64_t seed, int candidates_per_point, double covering_tolerance_m) {
          return SampleSurface(mesh, MakeSamplerOptions(num_points, seed, candidates_per_point, covering_tolerance_m));
        }, py::arg("mesh"), py::arg("num_points") = 1000, py::arg("seed") = 1, py::arg("candidates_per_point") = 24,
        py::arg("covering_tolerance_m") = 2e-4,
        "Samples exactly num_points on the mesh surface (area-weighted candidates, farthest-point selection), seeded; with its covering radius.");
  m.def("sample_robot", [](const RobotModel& model, int num_points, uint64_t seed, int candidates_per_point, double covering_tolerance_m) {
          return SampleRobot(model, MakeSamplerOptions(num_points, seed, candidates_per_point, covering_tolerance_m));
        }, py::arg("model"), py::arg("num_points") = 1000, py::arg("seed") = 1, py::arg("candidates_per_point") = 24,
        py::arg("covering_tolerance_m") = 2e-4,
        "Samples every link with collision geometry (as `craneguard sample` does): a list of LinkCloud, each in its link frame.");
}

}  // namespace craneguard::python
