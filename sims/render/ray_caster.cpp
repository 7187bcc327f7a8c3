#include "sims/render/ray_caster.h"

#include <embree3/rtcore.h>

#include <cstdio>
#include <string>

#include "sims/core/check.h"

namespace segnav::sim::render {
namespace {

void on_embree_error(void*, RTCError code, const char* message) {
  // One device callback instead of checking every call (Embree tutorials). Embree errors here are
  // out-of-memory or API misuse, neither of which a user can fix by changing input.
  std::fprintf(stderr, "embree error %d: %s\n", static_cast<int>(code), message ? message : "");
}

}  // namespace

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

RayCaster::RayCaster(const Scene& scene) : scene_(scene), impl_(std::make_unique<Impl>()) {
  SEGNAV_CHECK(!scene.triangles.empty(), "cannot ray trace a scene without triangles");
  impl_->device = rtcNewDevice("threads=1");  // segnav's own pool parallelises; no Embree TBB
  SEGNAV_CHECK(impl_->device != nullptr, "could not create an Embree device");
  rtcSetDeviceErrorFunction(impl_->device, on_embree_error, nullptr);

  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);  // traversal speed over build time
  RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  // Copied rather than shared: Embree reads 16 bytes at the last vertex, so it needs padding.
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
      scene.positions.size()));
  for (std::size_t i = 0; i < scene.positions.size(); ++i)
    for (int k = 0; k < 3; ++k) vertices[3 * i + k] = scene.positions[i][k];
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
      scene.triangles.size()));
  for (std::size_t i = 0; i < scene.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) indices[3 * i + k] = scene.triangles[i][k];
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(impl_->scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(impl_->scene);
}

RayCaster::~RayCaster() = default;

void* RayCaster::embree_scene() const { return impl_->scene; }

RayHit RayCaster::intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                            float t_near, float t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh{};
  rh.ray.org_x = origin.x();
  rh.ray.org_y = origin.y();
  rh.ray.org_z = origin.z();
  rh.ray.dir_x = direction.x();
  rh.ray.dir_y = direction.y();
  rh.ray.dir_z = direction.z();
  rh.ray.tnear = t_near;
  rh.ray.tfar = t_far;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  RayHit out;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
  out.t = rh.ray.tfar;
  out.triangle = static_cast<std::int32_t>(rh.hit.primID);
  out.instance = scene_.triangle_instance[rh.hit.primID];
  Eigen::Vector3f n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  n.normalize();
  if (n.dot(direction) > 0) n = -n;
  out.normal = n;
  return out;
}

bool RayCaster::occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                         float t_near, float t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray{};
  ray.org_x = origin.x();
  ray.org_y = origin.y();
  ray.org_z = origin.z();
  ray.dir_x = direction.x();
  ray.dir_y = direction.y();
  ray.dir_z = direction.z();
  ray.tnear = t_near;
  ray.tfar = t_far;
  ray.mask = 0xFFFFFFFFu;
  rtcOccluded1(impl_->scene, &context, &ray);
  return ray.tfar < 0;  // Embree sets tfar = -inf on a hit
}

}  // namespace segnav::sim::render
