#include "world.hpp"

#include "handeye/files.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <sstream>

namespace handeye::sim {

double Object::bounding_radius() const {
  switch (shape) {
    case Shape::sphere: return radius;
    case Shape::box: return 0.5 * size.norm();
    case Shape::cylinder: return std::sqrt(radius * radius + 0.25 * height * height);
    case Shape::plane: return 0;
  }
  return 0;
}

const Object* World::find(const std::string& name) const {
  for (const Object& o : objects) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

namespace {

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}
  void error(const YAML::Node& n, const std::string& key, const std::string& what) {
    // An absent key has no line (Mark() would throw): the file alone.
    const std::string line = n.IsDefined() ? ":" + std::to_string(n.Mark().line + 1) : "";
    errors_ += (errors_.empty() ? "" : "\n") + file_ + line + ": " + key + ": " + what;
  }
  bool ok() const { return errors_.empty(); }
  const std::string& errors() const { return errors_; }

  void keys(const YAML::Node& n, const std::string& path, std::initializer_list<const char*> allowed) {
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) {
        error(kv.first, path, "a key must be a plain name");
        continue;
      }
      const std::string k = kv.first.Scalar();
      bool known = false;
      for (const char* a : allowed) known = known || k == a;
      if (!known) error(kv.first, path + "." + k, "unknown key");
    }
  }
  bool number(const YAML::Node& n, const std::string& key, double min, double max, double& out) {
    double v = 0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v)) {
      error(n, key, "expected a number");
      return false;
    }
    if (v < min || v > max) {
      std::ostringstream s;
      s << "must be in [" << min << ", " << max << "], got " << n.Scalar();
      error(n, key, s.str());
      return false;
    }
    out = v;
    return true;
  }
  bool vector(const YAML::Node& n, const std::string& key, std::size_t size, double min, double max,
              double* out) {
    if (!n.IsSequence() || n.size() != size) {
      error(n, key, "expected a sequence of " + std::to_string(size) + " numbers");
      return false;
    }
    bool good = true;
    for (std::size_t i = 0; i < size; ++i) {
      good = number(n[i], key + "[" + std::to_string(i) + "]", min, max, out[i]) && good;
    }
    return good;
  }
  bool boolean(const YAML::Node& n, const std::string& key, bool& out) {
    if (!n.IsScalar() || (n.Scalar() != "true" && n.Scalar() != "false")) {
      error(n, key, "expected true or false");
      return false;
    }
    out = n.Scalar() == "true";
    return true;
  }
  bool colour(const YAML::Node& n, const std::string& key, std::array<float, 3>& out) {
    double c[3];
    if (!vector(n, key, 3, 0, 255, c)) return false;
    for (int i = 0; i < 3; ++i) out[i] = static_cast<float>(c[i] / 255.0);
    return true;
  }

 private:
  std::string file_;
  std::string errors_;
};

Eigen::Matrix3d from_rpy(const double rpy[3]) {
  return (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

}  // namespace

bool parse_world(const std::string& text, const std::string& name, World& world, std::string& error) {
  world = World{};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    error = name + ":" + std::to_string(e.mark.line + 1) + ": syntax: " + e.msg;
    return false;
  }
  Reader r(name);
  if (!root.IsMap()) {
    error = name + ":1: a world is a map with 'objects'";
    return false;
  }
  r.keys(root, "world", {"objects", "background", "light_direction", "ambient"});
  if (root["background"]) r.colour(root["background"], "background", world.background);
  if (root["light_direction"]) {
    double d[3];
    if (r.vector(root["light_direction"], "light_direction", 3, -1e3, 1e3, d)) {
      world.light_direction = Eigen::Vector3d(d[0], d[1], d[2]);
      if (world.light_direction.norm() < 1e-9) r.error(root["light_direction"], "light_direction", "must not be zero");
    }
  }
  if (root["ambient"]) {
    double a = 0;
    if (r.number(root["ambient"], "ambient", 0, 1, a)) world.ambient = static_cast<float>(a);
  }
  const YAML::Node objects = root["objects"];
  if (!objects || !objects.IsSequence()) {
    r.error(root, "objects", "missing: a sequence of objects");
  } else {
    std::set<std::string> names;
    for (std::size_t i = 0; i < objects.size(); ++i) {
      const YAML::Node n = objects[i];
      std::string path = "objects[" + std::to_string(i) + "]";
      if (!n.IsMap()) {
        r.error(n, path, "expected a map");
        continue;
      }
      Object o;
      if (!n["name"] || !n["name"].IsScalar()) {
        r.error(n, path + ".name", "missing");
      } else {
        o.name = n["name"].Scalar();
        if (!names.insert(o.name).second) r.error(n["name"], path + ".name", "'" + o.name + "' is used twice");
        path = "objects." + o.name;
      }
      r.keys(n, path, {"name", "shape", "radius", "height", "size", "position", "rpy", "colour",
                       "visible", "solid"});
      const std::string shape = n["shape"] && n["shape"].IsScalar() ? n["shape"].Scalar() : "";
      if (shape == "sphere") o.shape = Shape::sphere;
      else if (shape == "box") o.shape = Shape::box;
      else if (shape == "cylinder") o.shape = Shape::cylinder;
      else if (shape == "plane") o.shape = Shape::plane;
      else r.error(n["shape"] ? n["shape"] : n, path + ".shape",
                   "'" + shape + "' is not one of sphere, box, cylinder, plane");
      const bool shape_known = shape == "sphere" || shape == "box" || shape == "cylinder" || shape == "plane";
      auto need = [&](const char* key) {
        if (!shape_known) return false;
        if (!n[key]) {
          r.error(n, path + "." + key, std::string("missing (a ") + shape + " needs it)");
          return false;
        }
        return true;
      };
      if ((o.shape == Shape::sphere || o.shape == Shape::cylinder) && need("radius")) {
        r.number(n["radius"], path + ".radius", 1e-4, 100, o.radius);
      }
      if (o.shape == Shape::cylinder && need("height")) r.number(n["height"], path + ".height", 1e-4, 100, o.height);
      if (o.shape == Shape::box && need("size")) {
        double s[3];
        if (r.vector(n["size"], path + ".size", 3, 1e-4, 100, s)) o.size = Eigen::Vector3d(s[0], s[1], s[2]);
      }
      if (need("position")) {
        double p[3];
        if (r.vector(n["position"], path + ".position", 3, -100, 100, p)) o.position = Eigen::Vector3d(p[0], p[1], p[2]);
      }
      if (n["rpy"]) {
        double rpy[3];
        if (r.vector(n["rpy"], path + ".rpy", 3, -10, 10, rpy)) o.rotation = from_rpy(rpy);
      }
      if (n["colour"]) r.colour(n["colour"], path + ".colour", o.colour);
      if (n["visible"]) r.boolean(n["visible"], path + ".visible", o.visible);
      if (n["solid"]) r.boolean(n["solid"], path + ".solid", o.solid);
      world.objects.push_back(o);
    }
  }
  if (!r.ok()) {
    error = r.errors();
    world = World{};
    return false;
  }
  world.light_direction.normalize();
  return true;
}

bool load_world(const std::string& path, World& world, std::string& error) {
  std::string text;
  if (const Result r = read_file(path, text); !r) {
    error = r.message();
    return false;
  }
  return parse_world(text, path, world, error);
}

}  // namespace handeye::sim
