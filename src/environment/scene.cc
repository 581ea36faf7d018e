#include "craneguard/environment/scene.h"

#include "craneguard/environment/unknown_space.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/io/mesh_io.h"

namespace craneguard {
namespace {

using internal::YamlReader;

// How far from W's origin a scene's objects and its fixed scanner may reach (10 km, as a moving
// body's path): the ray caster and the distance backends work in float, and a box of 1e300 m cast
// no ray at all (its corners became infinite) or, as the scanner's pose, aborted the ray caster.
constexpr double kMaxSceneReach_m = 1e4;
// The optical centre's offset from the tilt axis: a scanner's head, not a boom.
constexpr double kMaxOpticalOffset_m = 10.0;

double Positive(const YamlReader& r, const std::string& key, double fallback) {
  const double v = r.Double(key, fallback);
  if (!(v > 0)) throw LoadError(r.Where(key), "must be > 0, got " + std::to_string(v));
  return v;
}

double Degrees(const YamlReader& r, const std::string& key, double fallback_rad, double lo_deg, double hi_deg) {
  return r.Double(key, fallback_rad * 180 / M_PI, lo_deg, hi_deg, "deg") * M_PI / 180;
}

// Inside a closed mesh: a ray along +x crosses its surface an odd number of times.
bool Inside(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  int crossings = 0;
  const Eigen::Vector3d dir = Eigen::Vector3d(1.0, 1e-7, 2e-7).normalized();  // off-axis: no edge hits
  for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.triangles(0, t)), b = mesh.vertices.col(mesh.triangles(1, t)),
                          c = mesh.vertices.col(mesh.triangles(2, t));
    const Eigen::Vector3d e1 = b - a, e2 = c - a, h = dir.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-14) continue;
    const Eigen::Vector3d s = p - a;
    const double u = s.dot(h) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = dir.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    if (e2.dot(q) / det > 0) ++crossings;
  }
  return crossings % 2 == 1;
}

SceneObject ReadObject(const YamlReader& r, int index) {
  SceneObject o;
  o.name = r.String("name", "object" + std::to_string(index));
  o.type = r.String("type");
  const Eigen::Isometry3d X_WO = r.Pose("pose");
  if (o.type == "box") {
    r.CheckKeys({"name", "type", "pose", "size"});
    const Eigen::Vector3d size = r.Vector3("size");
    if ((size.array() <= 0).any()) throw LoadError(r.Where("size"), "every side must be > 0 m");
    o.mesh_W.Append(MakeBoxMesh(size), X_WO);
  } else if (o.type == "cylinder") {
    r.CheckKeys({"name", "type", "pose", "radius", "length"});
    o.mesh_W.Append(MakeCylinderMesh(Positive(r, "radius", 0), Positive(r, "length", 0), 48), X_WO);
  } else if (o.type == "plane") {
    // A square patch of the plane z = 0 of its pose, `size` on a side; one-sided geometry is
    // enough for rays and distances from above.
    r.CheckKeys({"name", "type", "pose", "size"});
    const double s = Positive(r, "size", 0) / 2;
    TriangleMesh quad;
    quad.vertices.resize(3, 4);
    quad.vertices << -s, s, s, -s, -s, -s, s, s, 0, 0, 0, 0;
    quad.triangles.resize(3, 2);
    quad.triangles << 0, 0, 1, 2, 2, 3;
    o.mesh_W.Append(quad, X_WO);
  } else if (o.type == "mesh") {
    r.CheckKeys({"name", "type", "pose", "file", "scale"});
    o.source = r.ResolvePath(r.String("file"));
    TriangleMesh m;
    try {
      m = LoadMesh(o.source);
    } catch (const LoadError& e) {
      throw LoadError(r.Where("file"), e.what());
    }
    const Eigen::Vector3d scale = r.Vector3("scale", Eigen::Vector3d::Ones());
    if ((scale.array() <= 0).any()) throw LoadError(r.Where("scale"), "must be > 0");
    m.vertices = scale.asDiagonal() * m.vertices;
    o.mesh_W.Append(m, X_WO);
  } else {
    throw LoadError(r.Where("type"), "unknown primitive '" + o.type + "' (expected box, cylinder, plane or mesh)");
  }
  // Sizes, poses and scales are each finite, but together they may still place a corner where a
  // float is infinite: the posed surface itself must lie within the scene's reach.
  const Eigen::Matrix3Xd& v = o.mesh_W.vertices;
  if (v.cols() > 0 && !(v.allFinite() && v.cwiseAbs().maxCoeff() <= kMaxSceneReach_m)) {
    std::ostringstream what;
    what << "object '" << o.name << "' reaches ";
    if (v.allFinite())
      what << std::scientific << std::setprecision(3) << v.cwiseAbs().maxCoeff() << " m";
    else
      what << "infinity";
    what << " from W's origin; a scene's objects lie within " << std::fixed << std::setprecision(0) << kMaxSceneReach_m
         << " m of it (check its size, pose and scale)";
    throw LoadError(r.Where(), what.str());
  }
  return o;
}

