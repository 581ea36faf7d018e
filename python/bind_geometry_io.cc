// Point clouds, meshes, their files, and OctoMaps.

#include <cmath>
#include <memory>

#include "bindings.h"
#include "conversions.h"
#include "craneguard/common/error.h"
#include "craneguard/distance/clearance_bound.h"
#include "craneguard/environment/occupancy_map.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/io/mesh_io.h"
#include "tools/object_loading.h"

namespace craneguard::python {

namespace {

Aabb AabbFromPython(const py::handle& lo, const py::handle& hi, const char* what) {
  Aabb box{Vector3FromPython(lo, what), Vector3FromPython(hi, what)};
  if (box.empty()) throw ArgumentError(std::string(what) + ": every component of the minimum must be ≤ the maximum");
  return box;
}

const char* CellStateName(CellState s) {
  switch (s) {
    case CellState::kFree: return "free";
    case CellState::kOccupied: return "occupied";
    case CellState::kUnknown: break;
  }
  return "unknown";
}

}  // namespace

void BindGeometryIo(py::module_& m) {
  py::class_<PointCloud>(m, "PointCloud", R"doc(
Points in one frame, meters, stored as a 3×N column-major float32 matrix — in memory the same as
an (N, 3) C-ordered float32 array, so `points` (and numpy.asarray(cloud)) is a zero-copy view.)doc",
                         py::buffer_protocol())
      .def(py::init([](const py::handle& points) { return CloudFromPython(points, "points"); }), py::arg("points"),
           "A cloud from an (N, 3) array of x y z rows (m). float32 C-ordered input is copied in one block; other dtypes are converted by numpy.")
      .def_property_readonly("points", [](py::object self) { return CloudView(self.cast<const PointCloud&>(), self); },
                             "(N, 3) float32 read-only view of the points (no copy; it keeps the cloud alive).")
      .def_property_readonly("X_W_local", [](const PointCloud& c) { return PoseToNumpy(c.X_W_local); },
                             "4×4 float64 pose of the frame `points` are in (identity, or the local origin of a georeferenced cloud).")
      .def_property_readonly("has_local_origin", &PointCloud::has_local_origin, "True when X_W_local is not identity.")
      .def("points_W", [](const PointCloud& c) {
             py::array_t<double> a({static_cast<py::ssize_t>(c.size()), py::ssize_t{3}});
             auto r = a.mutable_unchecked<2>();
             for (Eigen::Index i = 0; i < c.points.cols(); ++i) {
               const Eigen::Vector3d p_W = c.PointInW(i);
               for (int k = 0; k < 3; ++k) r(i, k) = p_W[k];
             }
             return a;
           }, "(N, 3) float64 copy of the points in world coordinates (X_W_local applied in double).")
      .def("__len__", &PointCloud::size, "Number of points.")
      .def("__repr__", [](const PointCloud& c) {
        return "<craneguard.PointCloud with " + std::to_string(c.size()) + " points" + (c.has_local_origin() ? ", local origin" : "") + ">";
      })
      .def_buffer([](PointCloud& c) {
        return py::buffer_info(c.points.data(), sizeof(float), py::format_descriptor<float>::format(), 2,
                               {c.points.cols(), Eigen::Index{3}}, {sizeof(float) * 3, sizeof(float)}, /*readonly=*/true);
      });

  py::class_<CloudReadReport>(m, "CloudReadReport", "What a cloud reader found besides the points.")
      .def_readonly("points_in_file", &CloudReadReport::points_in_file, "Every point the header declared (organized: width×height).")
      .def_readonly("dropped_non_finite", &CloudReadReport::dropped_non_finite, "Points with a NaN, infinite or beyond-1e8 (a no-return marker) coordinate, dropped.")
      .def_readonly("format", &CloudReadReport::format, "e.g. 'pcd binary_compressed', 'ply binary_little_endian'.")
      .def("__repr__", [](const CloudReadReport& r) {
        return "<craneguard.CloudReadReport " + r.format + ": " + std::to_string(r.points_in_file) + " in file, " +
               std::to_string(r.dropped_non_finite) + " non-finite dropped>";
      });

