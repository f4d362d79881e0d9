// The simulated world: convex objects read from a YAML file (etc/worlds/).
//
// Thread contract: loaded at configure time; immutable afterwards, read by
// the RT step (contact) and the renderer at once.
#pragma once

#include <Eigen/Geometry>

#include <array>
#include <string>
#include <vector>

namespace handeye::sim {

enum class Shape { sphere, box, cylinder, plane };

struct Object {
  std::string name;
  Shape shape = Shape::sphere;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< centre (plane: a point on it), root frame
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double radius = 0;                                    ///< sphere, cylinder
  double height = 0;                                    ///< cylinder, along its local z
  Eigen::Vector3d size = Eigen::Vector3d::Zero();       ///< box: full extents; plane: unused
  std::array<float, 3> colour{0.5f, 0.5f, 0.5f};        ///< linear RGB 0..1
  bool visible = true;                                  ///< the camera sees it
  bool solid = true;                                    ///< the hand cannot pass through it
  /// Plane normal (root frame) = rotation * z.
  Eigen::Vector3d normal() const { return rotation.col(2); }
  /// Radius of a sphere around `position` that holds the object (planes: 0).
  double bounding_radius() const;
};

struct World {
  std::vector<Object> objects;
  std::array<float, 3> background{0.78f, 0.78f, 0.80f};
  Eigen::Vector3d light_direction{-0.3, 0.2, -1.0};  ///< towards the scene, root frame
  float ambient = 0.35f;
  const Object* find(const std::string& name) const;
};

/// Reads a world file. On error, `error` lists each problem as
/// "file:line: key: what is wrong" and the world is empty.
bool load_world(const std::string& path, World& world, std::string& error);
bool parse_world(const std::string& text, const std::string& name, World& world, std::string& error);

}  // namespace handeye::sim