ScannerConfig ReadScanner(const YamlReader& r) {
  r.CheckKeys({"pose", "optical_offset", "angular_resolution_deg", "field_of_view_deg", "scan_rate_hz",
               "tilt_rate_deg_s", "tilt_start_deg", "tilt_end_deg", "min_range", "max_range", "range_noise_sigma",
               "range_resolution", "dropout", "outliers", "seed"});
  ScannerConfig s;
  s.X_WS = r.Pose("pose");
  s.p_SO_tilted = r.Vector3("optical_offset", s.p_SO_tilted);
  s.angular_resolution = Degrees(r, "angular_resolution_deg", s.angular_resolution, 0.01, 10);
  s.field_of_view = Degrees(r, "field_of_view_deg", s.field_of_view, 0, 360);
  s.scan_rate_hz = r.Double("scan_rate_hz", s.scan_rate_hz, 0.1, 1000, "Hz");
  s.tilt_rate = Degrees(r, "tilt_rate_deg_s", s.tilt_rate, 0.01, 360);
  s.tilt_start = Degrees(r, "tilt_start_deg", s.tilt_start, -180, 180);
  s.tilt_end = Degrees(r, "tilt_end_deg", s.tilt_end, -180, 180);
  s.min_range = r.Double("min_range", s.min_range, 0, 1000, "m");
  s.max_range = r.Double("max_range", s.max_range, 0, 1000, "m");
  s.range_noise_sigma = r.Double("range_noise_sigma", s.range_noise_sigma, 0, 1, "m");
  s.range_resolution = r.Double("range_resolution", s.range_resolution, 0, 1, "m");
  s.dropout_probability = r.Double("dropout", 0.0, 0.0, 0.5);
  s.outlier_probability = r.Double("outliers", 0.0, 0.0, 0.1);
  s.seed = static_cast<uint64_t>(r.Int("seed", 1));
  // The optical centre is where every ray starts: far away or infinite, the ray caster aborted.
  if (!(s.X_WS.translation().allFinite() && s.X_WS.translation().cwiseAbs().maxCoeff() <= kMaxSceneReach_m))
    throw LoadError(r.Where("pose"), "the scanner must stand within " + std::to_string(static_cast<int>(kMaxSceneReach_m)) +
                                         " m of W's origin, as the scene's objects");
  if (!(s.p_SO_tilted.allFinite() && s.p_SO_tilted.norm() <= kMaxOpticalOffset_m))
    throw LoadError(r.Where("optical_offset"), "the optical centre must lie within " + std::to_string(static_cast<int>(kMaxOpticalOffset_m)) +
                                                   " m of the tilt axis");
  if (!(s.angular_resolution > 0)) throw LoadError(r.Where("angular_resolution_deg"), "must be > 0");
  if (!(s.field_of_view > 0 && s.field_of_view <= 2 * M_PI)) throw LoadError(r.Where("field_of_view_deg"), "must be in (0, 360]");
  if (!(s.tilt_rate > 0)) throw LoadError(r.Where("tilt_rate_deg_s"), "must be > 0");
  if (!(s.tilt_end > s.tilt_start)) throw LoadError(r.Where("tilt_end_deg"), "must be above tilt_start_deg");
  if (!(s.min_range >= 0 && s.min_range < s.max_range)) throw LoadError(r.Where("min_range"), "must be in [0, max_range)");
  if (!(s.range_noise_sigma >= 0)) throw LoadError(r.Where("range_noise_sigma"), "must be ≥ 0");
  if (!(s.range_resolution >= 0)) throw LoadError(r.Where("range_resolution"), "must be ≥ 0");
  // Every line is fov/resolution rays, every second scan_rate lines, for the tilt's duration.
  const double rays = s.field_of_view / s.angular_resolution * s.scan_rate_hz * (s.tilt_end - s.tilt_start) / s.tilt_rate;
  if (!(rays <= kMaxScanRays))
    throw LoadError(r.Where(), "the scan would cast " + std::to_string(rays) + " rays, more than " + std::to_string(kMaxScanRays) +
                                   " (coarser angular_resolution_deg, lower scan_rate_hz or a faster tilt)");
  return s;
}

