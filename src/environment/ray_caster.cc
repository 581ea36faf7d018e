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
  std::vector<RTCScene> mover_scenes;       // null for bodies without triangles
  std::vector<RTCGeometry> mover_instances;
  std::vector<bool> mover_enabled;
  unsigned first_mover_id = RTC_INVALID_GEOMETRY_ID;  // instance IDs from here on are moving bodies
};

namespace {

// An instance of `mesh` (its own committed scene) attached to `scene` at the identity; nulls for
// an empty mesh.
void AttachInstance(RTCDevice device, RTCScene scene, const TriangleMesh& mesh, std::vector<RTCScene>* scenes,
                    std::vector<RTCGeometry>* instances, unsigned* first_id) {
  if (mesh.empty()) {
    scenes->push_back(nullptr);
    instances->push_back(nullptr);
    return;
  }
  RTCScene s = rtcNewScene(device);
  AttachMesh(device, s, mesh);
  rtcCommitScene(s);
  RTCGeometry inst = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
  rtcSetGeometryInstancedScene(inst, s);
  rtcSetGeometryTimeStepCount(inst, 1);
  const float identity[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, identity);
  rtcCommitGeometry(inst);
  const unsigned id = rtcAttachGeometry(scene, inst);
  if (first_id && *first_id == RTC_INVALID_GEOMETRY_ID) *first_id = id;
  scenes->push_back(s);
  instances->push_back(inst);
}

void SetTransform(RTCGeometry inst, const Eigen::Isometry3d& X) {
  const Eigen::Matrix<double, 3, 4> m = X.matrix().topRows<3>();
  float xfm[12];
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 3; ++r) xfm[3 * c + r] = static_cast<float>(m(r, c));
  rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
  rtcCommitGeometry(inst);
}

}  // namespace

RayCaster::RayCaster(const TriangleMesh& world_W, const std::vector<TriangleMesh>& links_L,
                     const std::vector<TriangleMesh>& movers_B)
    : impl_(std::make_unique<Impl>()) {
  bool any = !world_W.empty();
  for (const auto& m : links_L) any = any || !m.empty();
  for (const auto& m : movers_B) any = any || !m.empty();
  CG_THROW_UNLESS(any, "the scene has no triangles to scan");
  impl_->device = rtcNewDevice("threads=1");
  if (!impl_->device) throw ArgumentError("Embree: cannot create a device");
  impl_->scene = rtcNewScene(impl_->device);
  if (!world_W.empty()) {
    AttachMesh(impl_->device, impl_->scene, world_W);
    impl_->world_geometry = 0;
  }
  for (const auto& m : links_L) AttachInstance(impl_->device, impl_->scene, m, &impl_->link_scenes, &impl_->link_instances, nullptr);
  for (const auto& m : movers_B)
    AttachInstance(impl_->device, impl_->scene, m, &impl_->mover_scenes, &impl_->mover_instances, &impl_->first_mover_id);
  impl_->mover_enabled.assign(movers_B.size(), true);
  rtcCommitScene(impl_->scene);
}

RayCaster::~RayCaster() {
  for (RTCGeometry g : impl_->link_instances)
    if (g) rtcReleaseGeometry(g);
  for (RTCScene s : impl_->link_scenes)
    if (s) rtcReleaseScene(s);
  for (RTCGeometry g : impl_->mover_instances)
    if (g) rtcReleaseGeometry(g);
  for (RTCScene s : impl_->mover_scenes)
    if (s) rtcReleaseScene(s);
  rtcReleaseScene(impl_->scene);
  rtcReleaseDevice(impl_->device);
}

void RayCaster::SetLinkPoses(const std::vector<Eigen::Isometry3d>& X_WL) {
  CG_THROW_UNLESS(X_WL.size() == impl_->link_instances.size(), "one pose per link mesh: got ", X_WL.size(), " for ",
                  impl_->link_instances.size());
  for (std::size_t i = 0; i < X_WL.size(); ++i) {
    if (impl_->link_instances[i]) SetTransform(impl_->link_instances[i], X_WL[i]);
  }
  rtcCommitScene(impl_->scene);
}

void RayCaster::SetMoverPoses(const std::vector<Eigen::Isometry3d>& X_WB, const std::vector<bool>& present) {
  CG_THROW_UNLESS(X_WB.size() == impl_->mover_instances.size() && present.size() == X_WB.size(), "one pose and presence per moving body: got ",
                  X_WB.size(), " and ", present.size(), " for ", impl_->mover_instances.size());
  for (std::size_t i = 0; i < X_WB.size(); ++i) {
    RTCGeometry inst = impl_->mover_instances[i];
    if (!inst) continue;
    if (present[i] != impl_->mover_enabled[i]) {
      if (present[i]) {
        rtcEnableGeometry(inst);
      } else {
        rtcDisableGeometry(inst);
      }
      impl_->mover_enabled[i] = present[i];
    }
    if (present[i]) SetTransform(inst, X_WB[i]);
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
  hit.on_crane = rh.hit.instID[0] != RTC_INVALID_GEOMETRY_ID && rh.hit.instID[0] < impl_->first_mover_id;
  return hit;
}

}  // namespace craneguard