  m.def("read_cloud", [](const std::string& path, double unit_m) {
          return ReadPointCloud(path, nullptr, {.unit_m = UnitFromPython(unit_m, "unit_m")});
        },
        py::arg("path"), py::arg("unit_m") = 0.0,
        R"doc(Reads a point cloud, choosing the format by extension: .ply (ascii/binary), .pcd (ascii, binary,
binary_compressed, organized), .xyz/.txt/.csv/.pts, 3DTK .3d (with its .pose), OctoMap scan graph .dat.
Coordinates are read in double; a georeferenced cloud comes back relative to a local origin
(`X_W_local`; `points_W()` gives world coordinates). unit_m: meters per file unit (0: the format's
own, 3DTK centimetres, the rest meters). Non-finite points are dropped.
Raises LoadError naming the file (and line) when it is missing or malformed.)doc");
  m.def("read_cloud_report", [](const std::string& path, double unit_m) {
          CloudReadReport report;
          PointCloud cloud = ReadPointCloud(path, &report, {.unit_m = UnitFromPython(unit_m, "unit_m")});
          return py::make_tuple(std::move(cloud), report);
        }, py::arg("path"), py::arg("unit_m") = 0.0, "As read_cloud, and what the reader found: returns (PointCloud, CloudReadReport).");
  m.def("write_ply", [](const std::string& path, const py::handle& cloud, bool ascii) { WritePly(path, CloudFromPython(cloud, "cloud"), ascii); },
        py::arg("path"), py::arg("cloud"), py::arg("ascii") = false,
        "Writes a PointCloud or an (N, 3) array as a PLY vertex list (binary little endian unless ascii). Raises LoadError naming the file.");
  m.def("write_pcd", [](const std::string& path, const py::handle& cloud, bool ascii) { WritePcd(path, CloudFromPython(cloud, "cloud"), ascii); },
        py::arg("path"), py::arg("cloud"), py::arg("ascii") = false,
        "Writes a PointCloud or an (N, 3) array as a PCD v0.7 file, fields x y z (DATA binary unless ascii). Raises LoadError naming the file.");

  py::class_<TriangleMesh>(m, "TriangleMesh", "An indexed triangle mesh in one frame (meters).")
      .def(py::init([](const py::handle& v, const py::handle& t) { return MeshFromArrays(v, t); }), py::arg("vertices"), py::arg("triangles"),
           "A mesh from (V, 3) vertices (m) and (T, 3) vertex indices.")
      .def_property_readonly("vertices", [](py::object self) { return MeshVerticesView(self.cast<const TriangleMesh&>(), self); },
                             "(V, 3) float64 read-only view of the vertices (no copy).")
      .def_property_readonly("triangles", [](py::object self) { return MeshTrianglesView(self.cast<const TriangleMesh&>(), self); },
                             "(T, 3) int32 read-only view of the triangles' vertex indices (no copy).")
      .def("area", &TriangleMesh::Area, "Total surface area, m².")
      .def("bounds", [](const TriangleMesh& mesh) { return py::make_tuple(Vector3ToNumpy(mesh.BoundsMin()), Vector3ToNumpy(mesh.BoundsMax())); },
           "(min, max) corners of the vertices' bounding box (NaN for an empty mesh).")
      .def("__repr__", [](const TriangleMesh& mesh) {
        return "<craneguard.TriangleMesh with " + std::to_string(mesh.num_vertices()) + " vertices, " + std::to_string(mesh.num_triangles()) +
               " triangles>";
      });
  m.def("load_mesh", &LoadMesh, py::arg("path"),
        "Loads every triangle of a mesh file (STL, OBJ, DAE, PLY, … through assimp) in the file's frame, meters. Raises LoadError naming the file.");
  m.def("write_stl", &WriteStl, py::arg("path"), py::arg("mesh"), "Writes a binary STL. Raises LoadError naming the file.");
  m.def("box_mesh", [](const py::handle& size) { return MakeBoxMesh(Vector3FromPython(size, "size")); }, py::arg("size"),
        "A closed box mesh of the given (x, y, z) size (m), centred on the origin.");

  // octomap::OcTree is held by shared pointer, as environments and backends share one map.
  py::class_<octomap::OcTree, std::shared_ptr<octomap::OcTree>>(m, "OcTree", "An OctoMap occupancy map (octomap::OcTree).")
      .def_property_readonly("resolution", &octomap::OcTree::getResolution, "Leaf size, m.")
      .def("num_leaf_nodes", &octomap::OcTree::getNumLeafNodes, "Leaf nodes in the tree (pruned).")
      .def("save", [](const octomap::OcTree& t, const std::string& path) { SaveOctoMap(t, path); }, py::arg("path"),
           "Writes .bt (occupied/free only) or .ot (full), by extension. Raises LoadError naming the file.")
      .def("cell_at", [](const octomap::OcTree& t, const py::handle& p) { return CellStateName(CellAt(t, Vector3FromPython(p, "p_W"))); },
           py::arg("p_W"), "'occupied', 'free' or 'unknown': the map's cell at a point.")
      .def("occupied_voxel_centres", [](const octomap::OcTree& t, const py::handle& lo, const py::handle& hi, bool conservative) {
             return OccupiedVoxelCentres(t, AabbFromPython(lo, hi, "area"), conservative);
           }, py::arg("area_min"), py::arg("area_max"), py::arg("conservative_unknown") = false,
           "Centres of the occupied leaf voxels inside the box [area_min, area_max] as a PointCloud; with conservative_unknown, also the unknown voxels that border free space.")
      .def("__repr__", [](const octomap::OcTree& t) {
        return "<craneguard.OcTree resolution " + std::to_string(t.getResolution()) + " m, " + std::to_string(t.getNumLeafNodes()) + " leaves>";
      });
  m.def("load_octomap", &LoadOctoMap, py::arg("path"), "Reads a .bt or .ot OctoMap. Raises LoadError naming the file.");
  m.def("save_octomap", [](const octomap::OcTree& t, const std::string& path) { SaveOctoMap(t, path); }, py::arg("tree"), py::arg("path"),
        "Writes .bt or .ot, by extension (the same as OcTree.save).");
  m.def("octomap_from_points", [](const py::handle& cloud, double resolution) {
          const PointCloud points = CloudFromPython(cloud, "cloud");
          // The tree holds the points' own coordinates: a georeferenced cloud's are relative to its
          // local origin, and the map would be in that frame, not W's.
          CG_THROW_UNLESS(points.X_W_local.translation().isZero() && points.X_W_local.linear().isIdentity(),
                          "cloud: its points are relative to a local origin at (", points.X_W_local.translation().transpose(),
                          ") in W (a georeferenced cloud): an OcTree from them would not be in W; build the environment instead");
          return OctoMapFromPoints(points, resolution);
        }, py::arg("cloud"), py::arg("resolution"), "Marks every point occupied (no free-space carving) in a new map of the given leaf size (m).");

  py::class_<ClearanceBound>(m, "ClearanceBound", R"doc(
One object's own bound: every point of the true surface the object stands for lies within radius_m
of its geometry (a link's proven covering radius; a scan's spacing, voxel and noise terms).)doc")
      .def(py::init([](double radius_m, uint32_t terms) {
             if (!(radius_m >= 0) || !std::isfinite(radius_m)) throw ArgumentError("radius_m: must be a finite number ≥ 0 m");
             return ClearanceBound{radius_m, terms};
           }), py::arg("radius_m") = 0.0, py::arg("terms") = 0u,
           "radius_m (m, finite, ≥ 0) and the TERM_* bits it is made of.")
      .def_readonly("radius_m", &ClearanceBound::radius_m, "m.")
      .def_readonly("terms", &ClearanceBound::terms, "ClearanceTerm bits.")
      .def_property_readonly("terms_names", [](const ClearanceBound& b) { return ClearanceTermsToString(b.terms); },
                             "'covering_a,env_spacing', or 'none'.")
      .def("__repr__", [](const ClearanceBound& b) {
        return "<craneguard.ClearanceBound " + std::to_string(b.radius_m) + " m: " + ClearanceTermsToString(b.terms) + ">";
      });
  m.attr("TERM_COVERING_A") = static_cast<uint32_t>(kTermCoveringA);
  m.attr("TERM_COVERING_B") = static_cast<uint32_t>(kTermCoveringB);
  m.attr("TERM_ENV_SPACING") = static_cast<uint32_t>(kTermEnvSpacing);
  m.attr("TERM_ENV_VOXEL") = static_cast<uint32_t>(kTermEnvVoxel);
  m.attr("TERM_ENV_NOISE") = static_cast<uint32_t>(kTermEnvNoise);
  m.attr("TERM_MAPPED_BOUNDARY") = static_cast<uint32_t>(kTermMappedBoundary);

  py::class_<ObjectGeometry>(m, "ObjectGeometry", R"doc(
What a backend builds an object from, in the object's own frame: points (every backend), and
optionally a mesh (mesh backends) or an OctoMap (scanned environments).)doc")
      .def(py::init([](const py::handle& points, std::optional<TriangleMesh> mesh, std::shared_ptr<octomap::OcTree> octree, std::string name,
                       std::optional<ClearanceBound> bound) {
             ObjectGeometry g;
             g.name = std::move(name);
             g.points = CloudFromPython(points, "points");
             if (mesh) g.mesh = std::make_shared<const TriangleMesh>(std::move(*mesh));
             g.octree = std::move(octree);
             if (bound) g.bound = *bound;
             return g;
           }), py::arg("points"), py::arg("mesh") = std::nullopt, py::arg("octree") = nullptr, py::arg("name") = "",
           py::arg("bound") = std::nullopt,
           "points: PointCloud or (N, 3) array; mesh: TriangleMesh; octree: OcTree; bound: ClearanceBound (how far the true surface may be from the points).")
      .def_readonly("name", &ObjectGeometry::name, "The object's name (in errors).")
      .def_readonly("bound", &ObjectGeometry::bound,
                    "Its ClearanceBound (a mesh's proven covering radius, a map's voxel half-diagonal, an environment's terms).")
      .def_property_readonly("points", [](const ObjectGeometry& g) { return g.points; }, "Its points (a copy of the PointCloud).")
      .def_property_readonly("mesh", [](const ObjectGeometry& g) { return g.mesh ? py::cast(*g.mesh) : py::none(); }, "Its mesh (a copy) or None.")
      .def_property_readonly("octree", [](const ObjectGeometry& g) { return std::const_pointer_cast<octomap::OcTree>(g.octree); },
                             "Its OcTree or None.")
      .def("__repr__", [](const ObjectGeometry& g) {
        return "<craneguard.ObjectGeometry '" + g.name + "': " + std::to_string(g.points.size()) + " points" + (g.mesh ? ", mesh" : "") +
               (g.octree ? ", octree" : "") + ">";
      });
  m.def("load_object_file", &tools::LoadObjectFile, py::arg("path"), py::arg("mesh_samples") = 1000, py::arg("seed") = 1,
        R"doc(An object from a file, as `craneguard query` loads it: a cloud (.ply .pcd .xyz .txt .csv) gives its
points; a mesh (.stl .obj .dae …) the mesh and mesh_samples seeded surface points; an OctoMap (.bt .ot)
the map and its occupied voxel centres. Raises LoadError naming the file.)doc");
}

}  // namespace craneguard::python
