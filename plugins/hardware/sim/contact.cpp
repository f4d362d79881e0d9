#include "contact.hpp"

#include <ccd/ccd.h>
#include <ccd/vec3.h>

#include <algorithm>
#include <cmath>

namespace handeye::sim {
namespace {

struct CapsuleShape {
  Eigen::Vector3d a, b;
  double radius;
};

void capsule_support(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto* c = static_cast<const CapsuleShape*>(obj);
  const Eigen::Vector3d d(dir->v[0], dir->v[1], dir->v[2]);
  const double n = d.norm();
  Eigen::Vector3d p = d.dot(c->b - c->a) >= 0 ? c->b : c->a;
  if (n > 0) p += d * (c->radius / n);
  ccdVec3Set(out, p.x(), p.y(), p.z());
}

void capsule_centre(const void* obj, ccd_vec3_t* out) {
  const auto* c = static_cast<const CapsuleShape*>(obj);
  const Eigen::Vector3d m = 0.5 * (c->a + c->b);
  ccdVec3Set(out, m.x(), m.y(), m.z());
}

/// The point of segment a-b nearest to p.
Eigen::Vector3d nearest_on_segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const Eigen::Vector3d& p) noexcept {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return a + t * ab;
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

/// MPR between a shape of ours (its support and centre functions) and a
/// world object: depth, MPR's contact point and the separation normal, whose
/// sign the caller settles.
template <typename ShapeT>
Penetration mpr_against(const ShapeT& shape, ccd_support_fn support, ccd_center_fn centre,
                        const Object& o) noexcept {
  Penetration r;
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = support;
  ccd.support2 = object_support;
  ccd.center1 = centre;
  ccd.center2 = object_centre;
  ccd.max_iterations = 100;
  ccd.mpr_tolerance = 1e-7;
  ccd_real_t depth = 0;
  ccd_vec3_t dir, pos;
  if (ccdMPRPenetration(&shape, &o, &ccd, &depth, &dir, &pos) == 0) {
    r.penetrating = true;
    r.depth = depth;
    r.point = Eigen::Vector3d(pos.v[0], pos.v[1], pos.v[2]);  // refined by the caller
    Eigen::Vector3d normal(dir.v[0], dir.v[1], dir.v[2]);
    normal.normalize();
    r.normal = normal;
  }
  return r;
}

/// The deepest of a shape's penetrations (`of`) into the world's solids;
/// `which` gets its object's index.
template <typename Of>
Penetration deepest_in(const World& w, int* which, const Of& of) noexcept {
  Penetration deepest;
  for (std::size_t i = 0; i < w.objects.size(); ++i) {
    const Object& o = w.objects[i];
    if (!o.solid) continue;
    const Penetration p = of(o);
    if (p.penetrating && (!deepest.penetrating || p.depth > deepest.depth)) {
      deepest = p;
      if (which != nullptr) *which = static_cast<int>(i);
    }
  }
  return deepest;
}

/// The point of solid `o`'s surface (a sphere, box or cylinder) nearest to
/// p, the surface's outward normal there, and p's signed distance from it
/// (negative inside). Closed form: exact at edges and faces, where MPR's
/// separation direction is only near the least one (a hand on a bottle's
/// top rim got a sideways normal, and a touch point 16 mm above the top).
double nearest_on_surface(const Object& o, const Eigen::Vector3d& p, Eigen::Vector3d& q,
                          Eigen::Vector3d& normal) noexcept {
  const Eigen::Vector3d d = p - o.position;
  switch (o.shape) {
    case Shape::sphere: {
      const double r = d.norm();
      normal = r > 1e-12 ? Eigen::Vector3d(d / r) : Eigen::Vector3d::UnitZ();
      q = o.position + o.radius * normal;
      return r - o.radius;
    }
    case Shape::box: {
      const Eigen::Vector3d l = o.rotation.transpose() * d;
      const Eigen::Vector3d h = 0.5 * o.size;
      const Eigen::Vector3d clamped = l.cwiseMax(-h).cwiseMin(h);
      if (clamped != l) {  // outside: the nearest point of the box
        const Eigen::Vector3d away = l - clamped;
        const double dist = away.norm();
        q = o.position + o.rotation * clamped;
        normal = o.rotation * (away / dist);
        return dist;
      }
      // Inside: out through the nearest face.
      int axis = 0;
      for (int i = 1; i < 3; ++i)
        if (h[i] - std::fabs(l[i]) < h[axis] - std::fabs(l[axis])) axis = i;
      Eigen::Vector3d face = l;
      const double side = l[axis] >= 0 ? 1.0 : -1.0;
      face[axis] = side * h[axis];
      q = o.position + o.rotation * face;
      normal = o.rotation.col(axis) * side;
      return -(h[axis] - std::fabs(l[axis]));
    }
    case Shape::cylinder: {
      const Eigen::Vector3d axis = o.rotation.col(2);
      const double along = d.dot(axis), half = 0.5 * o.height;
      const Eigen::Vector3d radial = d - along * axis;
      const double rho = radial.norm();
      const Eigen::Vector3d out =
          rho > 1e-12 ? Eigen::Vector3d(radial / rho) : Eigen::Vector3d(o.rotation.col(0));
      if (rho > o.radius || std::fabs(along) > half) {  // outside: clamp to the solid
        const double a = std::clamp(along, -half, half);
        q = o.position + a * axis + std::min(rho, o.radius) * out;
        const Eigen::Vector3d away = p - q;
        const double dist = away.norm();
        normal = away / dist;
        return dist;
      }
      // Inside: out through the side or the nearer cap, whichever is nearer.
      const double to_side = o.radius - rho, to_cap = half - std::fabs(along);
      if (to_side < to_cap) {
        q = o.position + along * axis + o.radius * out;
        normal = out;
        return -to_side;
      }
      const double cap = along >= 0 ? 1.0 : -1.0;
      q = o.position + cap * half * axis + radial;
      normal = cap * axis;
      return -to_cap;
    }
    case Shape::plane: break;
  }
  const Eigen::Vector3d n = o.normal();
  const double height = d.dot(n);
  q = p - height * n;
  normal = n;
  return height;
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
  // Cheap rejection first.
  const double reach = o.bounding_radius() + radius;
  if ((centre - o.position).squaredNorm() > reach * reach) return r;
  Eigen::Vector3d q, n;
  const double distance = nearest_on_surface(o, centre, q, n);
  if (distance < radius) {
    r.penetrating = true;
    r.depth = radius - distance;
    r.point = q;
    r.normal = n;
  }
  return r;
}

Penetration capsule_against(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                            const Object& o) noexcept {
  Penetration r;
  if (o.shape == Shape::plane) {
    const Eigen::Vector3d n = o.normal();
    const double ha = (a - o.position).dot(n), hb = (b - o.position).dot(n);
    const Eigen::Vector3d& low = ha <= hb ? a : b;
    const double height = std::min(ha, hb);
    if (height < radius) {
      r.penetrating = true;
      r.depth = radius - height;
      r.point = low - height * n;
    }
    return r;
  }
  // Cheap rejection before MPR: the object's bounding sphere against the
  // segment's nearest point.
  const double reach = o.bounding_radius() + radius;
  if ((nearest_on_segment(a, b, o.position) - o.position).squaredNorm() > reach * reach) return r;
  const CapsuleShape c{a, b, radius};
  r = mpr_against(c, capsule_support, capsule_centre, o);
  if (r.penetrating) {
    // As for a sphere: the segment's point nearest MPR's contact, moved out
    // along the normal (object towards capsule) to the object's surface.
    const Eigen::Vector3d core = nearest_on_segment(a, b, r.point);
    if ((core - r.point).dot(r.normal) < 0) r.normal = -r.normal;
    r.point = core - (radius - r.depth) * r.normal;
  }
  return r;
}

Penetration capsule_against_world(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                                  const World& w, int* which) noexcept {
  return deepest_in(w, which, [&](const Object& o) { return capsule_against(a, b, radius, o); });
}

Penetration sphere_against_world(const Eigen::Vector3d& centre, double radius, const World& w,
                                 int* which) noexcept {
  return deepest_in(w, which, [&](const Object& o) { return sphere_against(centre, radius, o); });
}

}  // namespace handeye::sim
