// SPDX-License-Identifier: BSD-3-Clause
#include "ndtkit/sim/raycaster.hpp"

#include <embree3/rtcore.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "ndtkit/core/error.hpp"

namespace ndtkit::sim {
namespace {

/// Ray-cylinder intersection of the lateral surface (no caps: poles stand on the ground).
bool hit_cylinder(const Cylinder& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                  double tmin, double tmax, double& t_out) {
  const Eigen::Vector2d oc = o.head<2>() - c.axis, dd = d.head<2>();
  const double A = dd.squaredNorm();
  if (A < 1e-18) return false;
  const double B = 2.0 * oc.dot(dd), C = oc.squaredNorm() - c.radius * c.radius;
  const double disc = B * B - 4.0 * A * C;
  if (disc < 0.0) return false;
  const double sq = std::sqrt(disc);
  for (const double t : {(-B - sq) / (2.0 * A), (-B + sq) / (2.0 * A)}) {
    if (t <= tmin || t > tmax) continue;
    const double z = o.z() + t * d.z();
    if (z >= c.z0 && z <= c.z1) {
      t_out = t;
      return true;
    }
  }
  return false;
}

void cylinder_bounds(const RTCBoundsFunctionArguments* args) {
  const auto* cyl = static_cast<const Cylinder*>(args->geometryUserPtr) + args->primID;
  RTCBounds* b = args->bounds_o;
  b->lower_x = float(cyl->axis.x() - cyl->radius);
  b->lower_y = float(cyl->axis.y() - cyl->radius);
  b->lower_z = float(cyl->z0);
  b->upper_x = float(cyl->axis.x() + cyl->radius);
  b->upper_y = float(cyl->axis.y() + cyl->radius);
  b->upper_z = float(cyl->z1);
}

void cylinder_intersect(const RTCIntersectFunctionNArguments* args) {
  if (args->N != 1 || !args->valid[0]) return;
  auto* rh = reinterpret_cast<RTCRayHit*>(args->rayhit);
  const auto* cyl = static_cast<const Cylinder*>(args->geometryUserPtr) + args->primID;
  const Eigen::Vector3d o(rh->ray.org_x, rh->ray.org_y, rh->ray.org_z);
  const Eigen::Vector3d d(rh->ray.dir_x, rh->ray.dir_y, rh->ray.dir_z);
  double t = 0.0;
  if (!hit_cylinder(*cyl, o, d, rh->ray.tnear, rh->ray.tfar, t)) return;
  const Eigen::Vector3d p = o + t * d;
  rh->ray.tfar = static_cast<float>(t);
  rh->hit.Ng_x = static_cast<float>(p.x() - cyl->axis.x());
  rh->hit.Ng_y = static_cast<float>(p.y() - cyl->axis.y());
  rh->hit.Ng_z = 0.0f;
  rh->hit.u = rh->hit.v = 0.0f;
  rh->hit.primID = args->primID;
  rh->hit.geomID = args->geomID;
  rh->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

void cylinder_occluded(const RTCOccludedFunctionNArguments* args) {
  if (args->N != 1 || !args->valid[0]) return;
  auto* ray = reinterpret_cast<RTCRay*>(args->ray);
  const auto* cyl = static_cast<const Cylinder*>(args->geometryUserPtr) + args->primID;
  double t = 0.0;
  if (hit_cylinder(*cyl, {ray->org_x, ray->org_y, ray->org_z}, {ray->dir_x, ray->dir_y, ray->dir_z},
                   ray->tnear, ray->tfar, t)) {
    ray->tfar = -std::numeric_limits<float>::infinity();
  }
}

}  // namespace

struct Raycaster::Impl {
  const World* world = nullptr;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  unsigned mesh_id = RTC_INVALID_GEOMETRY_ID, cyl_id = RTC_INVALID_GEOMETRY_ID;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

Raycaster::Raycaster(const World& world) : impl_(std::make_unique<Impl>()) {
  impl_->world = &world;
  // No "threads=" setting: with one, Debian's TBB-based Embree installs a process-wide
  // tbb::global_control that would cap every TBB arena (ours included) while the device lives.
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) throw Error("Embree: cannot create a device");
  impl_->scene = rtcNewScene(impl_->device);
  if (!world.triangles.empty()) {
    RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), world.vertices.size()));
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                world.triangles.size()));
    if (!v || !idx) throw Error("Embree: cannot allocate geometry buffers");
    for (std::size_t i = 0; i < world.vertices.size(); ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + k] = world.vertices[i][k];
    for (std::size_t i = 0; i < world.triangles.size(); ++i)
      for (int k = 0; k < 3; ++k) idx[3 * i + k] = static_cast<unsigned>(world.triangles[i][k]);
    rtcCommitGeometry(g);
    impl_->mesh_id = rtcAttachGeometry(impl_->scene, g);
    rtcReleaseGeometry(g);
  }
  if (!world.cylinders.empty()) {
    RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(g, static_cast<unsigned>(world.cylinders.size()));
    rtcSetGeometryUserData(g, const_cast<Cylinder*>(world.cylinders.data()));
    rtcSetGeometryBoundsFunction(g, cylinder_bounds, nullptr);
    rtcSetGeometryIntersectFunction(g, cylinder_intersect);
    rtcSetGeometryOccludedFunction(g, cylinder_occluded);
    rtcCommitGeometry(g);
    impl_->cyl_id = rtcAttachGeometry(impl_->scene, g);
    rtcReleaseGeometry(g);
  }
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  rtcCommitScene(impl_->scene);
  if (rtcGetDeviceError(impl_->device) != RTC_ERROR_NONE) throw Error("Embree: scene build failed");
}

Raycaster::~Raycaster() = default;

std::optional<RayHit> Raycaster::cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                      double max_range, double min_range) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray.org_x = float(o.x());
  rh.ray.org_y = float(o.y());
  rh.ray.org_z = float(o.z());
  rh.ray.dir_x = float(d.x());
  rh.ray.dir_y = float(d.y());
  rh.ray.dir_z = float(d.z());
  rh.ray.tnear = float(min_range);
  rh.ray.tfar = float(max_range);
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  RayHit hit;
  const World& w = *impl_->world;
  if (rh.hit.geomID == impl_->cyl_id) {
    // Exact range in double precision (Embree's tfar is float).
    const Cylinder& c = w.cylinders[rh.hit.primID];
    double t = 0.0;
    hit.range = hit_cylinder(c, o, d, min_range, max_range * 1.000001, t) ? t : rh.ray.tfar;
    hit.surface = c.surface;
  } else {
    const Eigen::Vector3i& tri = w.triangles[rh.hit.primID];
    const Eigen::Vector3d a = w.vertices[tri[0]].cast<double>();
    const Eigen::Vector3d ab = w.vertices[tri[1]].cast<double>() - a;
    const Eigen::Vector3d ac = w.vertices[tri[2]].cast<double>() - a;
    const Eigen::Vector3d n = ab.cross(ac);
    const double den = n.dot(d);
    // Exact plane intersection in double precision.
    hit.range = std::abs(den) > 1e-15 ? n.dot(a - o) / den : rh.ray.tfar;
    hit.surface = w.triangle_surface[rh.hit.primID];
  }
  hit.normal = Eigen::Vector3d(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
  if (hit.normal.dot(d) > 0.0) hit.normal = -hit.normal;
  return hit;
}

}  // namespace ndtkit::sim
