#include "craneguard/environment/ray_caster.h"

#include <limits>

#include <embree3/rtcore.h>

#include "craneguard/common/error.h"

namespace craneguard {
namespace {

// A committed Embree triangle geometry of the mesh in `scene`.
void AttachMesh(RTCDevice device, RTCScene scene, const TriangleMesh& mesh) {
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.num_vertices()));
  auto* t = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.num_triangles()));
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i)
    for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(mesh.vertices(k, i));
  for (Eigen::Index i = 0; i < mesh.triangles.cols(); ++i)
    for (int k = 0; k < 3; ++k) t[3 * i + k] = static_cast<unsigned>(mesh.triangles(k, i));
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
}

}  // namespace

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  unsigned world_geometry = RTC_INVALID_GEOMETRY_ID;
  std::vector<RTCScene> link_scenes;       // null for links without triangles
  std::vector<RTCGeometry> link_instances;  // null for links without triangles
};

RayCaster::RayCaster(const TriangleMesh& world_W, const std::vector<TriangleMesh>& links_L) : impl_(std::make_unique<Impl>()) {
  bool any = !world_W.empty();
  for (const auto& m : links_L) any = any || !m.empty();
  CG_THROW_UNLESS(any, "the scene has no triangles to scan");
  impl_->device = rtcNewDevice("threads=1");
  if (!impl_->device) throw ArgumentError("Embree: cannot create a device");
  impl_->scene = rtcNewScene(impl_->device);
  if (!world_W.empty()) {
    AttachMesh(impl_->device, impl_->scene, world_W);
    impl_->world_geometry = 0;
  }
  for (const auto& m : links_L) {
    if (m.empty()) {
      impl_->link_scenes.push_back(nullptr);
      impl_->link_instances.push_back(nullptr);
      continue;
    }
    RTCScene s = rtcNewScene(impl_->device);
    AttachMesh(impl_->device, s, m);
    rtcCommitScene(s);
    RTCGeometry inst = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(inst, s);
    rtcSetGeometryTimeStepCount(inst, 1);
    const float identity[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
    rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, identity);
    rtcCommitGeometry(inst);
    rtcAttachGeometry(impl_->scene, inst);
    impl_->link_scenes.push_back(s);
    impl_->link_instances.push_back(inst);
  }
  rtcCommitScene(impl_->scene);
}

RayCaster::~RayCaster() {
  for (RTCGeometry g : impl_->link_instances)
    if (g) rtcReleaseGeometry(g);
  for (RTCScene s : impl_->link_scenes)
    if (s) rtcReleaseScene(s);
  rtcReleaseScene(impl_->scene);
  rtcReleaseDevice(impl_->device);
}

void RayCaster::SetLinkPoses(const std::vector<Eigen::Isometry3d>& X_WL) {
  CG_THROW_UNLESS(X_WL.size() == impl_->link_instances.size(), "one pose per link mesh: got ", X_WL.size(), " for ",
                  impl_->link_instances.size());
  for (std::size_t i = 0; i < X_WL.size(); ++i) {
    if (!impl_->link_instances[i]) continue;
    const Eigen::Matrix<double, 3, 4> m = X_WL[i].matrix().topRows<3>();
    float xfm[12];
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 3; ++r) xfm[3 * c + r] = static_cast<float>(m(r, c));
    rtcSetGeometryTransform(impl_->link_instances[i], 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
    rtcCommitGeometry(impl_->link_instances[i]);
  }
  rtcCommitScene(impl_->scene);
}

RayHit RayCaster::Cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range) const {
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
  rtcIntersect1(impl_->scene, &context, &rh);
  RayHit hit;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
    hit.range = std::numeric_limits<double>::infinity();
    return hit;
  }
  hit.range = rh.ray.tfar;
  hit.on_crane = rh.hit.instID[0] != RTC_INVALID_GEOMETRY_ID;
  return hit;
}

}  // namespace craneguard
