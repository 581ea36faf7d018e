// Distance backends by name, their configuration, and pair queries.

#include <cctype>
#include <cmath>

#include "backend_holder.h"
#include "bindings.h"
#include "conversions.h"
#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/occupancy_map.h"

namespace craneguard::python {

BackendConfig BackendConfigFromPython(const py::handle& config) {
  if (config.is_none()) return ParseBackendConfig("{}", "config");
  if (py::isinstance<BackendConfig>(config)) return config.cast<BackendConfig>();
  if (py::isinstance<py::str>(config)) {
    const std::string text = config.cast<std::string>();
    bool is_name = !text.empty();
    for (unsigned char c : text) is_name = is_name && (std::isalnum(c) || c == '_');
    if (!is_name) return ParseBackendConfig(text, "yaml");
    BackendConfig named;  // a bare name: that backend with the defaults, as `--backend NAME`
    named.backend = text;
    return named;
  }
  if (py::isinstance<py::dict>(config)) {
    // JSON is YAML: the dict goes through the same parser and checks as a file's section.
    const std::string text = py::module_::import("json").attr("dumps")(config).cast<std::string>();
    return ParseBackendConfig(text, "dict");
  }
  throw ArgumentError("config: expected None, a YAML string, a dict or a BackendConfig");
}

namespace {

void BindPairResult(py::module_& m) {
  // Every status the library names, under its own name (ToString), so a status added to the
  // library appears here without a change to the bindings.
  py::enum_<DistanceStatus> status(m, "DistanceStatus", "The status of one pair query (pair_result.h documents each).");
  for (int v = 0; v <= 255; ++v) {
    const auto s = static_cast<DistanceStatus>(v);
    if (std::string(ToString(s)) != "unknown") status.value(ToString(s), s);
  }

  py::class_<PairResult> result(m, "PairResult", "The answer of one distance query between objects A and B (W: world frame; NaN: unset).");
  result.def_readonly("status", &PairResult::status)
      .def_property_readonly("status_name", [](const PairResult& r) { return std::string(ToString(r.status)); },
                             "'within_margin', 'beyond_margin', … (as the CLI's --json prints it).")
      .def_readonly("distance", &PairResult::distance, "|p_WCa − p_WCb| in m; +inf when beyond the margin.")
      .def_property_readonly("p_WCa", [](const PairResult& r) { return Vector3ToNumpy(r.p_WCa); }, "Closest point on A, in W.")
      .def_property_readonly("p_WCb", [](const PairResult& r) { return Vector3ToNumpy(r.p_WCb); }, "Closest point on B, in W.")
      .def_property_readonly("p_ACa", [](const PairResult& r) { return Vector3ToNumpy(r.p_ACa); }, "Closest point on A, in A's own frame (a georeferenced cloud's file frame).")
      .def_property_readonly("p_BCb", [](const PairResult& r) { return Vector3ToNumpy(r.p_BCb); }, "Closest point on B, in B's own frame (a georeferenced cloud's file frame).")
      .def_property_readonly("nhat_BA_W", [](const PairResult& r) { return Vector3ToNumpy(r.nhat_BA_W); }, "Unit vector from Cb to Ca in W.")
      .def_readonly("index_a", &PairResult::index_a, "Index of Ca in A's cloud; -1 for mesh or voxel results.")
      .def_readonly("index_b", &PairResult::index_b)
      .def_readonly("examined_a", &PairResult::examined_a, "Points of A the query examined.")
      .def_readonly("examined_b", &PairResult::examined_b)
      .def_property_readonly("within_margin", &PairResult::within_margin)
      .def_readonly("clearance_lower_bound_m", &PairResult::clearance_lower_bound_m,
                    "Certified lower bound on the true clearance, m: the distance (beyond the margin: the margin) minus every\n"
                    "term in clearance_terms. May be negative (contact not ruled out); NaN when nothing was computed.")
      .def_readonly("clearance_terms", &PairResult::clearance_terms, "ClearanceTerm bits: what the bound subtracted.")
      .def_property_readonly("clearance_terms_names", [](const PairResult& r) { return ClearanceTermsToString(r.clearance_terms); },
                             "'covering_a,env_spacing,env_noise', or 'none' (as the CLI's query --json prints it).")
      .def("__repr__", [](const PairResult& r) {
        return std::string("<craneguard.PairResult ") + ToString(r.status) + ", distance " + std::to_string(r.distance) +
               " m, clearance lower bound " + std::to_string(r.clearance_lower_bound_m) + " m>";
      });
}

ObjectGeometry GeometryFromPython(const py::handle& object, std::optional<TriangleMesh> mesh, std::shared_ptr<octomap::OcTree> octree,
                                  const std::string& name) {
  ObjectGeometry g;
  if (py::isinstance<ObjectGeometry>(object)) {
    g = object.cast<ObjectGeometry>();
  } else if (py::hasattr(object, "geometry") && !py::isinstance<py::array>(object)) {
    g = object.attr("geometry")().cast<ObjectGeometry>();  // an Environment
  } else {
    g.points = CloudFromPython(object, "points");
  }
  if (mesh) g.mesh = std::make_shared<const TriangleMesh>(std::move(*mesh));
  if (octree) g.octree = std::move(octree);
  if (!name.empty() || g.name.empty()) g.name = name.empty() ? "object" : name;
  return g;
}

}  // namespace

void BindDistance(py::module_& m) {
  BindPairResult(m);

  py::class_<BackendConfig>(m, "BackendConfig", "The `distance:` section of a configuration: backend name, margin and the backend's own options.")
      .def(py::init([](const py::handle& config) { return BackendConfigFromPython(config); }), py::arg("config") = py::none(),
           "From None (defaults: eobb, margin 0.3 m), a YAML string or a dict.")
      .def_readwrite("backend", &BackendConfig::backend, "The backend's name.")
      .def_readwrite("margin", &BackendConfig::margin, "Default margin of every pair, m.")
      .def_readwrite("options", &BackendConfig::options, "Every other key, as written (strings).")
      .def_readonly("source", &BackendConfig::source, "Where the section came from, for error messages.")
      .def("__repr__", [](const BackendConfig& c) { return "<craneguard.BackendConfig " + c.backend + ", margin " + std::to_string(c.margin) + " m>"; });
  m.def("load_backend_config", &LoadBackendConfig, py::arg("path"),
        "The `distance:` section of a YAML file (the whole file if it has none). Raises LoadError naming the file and key.");

  m.def("backend_names", [] {
          BackendRegistry::Global().LoadDefaultPlugins();
          return BackendRegistry::Global().names();
        }, "Names of every distance backend found (plugins on CRANEGUARD_PLUGIN_PATH, then in craneguard/plugins beside the library).");
  m.def("backend_description", [](const std::string& name) {
          BackendRegistry::Global().LoadDefaultPlugins();
          return BackendRegistry::Global().description(name);
        }, py::arg("name"), "The registered description of a backend.");
  m.def("plugin_load_errors", [] {
          BackendRegistry::Global().LoadDefaultPlugins();
          return BackendRegistry::Global().load_errors();
        }, "Plugin modules that failed to load, with why.");

  py::class_<Backend>(m, "Backend", R"doc(
A configured distance backend. Objects are added once (add_object, the initialization phase),
pairs are declared once (add_pair), then queried at any poses (query).)doc")
      .def_property_readonly("name", [](const Backend& b) { return b.get().name(); })
      .def_property_readonly("config", [](const Backend& b) { return b.config; }, "The BackendConfig it was created from.")
      .def_property_readonly("margin", [](const Backend& b) { return b.config.margin; }, "Default margin of queries, m.")
      .def("add_object", [](Backend& b, const py::handle& points, std::optional<TriangleMesh> mesh, std::shared_ptr<octomap::OcTree> octree,
                            const std::string& name) {
             const ObjectGeometry g = GeometryFromPython(points, std::move(mesh), std::move(octree), name);
             const ObjectId id = b.get().AddObject(g);
             ++b.num_objects;
             b.bounds.push_back(g.bound);
             b.X_frame_points.push_back(g.points.X_W_local);
             return id;
           }, py::arg("geometry"), py::arg("mesh") = std::nullopt, py::arg("octree") = nullptr, py::arg("name") = "",
           "Adds an object (in its own frame): an ObjectGeometry, an Environment, a PointCloud or an (N, 3) array, optionally with a TriangleMesh and/or OcTree for mesh backends. Returns its id. A georeferenced cloud's points stay relative to its local origin: a query's pose places the file's own frame (identity: the cloud where its coordinates say), as `craneguard query` does.")
      .def("update_object", [](Backend& b, ObjectId id, const py::handle& points, std::optional<TriangleMesh> mesh,
                               std::shared_ptr<octomap::OcTree> octree, const std::string& name) {
             CG_THROW_UNLESS(id >= 0 && id < b.num_objects, "object id ", id, ": the backend has objects 0 to ", b.num_objects - 1);
             const ObjectGeometry g = GeometryFromPython(points, std::move(mesh), std::move(octree), name);
             b.get().UpdateObject(id, g);
             b.bounds[static_cast<std::size_t>(id)] = g.bound;
             b.X_frame_points[static_cast<std::size_t>(id)] = g.points.X_W_local;
           }, py::arg("id"), py::arg("geometry"), py::arg("mesh") = std::nullopt, py::arg("octree") = nullptr, py::arg("name") = "",
           "Rebuilds object `id` from new geometry (a new scan).")
      .def("add_pair", [](Backend& b, ObjectId a, ObjectId o) {
             const PairId id = b.get().AddPair(a, o);
             ++b.num_pairs;
             b.pair_objects.emplace_back(a, o);
             return id;
           }, py::arg("a"), py::arg("b"), "Declares the pair (a, b) of object ids and returns its id. Raises ArgumentError for unknown ids.")
      .def("query", [](Backend& b, PairId pair, const py::handle& pose_a, const py::handle& pose_b, std::optional<double> margin) {
             CG_THROW_UNLESS(pair >= 0 && pair < b.num_pairs, "pair id ", pair, ": the backend has pairs 0 to ", b.num_pairs - 1);
             PairResult r;
             const double mg = margin.value_or(b.config.margin);
             const auto [a, o] = b.pair_objects[static_cast<std::size_t>(pair)];
             b.get().ComputeDistance(pair, b.PointsPose(a, PoseFromPython(pose_a, "pose_a")), b.PointsPose(o, PoseFromPython(pose_b, "pose_b")), mg, &r);
             ApplyClearanceBound(b.PairBound(pair), mg, &r);
             // The closest points in each object's own frame (a georeferenced cloud's file frame).
             if (r.p_ACa.allFinite()) r.p_ACa = b.X_frame_points[static_cast<std::size_t>(a)] * r.p_ACa;
             if (r.p_BCb.allFinite()) r.p_BCb = b.X_frame_points[static_cast<std::size_t>(o)] * r.p_BCb;
             return r;
           }, py::arg("pair"), py::arg("pose_a"), py::arg("pose_b"), py::arg("margin") = std::nullopt,
           "The shortest distance between the pair's objects at poses X_WA, X_WB (4×4, (xyz, rpy) or six numbers; each places its object's own frame, a georeferenced cloud's file frame, so UTM-sized poses keep their millimetres): a PairResult, with its clearance lower bound from both objects' bounds (ObjectGeometry.bound; as `craneguard query`). margin defaults to the config's.")
      .def("query_many", [](Backend& b, PairId pair, const py::handle& poses_a, const py::handle& poses_b, std::optional<double> margin) {
             CG_THROW_UNLESS(pair >= 0 && pair < b.num_pairs, "pair id ", pair, ": the backend has pairs 0 to ", b.num_pairs - 1);
             const auto A = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(poses_a);
             if (!A || A.ndim() != 3 || A.shape(1) != 4 || A.shape(2) != 4) throw ArgumentError("poses_a: expected a (K, 4, 4) array of poses");
             const py::ssize_t k = A.shape(0);
             const auto B = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(poses_b);
             const bool one_b = B && B.ndim() == 2;
             if (!B || !(one_b || (B.ndim() == 3 && B.shape(0) == k)) || B.shape(B.ndim() - 1) != 4 || B.shape(B.ndim() - 2) != 4)
               throw ArgumentError("poses_b: expected one 4×4 pose or a (K, 4, 4) array matching poses_a");
             py::array_t<double> distance(k), bound(k), p_a({k, py::ssize_t{3}}), p_b({k, py::ssize_t{3}});
             py::array_t<uint8_t> status(k);
             const double mg = margin.value_or(b.config.margin);
             const ClearanceBound pair_bound = b.PairBound(pair);
             const auto [object_a, object_b] = b.pair_objects[static_cast<std::size_t>(pair)];
             for (py::ssize_t i = 0; i < k; ++i) {
               const Eigen::Isometry3d X_WA = b.PointsPose(object_a, PoseFromRowMajor(A.data(i), "poses_a[i]"));
               const Eigen::Isometry3d X_WB = b.PointsPose(object_b, PoseFromRowMajor(one_b ? B.data() : B.data(i), one_b ? "poses_b" : "poses_b[i]"));
               PairResult r;
               b.get().ComputeDistance(pair, X_WA, X_WB, mg, &r);
               ApplyClearanceBound(pair_bound, mg, &r);
               distance.mutable_at(i) = r.distance;
               bound.mutable_at(i) = r.clearance_lower_bound_m;
               status.mutable_at(i) = static_cast<uint8_t>(r.status);
               for (int c = 0; c < 3; ++c) {
                 p_a.mutable_at(i, c) = r.p_WCa[c];
                 p_b.mutable_at(i, c) = r.p_WCb[c];
               }
             }
             py::dict out;
             out["distance"] = distance;
             out["clearance_lower_bound_m"] = bound;
             out["clearance_terms"] = pair_bound.terms;
             out["status"] = status;
             out["p_WCa"] = p_a;
             out["p_WCb"] = p_b;
             return out;
           }, py::arg("pair"), py::arg("poses_a"), py::arg("poses_b"), py::arg("margin") = std::nullopt,
           "K queries of one pair: poses_a (K, 4, 4), poses_b one 4×4 or (K, 4, 4). Returns a dict of arrays: distance (K,), clearance_lower_bound_m (K,) (and clearance_terms, one int), status (K,) uint8 (DistanceStatus values), p_WCa and p_WCb (K, 3).")
      .def("__repr__", [](const Backend& b) {
        return b.backend ? "<craneguard.Backend " + b.backend->name() + ": " + std::to_string(b.num_objects) + " objects, " +
                               std::to_string(b.num_pairs) + " pairs>"
                         : std::string("<craneguard.Backend (given to a CollisionWorld)>");
      });

  m.def("create_backend", [](const py::handle& config) {
          Backend b;
          b.config = BackendConfigFromPython(config);
          b.backend = CreateBackend(b.config);
          return b;
        }, py::arg("config") = py::none(),
        R"doc(Creates and configures the backend a configuration names: None (eobb with defaults), a backend name
such as "brute", a YAML string ("{backend: eobb, delta_x: 0.35}" or a file's `distance:` section), a
dict, or a BackendConfig. Raises LoadError for an unknown name (listing those found) or a bad option.)doc");
}

}  // namespace craneguard::python
