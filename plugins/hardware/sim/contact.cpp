#include "contact.hpp"

#include <ccd/ccd.h>
#include <ccd/vec3.h>

#include <cmath>

namespace handeye::sim {
namespace {

struct SphereShape {
  Eigen::Vector3d centre;
  double radius;
};

void sphere_support(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* s = static_cast<const SphereShape*>(obj);
  Eigen::Vector3d d(dir->v[0], dir->v[1], dir->v[2]);
  const double n = d.norm();
  const Eigen::Vector3d p = n > 0 ? Eigen::Vector3d(s->centre + d * (s->radius / n)) : s->centre;
  ccdVec3Set(out, p.x(), p.y(), p.z());
}

void sphere_centre(const void* obj, ccd_vec3_t* out) {
  const auto* s = static_cast<const SphereShape*>(obj);
  ccdVec3Set(out, s->centre.x(), s->centre.y(), s->centre.z());
}

void object_support(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* o = static_cast<const Object*>(obj);
  const Eigen::Vector3d d(dir->v[0], dir->v[1], dir->v[2]);
  Eigen::Vector3d p = o->position;
  switch (o->shape) {
    case Shape::sphere: {
      const double n = d.norm();
      if (n > 0) p += d * (o->radius / n);
      break;
    }
    case Shape::box: {
      const Eigen::Vector3d local = o->rotation.transpose() * d;
      const Eigen::Vector3d corner(std::copysign(0.5 * o->size.x(), local.x()),
                                   std::copysign(0.5 * o->size.y(), local.y()),
                                   std::copysign(0.5 * o->size.z(), local.z()));
      p += o->rotation * corner;
      break;
    }
    case Shape::cylinder: {
      const Eigen::Vector3d axis = o->rotation.col(2);
      const double along = d.dot(axis);
      p += axis * std::copysign(0.5 * o->height, along);
      const Eigen::Vector3d radial = d - along * axis;
      const double n = radial.norm();
      if (n > 1e-12) p += radial * (o->radius / n);
      break;
    }
    case Shape::plane: break;  // not used: planes are solved in closed form
  }
  ccdVec3Set(out, p.x(), p.y(), p.z());
}

void object_centre(const void* obj, ccd_vec3_t* out) {
  const auto* o = static_cast<const Object*>(obj);
  ccdVec3Set(out, o->position.x(), o->position.y(), o->position.z());
}

}  // namespace

Penetration sphere_against(const Eigen::Vector3d& centre, double radius, const Object& o) noexcept {
  Penetration r;
  if (o.shape == Shape::plane) {
    // The plane is the boundary of the half space below its normal.
    const Eigen::Vector3d n = o.normal();
    const double height = (centre - o.position).dot(n);
    if (height < radius) {
      r.penetrating = true;
      r.depth = radius - height;
      r.point = centre - height * n;
    }
    return r;
  }
  // Cheap rejection before MPR.
  const double reach = o.bounding_radius() + radius;
  if ((centre - o.position).squaredNorm() > reach * reach) return r;

  SphereShape s{centre, radius};
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = sphere_support;
  ccd.support2 = object_support;
  ccd.center1 = sphere_centre;
  ccd.center2 = object_centre;
  ccd.max_iterations = 100;
  ccd.mpr_tolerance = 1e-7;
  ccd_real_t depth = 0;
  ccd_vec3_t dir, pos;
  if (ccdMPRPenetration(&s, &o, &ccd, &depth, &dir, &pos) == 0) {
    r.penetrating = true;
    r.depth = depth;
    // The touched point from the separation normal and the depth, both of
    // which MPR gives precisely: the sphere's deepest point, moved back out
    // by the depth along the normal (object towards sphere).
    const Eigen::Vector3d mid(pos.v[0], pos.v[1], pos.v[2]);
    Eigen::Vector3d normal(dir.v[0], dir.v[1], dir.v[2]);
    normal.normalize();
    if ((centre - mid).dot(normal) < 0) normal = -normal;
    r.point = centre - (radius - depth) * normal;
  }
  return r;
}

Penetration sphere_against_world(const Eigen::Vector3d& centre, double radius, const World& w,
                                 int* which) noexcept {
  Penetration deepest;
  for (std::size_t i = 0; i < w.objects.size(); ++i) {
    const Object& o = w.objects[i];
    if (!o.solid) continue;
    const Penetration p = sphere_against(centre, radius, o);
    if (p.penetrating && (!deepest.penetrating || p.depth > deepest.depth)) {
      deepest = p;
      if (which != nullptr) *which = static_cast<int>(i);
    }
  }
  return deepest;
}

}  // namespace handeye::sim
