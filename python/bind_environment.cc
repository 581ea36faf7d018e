// Scenes, simulated scans and the environment the backends see.

#include <limits>

#include "bindings.h"
#include "conversions.h"
#include "environment_holder.h"
#include "craneguard/common/error.h"
#include "craneguard/environment/environment.h"
#include "craneguard/environment/scanner_simulation.h"

namespace craneguard::python {

namespace {

EnvironmentCloudSource CloudSourceFromName(const std::string& s) {
  if (s == "filtered_scan") return EnvironmentCloudSource::kFilteredScan;
  if (s == "occupied_voxels") return EnvironmentCloudSource::kOccupiedVoxels;
  throw ArgumentError("cloud_source '" + s + "': expected 'filtered_scan' or 'occupied_voxels'");
}

// The processing a Python caller gets unless it says otherwise: the library's values, but a
// working area that crops nothing, as `craneguard scan --input FILE` without --area or a scene.
EnvironmentProcessing UncroppedProcessing() {
  EnvironmentProcessing p;
  p.working_area = UnboundedArea();
  return p;
}

EnvironmentOptions UncroppedOptions() {
  EnvironmentOptions o;
  o.processing = UncroppedProcessing();
  return o;
}

const char* CloudSourceName(EnvironmentCloudSource s) {
  return s == EnvironmentCloudSource::kOccupiedVoxels ? "occupied_voxels" : "filtered_scan";
}

template <typename Vectors>
py::array_t<double> Rows(const Vectors& v) {
  py::array_t<double> a({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int k = 0; k < 3; ++k) a.mutable_data(static_cast<py::ssize_t>(i))[k] = static_cast<double>(v[i][k]);
  return a;
}

}  // namespace

void BindEnvironment(py::module_& m) {
  py::class_<ScannerConfig>(m, "ScannerConfig", "A tilting 2D laser scanner (SICK LMS511 class). Angles in rad, ranges in m.")
      .def(py::init<>(), "The defaults (the header's values); set fields by attribute.")
      .def_property("X_WS", [](const ScannerConfig& s) { return PoseToNumpy(s.X_WS); },
                    [](ScannerConfig& s, const py::handle& X) { s.X_WS = PoseFromPython(X, "X_WS"); }, "The tilt axis frame in W (4×4).")
      .def_readwrite("angular_resolution", &ScannerConfig::angular_resolution)
      .def_readwrite("field_of_view", &ScannerConfig::field_of_view)
      .def_readwrite("scan_rate_hz", &ScannerConfig::scan_rate_hz)
      .def_readwrite("tilt_rate", &ScannerConfig::tilt_rate)
      .def_readwrite("tilt_start", &ScannerConfig::tilt_start)
      .def_readwrite("tilt_end", &ScannerConfig::tilt_end)
      .def_readwrite("min_range", &ScannerConfig::min_range)
      .def_readwrite("max_range", &ScannerConfig::max_range)
      .def_readwrite("range_noise_sigma", &ScannerConfig::range_noise_sigma)
      .def_readwrite("range_resolution", &ScannerConfig::range_resolution)
      .def_readwrite("seed", &ScannerConfig::seed);

  py::class_<EnvironmentProcessing>(m, "EnvironmentProcessing", "How a scan becomes the environment cloud and map (m).")
      .def(py::init(&UncroppedProcessing),
           "The library's defaults, with a working area that crops nothing (as `craneguard scan --input` without --area; "
           "a scene's own processing defaults to (-10, -10, -1)..(10, 10, 10) m). Set fields by attribute.")
      .def_property("working_area", [](const EnvironmentProcessing& p) {
        return py::make_tuple(Vector3ToNumpy(p.working_area.min), Vector3ToNumpy(p.working_area.max));
      }, [](EnvironmentProcessing& p, const py::sequence& box) {
        if (py::len(box) != 2) throw ArgumentError("working_area: expected (min, max)");
        p.working_area = Aabb{Vector3FromPython(box[0], "working_area min"), Vector3FromPython(box[1], "working_area max")};
      }, "(min, max) corners in W; points outside are cropped, and its faces are a wall for the links (unbounded: neither).")
      .def_readwrite("min_spacing", &EnvironmentProcessing::min_spacing)
      .def_readwrite("octomap_resolution", &EnvironmentProcessing::octomap_resolution)
      .def_readwrite("octomap_max_range", &EnvironmentProcessing::octomap_max_range)
      .def_readwrite("no_return_as_free", &EnvironmentProcessing::no_return_as_free)
      .def_readwrite("self_filter_radius", &EnvironmentProcessing::self_filter_radius)
      .def_property("unknown_space", [](const EnvironmentProcessing& p) {
        return std::string(p.unknown_space == UnknownSpace::kOff ? "off" : p.unknown_space == UnknownSpace::kAll ? "all" : "shadow");
      }, [](EnvironmentProcessing& p, const std::string& mode) {
        if (mode == "off") p.unknown_space = UnknownSpace::kOff;
        else if (mode == "shadow") p.unknown_space = UnknownSpace::kShadow;
        else if (mode == "all") p.unknown_space = UnknownSpace::kAll;
        else throw ArgumentError("unknown_space: expected off, shadow or all, got '" + mode + "'");
      }, "What unknown space counts as: 'shadow' (behind observed surfaces: occupied; the default), 'all' or 'off' (docs/unknown_space.md).");

  py::class_<SceneObject>(m, "SceneObject", "One object of a scene, its surface in W.")
      .def_readonly("name", &SceneObject::name)
      .def_readonly("type", &SceneObject::type, "'box', 'cylinder', 'plane' or 'mesh'.")
      .def_readonly("mesh_W", &SceneObject::mesh_W)
      .def_readonly("source", &SceneObject::source, "The mesh file, for type 'mesh'.");

  py::class_<Scene>(m, "Scene", "The static world around the crane (models/scenes/*.yaml): objects, the scanner, processing.")
      .def_readonly("name", &Scene::name)
      .def_readonly("file", &Scene::file)
      .def_readonly("objects", &Scene::objects)
      .def_readwrite("scanner", &Scene::scanner)
      .def_readwrite("processing", &Scene::processing)
      .def("combined_mesh", &Scene::CombinedMesh, "Every object's surface in one TriangleMesh, in W.");
  m.def("load_scene", &LoadScene, py::arg("path"), "Loads a scene YAML file. Raises LoadError naming the file and key.");

  py::class_<Scan>(m, "Scan", "Every return of one sweep, with the sensor origin of each scan line.")
      .def_readonly("points", &Scan::points, "The returns in W (PointCloud).")
      .def_property_readonly("line", [](const Scan& s) { return py::array_t<int32_t>(static_cast<py::ssize_t>(s.line.size()), s.line.data()); },
                             "Per point: its scan line (int32 array).")
      .def_property_readonly("origins_W", [](const Scan& s) { return Rows(s.origins_W); }, "Per scan line: the optical centre in W, (L, 3).")
      .def_property_readonly("encoder_angle", [](const Scan& s) { return py::array_t<double>(static_cast<py::ssize_t>(s.encoder_angle.size()), s.encoder_angle.data()); },
                             "Per scan line: the tilt encoder reading, rad.")
      .def_readonly("rays", &Scan::rays, "Beams cast, hit or not.")
      .def_property_readonly("no_return_dir_W", [](const Scan& s) { return Rows(s.no_return_dir_W); }, "Unit directions in W of beams with no echo, (M, 3).")
      .def("__repr__", [](const Scan& s) {
        return "<craneguard.Scan " + std::to_string(s.points.size()) + " points in " + std::to_string(s.origins_W.size()) + " lines>";
      });
  m.def("simulate_scan", [](const Scene& scene, std::optional<ScannerConfig> scanner) {
          return SimulateScan(scene.CombinedMesh(), scanner ? *scanner : scene.scanner);
        }, py::arg("scene"), py::arg("scanner") = std::nullopt,
        "One full tilting sweep of the scene's scanner (or `scanner`) against the scene's objects (Embree ray casting, noise, occlusion).");
  m.def("build_octomap", [](const Scan& scan, double resolution, double max_range, double no_return_range) {
          return BuildOctoMap(scan, resolution, max_range, nullptr, no_return_range);
        }, py::arg("scan"), py::arg("resolution"), py::arg("max_range") = -1.0, py::arg("no_return_range") = 0.0,
        "An OcTree from a scan: free space carved along each beam from its line's origin, returns occupied (m; max_range ≤ 0: no limit).");

  py::class_<EnvironmentOptions>(m, "EnvironmentOptions", "Processing, which cloud the backends get, and whether to build the OctoMap.")
      .def(py::init([](std::optional<EnvironmentProcessing> processing, const std::string& cloud_source, bool build_octomap,
                       double unit_m, double range_noise) {
             EnvironmentOptions o = UncroppedOptions();
             if (processing) o.processing = *processing;
             o.cloud_source = CloudSourceFromName(cloud_source);
             o.build_octomap = build_octomap;
             o.read.unit_m = UnitFromPython(unit_m, "unit_m");
             o.range_noise.sigma_m = range_noise;
             return o;
           }), py::arg("processing") = std::nullopt, py::arg("cloud_source") = "filtered_scan", py::arg("build_octomap") = true,
           py::arg("unit_m") = 0.0, py::arg("range_noise") = std::numeric_limits<double>::quiet_NaN(),
           "processing: EnvironmentProcessing() (nothing cropped) unless given. cloud_source: 'filtered_scan' (the paper's) or "
           "'occupied_voxels' (`scan --voxels`). unit_m: meters per file unit of a file scan (0: the format's own; `scan --units`). "
           "range_noise: the 1-sigma range noise of a file scan, m (NaN: not stated; `validate --range-noise`).")
      .def_readwrite("processing", &EnvironmentOptions::processing)
      .def_property("cloud_source", [](const EnvironmentOptions& o) { return std::string(CloudSourceName(o.cloud_source)); },
                    [](EnvironmentOptions& o, const std::string& s) { o.cloud_source = CloudSourceFromName(s); })
      .def_readwrite("build_octomap", &EnvironmentOptions::build_octomap)
      .def_property("unit_m", [](const EnvironmentOptions& o) { return o.read.unit_m; },
                    [](EnvironmentOptions& o, double u) { o.read.unit_m = UnitFromPython(u, "unit_m"); },
                    "Meters per file unit of a file scan (0: the format's own; [1e-6, 1000], as `scan --units`).")
      .def_property("range_noise", [](const EnvironmentOptions& o) { return o.range_noise.sigma_m; },
                    [](EnvironmentOptions& o, double s) { o.range_noise.sigma_m = s; },
                    "1-sigma range noise of a file scan, m (NaN: not stated, left out of the clearance bound).")
      .def_property("X_FW", [](const EnvironmentOptions& o) { return PoseToNumpy(o.X_FW); },
                    [](EnvironmentOptions& o, const py::handle& X) { o.X_FW = PoseFromPython(X, "X_FW"); },
                    "Where the crane's base (the origin of its frame W) stands in a cloud file's frame F: a 4x4, (xyz, rpy) or six "
                    "numbers, as a scenario's environment.base_pose and `scan --base-pose` (a georeferenced site: easting, northing, "
                    "height, heading as yaw). The file's points are placed in W by its inverse, in double. Identity: the file is in W.");

  py::class_<EnvironmentReport>(m, "EnvironmentReport",
                                "Point counts through the environment pipeline and its time: every point that does not reach the "
                                "cloud is counted under the one reason it was removed for (`scan --json`'s `removed`).")
      .def_readonly("points_in_file", &EnvironmentReport::points_in_file, "File scans: what the file declared.")
      .def_readonly("dropped_non_finite", &EnvironmentReport::dropped_non_finite, "File scans: points with a NaN, infinite or beyond-±1e8 coordinate.")
      .def_readonly("raw_points", &EnvironmentReport::raw_points)
      .def_readonly("outside_working_area", &EnvironmentReport::outside_working_area, "Cropped: outside the working area.")
      .def_readonly("in_working_area", &EnvironmentReport::in_working_area)
      .def_readonly("self_filtered", &EnvironmentReport::self_filtered, "Within the self-filter radius of the crane's points.")
      .def_readonly("after_self_filter", &EnvironmentReport::after_self_filter)
      .def_readonly("outliers", &EnvironmentReport::outliers, "Removed by the isolated-return filter (processing.outlier_radius).")
      .def_readonly("thinned", &EnvironmentReport::thinned, "Removed by the minimum-spacing thinning.")
      .def_readonly("voxelized", &EnvironmentReport::voxelized, "True when the cloud is occupied voxel centres.")
      .def_readonly("points", &EnvironmentReport::points)
      .def_readonly("map_resolution", &EnvironmentReport::map_resolution, "The OctoMap's leaf size, m (0 without a map).")
      .def_readonly("shadow_points", &EnvironmentReport::shadow_points, "Unknown cells behind observed surfaces, in the cloud as occupied.")
      .def_readonly("never_observed_cells", &EnvironmentReport::never_observed_cells, "Unknown frontier cells left free, counted.")
      .def_readonly("seconds", &EnvironmentReport::seconds);

  py::class_<Environment>(m, "Environment", "One version of the environment: the cloud the point backends use and the OctoMap (W).")
      .def_property_readonly("cloud", [](const Environment& e) -> const PointCloud& { return e.model.cloud; }, py::return_value_policy::reference_internal)
      .def_property_readonly("octree", [](const Environment& e) { return std::const_pointer_cast<octomap::OcTree>(e.model.octree); },
                             "The OcTree, or None (a cloud without an OctoMap).")
      .def_property_readonly("bounds", [](const Environment& e) {
        return py::make_tuple(Vector3ToNumpy(e.model.bounds.min), Vector3ToNumpy(e.model.bounds.max));
      }, "(min, max) of the cloud.")
      .def_property_readonly("version", [](const Environment& e) { return e.model.version; })
      .def_property_readonly("clearance_bound", [](const Environment& e) { return e.model.bound.Total(); },
                             "Its ClearanceBound: thinning spacing + voxel half-diagonal + range noise at 4σ (the terms it has).")
      .def_property_readonly("bound_terms_m", [](const Environment& e) {
        py::dict d;
        d["spacing_m"] = e.model.bound.spacing_m;
        d["voxel_m"] = e.model.bound.voxel_m;
        d["noise_m"] = e.model.bound.noise.term_m();
        d["noise_sigma_m"] = e.model.bound.noise.sigma_m;
        return d;
      }, "The bound's terms, m (noise_sigma_m NaN: the noise is not stated and left out).")
      .def_readonly("report", &Environment::report)
      .def("geometry", [](const Environment& e) { return e.Geometry(); }, "The ObjectGeometry a backend or CollisionWorld takes ('environment': cloud + OcTree + its clearance bound).")
      .def("__repr__", [](const Environment& e) {
        return "<craneguard.Environment " + std::to_string(e.model.cloud.size()) + " points" + (e.model.octree ? " + OcTree" : "") + ">";
      });

  m.def("build_environment", [](const Scan& scan, std::optional<EnvironmentOptions> options, const py::handle& crane_points_W) {
          Environment e;
          const EnvironmentOptions o = options ? *options : UncroppedOptions();
          if (crane_points_W.is_none()) {
            e.model = BuildEnvironment(scan, o, nullptr, &e.report);
          } else {
            const PointCloud crane = CloudFromPython(crane_points_W, "crane_points_W");
            e.model = BuildEnvironment(scan, o, &crane, &e.report);
          }
          return e;
        }, py::arg("scan"), py::arg("options") = std::nullopt, py::arg("crane_points_W") = py::none(),
        "Crops (only to options.processing.working_area: by default nothing), self-filters (against the crane's points in W, if given), thins and maps a scan: an Environment.");
  m.def("environment_from_scene", [](const Scene& scene, std::optional<EnvironmentOptions> options, const py::handle& crane_points_W) {
          EnvironmentOptions o;
          o.processing = scene.processing;
          if (options) o = *options;
          Environment e;
          const Scan scan = SimulateScan(scene.CombinedMesh(), scene.scanner);
          if (crane_points_W.is_none()) {
            e.model = BuildEnvironment(scan, o, nullptr, &e.report);
          } else {
            const PointCloud crane = CloudFromPython(crane_points_W, "crane_points_W");
            e.model = BuildEnvironment(scan, o, &crane, &e.report);
          }
          return e;
        }, py::arg("scene"), py::arg("options") = std::nullopt, py::arg("crane_points_W") = py::none(),
        "Scans the scene with its scanner and builds the Environment (the scene's processing unless options are given): what `craneguard scan` does.");
  m.def("load_environment", [](const std::string& path, std::optional<EnvironmentOptions> options, const py::handle& crane_points_W) {
          Environment e;
          const EnvironmentOptions o = options ? *options : UncroppedOptions();
          if (crane_points_W.is_none()) {
            e.model = LoadEnvironment(path, o, &e.report);
          } else {
            const PointCloud crane = CloudFromPython(crane_points_W, "crane_points_W");
            e.model = LoadEnvironment(path, o, &e.report, &crane);
          }
          return e;
        }, py::arg("path"), py::arg("options") = std::nullopt, py::arg("crane_points_W") = py::none(),
        R"doc(A real scan from a file, as `craneguard scan --input FILE` loads it: PLY/PCD/XYZ and the other cloud
formats read_cloud reads (every valid point kept unless options.processing.working_area crops, thinned
to processing.min_spacing, self-filtered against crane_points_W if given; the OctoMap marks the points
occupied) or .bt/.ot (the map and its occupied voxel centres). A georeferenced cloud keeps its local
origin (cloud.X_W_local); bounds are in the file's world coordinates. Raises LoadError naming the file,
with the command's message.)doc");
}

}  // namespace craneguard::python
