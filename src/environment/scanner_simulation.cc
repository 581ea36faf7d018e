#include "craneguard/environment/scanner_simulation.h"
#include "craneguard/environment/scan_progress.h"

#include <cmath>
#include <limits>
#include <random>

#include <embree3/rtcore.h>

#include "craneguard/common/error.h"

namespace craneguard {
namespace {

// Owns an Embree device and a committed scene of one triangle mesh.
class RayCaster {
 public:
  explicit RayCaster(const TriangleMesh& mesh) {
    device_ = rtcNewDevice("threads=1");
    if (!device_) throw ArgumentError("Embree: cannot create a device");
    scene_ = rtcNewScene(device_);
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), mesh.num_vertices()));
    auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                             3 * sizeof(unsigned), mesh.num_triangles()));
    for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(mesh.vertices(k, i));
    for (Eigen::Index i = 0; i < mesh.triangles.cols(); ++i)
      for (int k = 0; k < 3; ++k) t[3 * i + k] = static_cast<unsigned>(mesh.triangles(k, i));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene_, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene_);
  }
  ~RayCaster() {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  /// Distance along the unit direction to the first hit, or +inf.
  double Cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = static_cast<float>(origin.x());
    rh.ray.org_y = static_cast<float>(origin.y());
    rh.ray.org_z = static_cast<float>(origin.z());
    rh.ray.dir_x = static_cast<float>(dir.x());
    rh.ray.dir_y = static_cast<float>(dir.y());
    rh.ray.dir_z = static_cast<float>(dir.z());
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = static_cast<float>(max_range);
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.flags = 0;
    rh.ray.time = 0.0f;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &context, &rh);
    return rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? std::numeric_limits<double>::infinity() : rh.ray.tfar;
  }

 private:
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

}  // namespace

void Scan::Append(const Scan& other) {
  // The joined returns are as noisy as the noisier part (unknown if either part's is).
  if (points.empty() && origins_W.empty()) {
    range_noise = other.range_noise;
  } else if (!other.points.empty()) {
    range_noise.sigma_m = std::max(range_noise.sigma_m, other.range_noise.sigma_m);
    if (std::isnan(other.range_noise.sigma_m)) range_noise.sigma_m = other.range_noise.sigma_m;
    range_noise.resolution_m = std::max(range_noise.resolution_m, other.range_noise.resolution_m);
  }
  const int32_t line0 = static_cast<int32_t>(origins_W.size());
  const Eigen::Index n0 = points.points.cols();
  points.points.conservativeResize(3, n0 + other.points.points.cols());
  points.points.rightCols(other.points.points.cols()) = other.points.points;
  for (int32_t l : other.line) line.push_back(l + line0);
  origins_W.insert(origins_W.end(), other.origins_W.begin(), other.origins_W.end());
  encoder_angle.insert(encoder_angle.end(), other.encoder_angle.begin(), other.encoder_angle.end());
  no_return_dir_W.insert(no_return_dir_W.end(), other.no_return_dir_W.begin(), other.no_return_dir_W.end());
  for (int32_t l : other.no_return_line) no_return_line.push_back(l + line0);
  rays += other.rays;
}

Scan SimulateScan(const TriangleMesh& world_W, const ScannerConfig& s) { return SimulateScanWithProgress(world_W, s, {}); }

Scan SimulateScanWithProgress(const TriangleMesh& world_W, const ScannerConfig& s, const ScanLineCallback& on_line) {
  CG_THROW_UNLESS(!world_W.empty(), "the scene has no triangles to scan");
  const RayCaster caster(world_W);
  std::mt19937_64 rng(s.seed);
  std::normal_distribution<double> noise(0.0, s.range_noise_sigma > 0 ? s.range_noise_sigma : 1.0);
  // Dropouts and outliers draw from their own stream, so a scan without them is the same scan as
  // before they existed, and turning one on does not reshuffle the range noise.
  std::mt19937_64 defect_rng(s.seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const bool defects = s.dropout_probability > 0 || s.outlier_probability > 0;
  const int beams = static_cast<int>(std::floor(s.field_of_view / s.angular_resolution + 1e-9)) + 1;
  const double first_beam = -0.5 * (beams - 1) * s.angular_resolution;
  const int lines = static_cast<int>(std::floor((s.tilt_end - s.tilt_start) / s.tilt_step() + 1e-9)) + 1;

  Scan scan;
  scan.range_noise.sigma_m = s.range_noise_sigma;
  scan.range_noise.resolution_m = s.range_resolution;
  std::vector<float> xyz;
  xyz.reserve(static_cast<std::size_t>(beams) * static_cast<std::size_t>(lines));
  for (int l = 0; l < lines; ++l) {
    const double phi = s.tilt_start + l * s.tilt_step();
    const Eigen::Matrix3d R_WT = s.X_WS.linear() * Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::Vector3d p_WO = s.X_WS.translation() + R_WT * s.p_SO_tilted;
    const int32_t line_index = static_cast<int32_t>(scan.origins_W.size());
    scan.origins_W.push_back(p_WO);
    scan.encoder_angle.push_back(phi);
    for (int b = 0; b < beams; ++b) {
      const double theta = first_beam + b * s.angular_resolution;
      const Eigen::Vector3d dir_W = R_WT * Eigen::Vector3d(std::cos(theta), std::sin(theta), 0.0);
      ++scan.rays;
      const double hit = caster.Cast(p_WO, dir_W, s.max_range + 5 * s.range_noise_sigma);
      bool dropped = false;
      double spurious = -1.0;
      if (defects && std::isfinite(hit)) {
        const double roll = unit(defect_rng);
        if (roll < s.dropout_probability) dropped = true;
        else if (roll < s.dropout_probability + s.outlier_probability) spurious = s.min_range + unit(defect_rng) * std::max(0.0, hit - s.min_range);
      }
      if (!std::isfinite(hit) || dropped) {
        scan.no_return_dir_W.push_back(dir_W.cast<float>());
        scan.no_return_line.push_back(line_index);
        continue;
      }
      double range = hit + (s.range_noise_sigma > 0 ? noise(rng) : 0.0);
      if (spurious >= 0) range = spurious;
      if (s.range_resolution > 0) range = std::round(range / s.range_resolution) * s.range_resolution;
      if (range < s.min_range || range > s.max_range) continue;
      const Eigen::Vector3d p = p_WO + range * dir_W;
      xyz.insert(xyz.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
      scan.line.push_back(line_index);
    }
    if (on_line) on_line(l + 1, lines);
  }
  scan.points.points = Eigen::Map<const Eigen::Matrix3Xf>(xyz.data(), 3, static_cast<Eigen::Index>(xyz.size() / 3));
  return scan;
}

}  // namespace craneguard