EnvironmentProcessing ReadProcessing(const YamlReader& r) {
  r.CheckKeys({"working_area", "min_spacing", "octomap_resolution", "octomap_max_range", "no_return_as_free", "self_filter_radius", "outlier_radius", "outlier_min_neighbours", "conservative_unknown", "unknown_space"});
  EnvironmentProcessing p;
  if (r.Has("working_area")) {
    const YamlReader w = r.Child("working_area");
    w.CheckKeys({"min", "max"});
    p.working_area = {w.Vector3("min"), w.Vector3("max")};
    if (p.working_area.empty()) throw LoadError(w.Where(), "min must be below max on every axis");
  }
  p.min_spacing = r.Double("min_spacing", p.min_spacing, 0, 10, "m");
  if (!(p.min_spacing >= 0)) throw LoadError(r.Where("min_spacing"), "must be ≥ 0 m (0 keeps every point)");
  p.octomap_resolution = r.Double("octomap_resolution", p.octomap_resolution, 0.005, 10, "m");
  p.octomap_max_range = Positive(r, "octomap_max_range", p.octomap_max_range);
  if (p.octomap_max_range > 1000) throw LoadError(r.Where("octomap_max_range"), "must be in (0, 1000] m");
  p.no_return_as_free = r.Bool("no_return_as_free", p.no_return_as_free);
  p.self_filter_radius = r.Double("self_filter_radius", p.self_filter_radius, 0, 10, "m");
  if (!(p.self_filter_radius >= 0)) throw LoadError(r.Where("self_filter_radius"), "must be ≥ 0 m");
  p.outlier_radius = r.Double("outlier_radius", p.outlier_radius, 0, 1, "m");
  if (!(p.outlier_radius >= 0)) throw LoadError(r.Where("outlier_radius"), "must be ≥ 0 m (0: off)");
  p.outlier_min_neighbours = r.Int("outlier_min_neighbours", p.outlier_min_neighbours, 1, 100);
  if (r.Bool("conservative_unknown", false)) p.unknown_space = UnknownSpace::kAll;
  if (r.Has("unknown_space")) p.unknown_space = ParseUnknownSpace(r.String("unknown_space"), r.Where("unknown_space"));
  return p;
}

MovingBody ReadMoving(const YamlReader& r, int index) {
  r.CheckKeys({"name", "kind", "size", "yaw_deg", "path", "appear", "disappear"});
  MovingBody b;
  b.name = r.String("name", "moving" + std::to_string(index));
  const std::string kind = r.String("kind");
  if (kind == "person") {
    b.kind = MovingKind::kPerson;
  } else if (kind == "vehicle") {
    b.kind = MovingKind::kVehicle;
    b.size = Eigen::Vector3d(4.5, 2.0, 2.5);
  } else if (kind == "stack") {
    b.kind = MovingKind::kStack;
    if (!r.Has("size")) throw LoadError(r.Where("size"), "a stack needs its size [x, y, z] in m");
  } else {
    throw LoadError(r.Where("kind"), "unknown kind '" + kind + "' (expected person, vehicle or stack)");
  }
  b.size = r.Vector3("size", b.size);
  if (!(b.size.array() >= 0.05).all() || !(b.size.array() <= 30).all())
    throw LoadError(r.Where("size"), "every side must be in [0.05, 30] m");
  b.yaw = Degrees(r, "yaw_deg", 0.0, -360, 360);
  const YamlReader path = r.Child("path");
  if (!path.IsSequence() || path.size() == 0 || path.size() > 10000)
    throw LoadError(path.Where(), "expected a list of 1 to 10000 waypoints {t: s, p: [x, y, z]}");
  for (std::size_t i = 0; i < path.size(); ++i) {
    const YamlReader w = path[i];
    w.CheckKeys({"t", "p"});
    Waypoint p;
    p.t = w.Double("t", 0.0, 0, 1e6, "s");
    p.p_W = w.Vector3("p");
    if (!p.p_W.allFinite() || !(p.p_W.cwiseAbs().maxCoeff() <= 1e4))
      throw LoadError(w.Where("p"), "must be finite and within 10 km of W's origin");
    if (!b.path.empty() && !(p.t > b.path.back().t))
      throw LoadError(w.Where("t"), "waypoint times must increase strictly (the previous is " + std::to_string(b.path.back().t) + " s)");
    b.path.push_back(p);
  }
  if (b.PeakSpeed() > MaxSpeed(b.kind) + 1e-9)
    throw LoadError(path.Where(), "the path moves at up to " + std::to_string(b.PeakSpeed()) + " m/s; a " + ToString(b.kind) +
                                      " moves at most " + std::to_string(MaxSpeed(b.kind)) + " m/s (the speed the crane's separation from it is sized for)");
  if (r.Has("appear")) b.appear_s = r.Double("appear", 0.0, 0, 1e6, "s");
  if (r.Has("disappear")) b.disappear_s = r.Double("disappear", 0.0, 0, 1e6, "s");
  if (!(b.disappear_s > b.appear_s)) throw LoadError(r.Where("disappear"), "must be after appear");
  b.mesh_B = MovingBodyMesh(b.size);
  return b;
}

}  // namespace

TriangleMesh Scene::CombinedMesh() const {
  TriangleMesh all;
  for (const auto& o : objects) all.Append(o.mesh_W, Eigen::Isometry3d::Identity());
  return all;
}

Scene LoadScene(const std::string& path) {
  const YamlReader root_file = YamlReader::LoadFile(path);
  const YamlReader root = root_file.Has("scene") ? root_file.Child("scene") : root_file;
  root.CheckKeys({"name", "objects", "scanner", "processing", "declared_free", "moving", "people_zones"});
  Scene scene;
  scene.file = path;
  scene.name = root.String("name", "scene");
  const YamlReader objects = root.Child("objects");
  if (!objects.IsSequence() || objects.size() == 0) throw LoadError(objects.Where(), "expected a non-empty list of objects");
  for (std::size_t i = 0; i < objects.size(); ++i) scene.objects.push_back(ReadObject(objects[i], static_cast<int>(i)));
  if (root.Has("scanner")) scene.scanner = ReadScanner(root.Child("scanner"));
  if (root.Has("processing")) scene.processing = ReadProcessing(root.Child("processing"));
  auto read_boxes = [&root](const char* key, const char* what, std::vector<Aabb>* out) {
    if (!root.Has(key)) return;
    const auto list = root.Child(key);
    if (!list.IsSequence()) throw LoadError(list.Where(), "expected a list of boxes {min: [x, y, z], max: [x, y, z]}");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const auto b = list[i];
      b.CheckKeys({"min", "max"});
      const Aabb box{b.Vector3("min"), b.Vector3("max")};
      if (box.empty() || !box.min.allFinite() || !box.max.allFinite())
        throw LoadError(b.Where(), std::string(what) + " needs finite corners with min below max on every axis");
      out->push_back(box);
    }
  };
  read_boxes("declared_free", "a declared-free box", &scene.declared_free);
  read_boxes("people_zones", "a people zone", &scene.people_zones);
  if (root.Has("moving")) {
    const auto list = root.Child("moving");
    if (!list.IsSequence() || list.size() > 64) throw LoadError(list.Where(), "expected a list of at most 64 moving bodies");
    for (std::size_t i = 0; i < list.size(); ++i) {
      scene.moving.push_back(ReadMoving(list[i], static_cast<int>(i)));
      for (std::size_t j = 0; j + 1 < scene.moving.size(); ++j)
        if (scene.moving[j].name == scene.moving.back().name)
          throw LoadError(list[i].Where("name"), "a second moving body named '" + scene.moving.back().name + "'");
    }
  }
  const Eigen::Vector3d p_WO = scene.scanner.X_WS.translation();
  for (const auto& o : scene.objects) {
    if (o.type != "plane" && Inside(o.mesh_W, p_WO))
      throw LoadError(root.Where("scanner.pose"), "the scanner at (" + std::to_string(p_WO.x()) + ", " + std::to_string(p_WO.y()) +
                                                      ", " + std::to_string(p_WO.z()) + ") is inside object '" + o.name + "'");
  }
  return scene;
}

}  // namespace craneguard
