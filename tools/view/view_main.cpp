// handeye-view: a live view of handeyed in the browser. A DDS client of its
// own (handeye::client; the real-time daemon never serves HTTP) that serves
// one page, on 127.0.0.1 by default:
//   GET  /             the page (tools/view/web, installed in share/handeye/view)
//   GET  /camera.jpg   the newest image of the camera topic (the eye's view);
//                      the camera subscription lives while the page asks for
//                      images (5 s after the last request it goes, and the
//                      daemon stops drawing)
//   GET  /state.json   the daemon's status, joints (measured, commanded,
//                      limits), percepts, the behaviours' phases and
//                      progress, each network's samples, local models and
//                      recent error (the last 2 min), the event log
//   POST /command      {"kind": ...}: look, reach (a target, or a pixel of
//                      the image with "u", "v"), babble, confirm, reject,
//                      home, stop, estop, estop_release; the answer is the
//                      command's outcome
// Nothing is fetched at run time: the page is plain HTML and JavaScript.
// Eigen first: httplib.h brings in <resolv.h>, whose _res macro is a
// parameter's name in Eigen.
#include <Eigen/Dense>
// (a group of its own, kept after Eigen)
#include <httplib.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/cli.hpp"
#include "common/tool_support.hpp"
#include "handeye/client.hpp"

namespace {

namespace hc = handeye::client;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};
httplib::Server* g_server = nullptr;

extern "C" void on_signal(int) {
  g_stop = true;
  if (g_server != nullptr) g_server->stop();
}

std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The page's files: --web, else share/handeye/view beside the binary's
// prefix, else the source tree's.
std::filesystem::path web_dir(const std::string& given) {
  if (!given.empty()) return given;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto installed = exe.parent_path().parent_path() / "share/handeye/view";
    if (std::filesystem::exists(installed / "index.html")) return installed;
  }
  return std::filesystem::path(HANDEYE_SOURCE_DIR) / "tools/view/web";
}

const char* event_kind(hc::Event::Kind k) {
  switch (k) {
    case hc::Event::Kind::goal_accepted: return "accepted";
    case hc::Event::Kind::goal_rejected: return "rejected";
    case hc::Event::Kind::goal_done: return "done";
    case hc::Event::Kind::goal_failed: return "failed";
    case hc::Event::Kind::progress: return "progress";
    case hc::Event::Kind::obstacle: return "obstacle";
    case hc::Event::Kind::touch: return "touch";
    case hc::Event::Kind::fault: return "fault";
    case hc::Event::Kind::sample: return "sample";
    case hc::Event::Kind::stall: return "stall";
  }
  return "?";
}

// What the page shows, as the client's callbacks leave it.
class Model {
 public:
  explicit Model(hc::Client& c) : client_(c) {}

  void start() {
    joints_sub_ = client_.on_joints([this](const hc::JointStates& js) {
      const std::lock_guard<std::mutex> lock(m_);
      joints_ = js;
    });
    events_sub_ = client_.on_events([this](const hc::Event& e) {
      if (e.kind == hc::Event::Kind::sample || e.kind == hc::Event::Kind::progress) return;
      const std::lock_guard<std::mutex> lock(m_);
      events_.push_back({{"kind", event_kind(e.kind)},
                         {"source", e.source},
                         {"text", e.text},
                         {"stamp_ns", e.stamp_ns},
                         {"seq", ++event_seq_}});
      while (events_.size() > 50) events_.pop_front();
    });
    percepts_sub_ = client_.on_percepts([this](const hc::Percepts& p) {
      const std::lock_guard<std::mutex> lock(m_);
      percepts_ = p;
    });
    behaviours_sub_ = client_.on_behaviours([this](const hc::Behaviours& b) {
      const std::lock_guard<std::mutex> lock(m_);
      behaviours_ = b;
    });
    learners_sub_ = client_.on_learners([this](const hc::Learner& l) {
      const std::lock_guard<std::mutex> lock(m_);
      // Each network's recent error over the last 120 reports (2 min).
      Network& n = learners_[l.network];
      n.last = l;
      n.errors.push_back(l.recent_error);
      while (n.errors.size() > 120) n.errors.pop_front();
    });
    status_thread_ = std::thread([this] {
      while (!g_stop) {
        auto st = client_.status(0.5);
        {
          const std::lock_guard<std::mutex> lock(m_);
          status_ = st;
        }
        {
          // No page has asked for an image for 5 s: no camera reader.
          const std::lock_guard<std::mutex> lock(camera_m_);
          if (camera_sub_ && Clock::now() - last_image_request_ > std::chrono::seconds(5))
            camera_sub_.reset();
        }
        for (int i = 0; i < 10 && !g_stop; ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });
  }
  void stop() {
    if (status_thread_.joinable()) status_thread_.join();
    {
      const std::lock_guard<std::mutex> lock(camera_m_);
      camera_sub_.reset();
    }
    joints_sub_.reset();
    events_sub_.reset();
    percepts_sub_.reset();
    behaviours_sub_.reset();
    learners_sub_.reset();
  }

  /// The newest image (and subscribes to the camera topic when it was not).
  std::optional<hc::CameraImage> image() {
    {
      const std::lock_guard<std::mutex> lock(camera_m_);
      last_image_request_ = Clock::now();
      if (!camera_sub_) {
        camera_sub_ = client_.on_camera([this](const hc::CameraImage& img) {
          const std::lock_guard<std::mutex> l(image_m_);
          image_ = img;
        });
      }
    }
    const std::lock_guard<std::mutex> l(image_m_);
    return image_;
  }

  /// The newest percepts' frame (0: none yet).
  std::uint64_t percepts_frame() {
    const std::lock_guard<std::mutex> lock(m_);
    return percepts_ ? percepts_->frame : 0;
  }

  /// The 3-D position of the percept of `colour` nearest the image's
  /// centre that has one (in the central area), from a frame after
  /// `after`, waiting up to `timeout_s` for it.
  std::optional<Eigen::Vector3d> centred_percept(long colour, std::uint64_t after,
                                                 double timeout_s) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end && !g_stop) {
      {
        const std::lock_guard<std::mutex> lock(m_);
        double cx = 512, cy = 384;
        {
          const std::lock_guard<std::mutex> l(image_m_);
          if (image_ && image_->intrinsics[0] > 0) {
            cx = image_->intrinsics[2];
            cy = image_->intrinsics[3];
          }
        }
        if (percepts_ && percepts_->frame > after) {
          const hc::Percepts::Item* best = nullptr;
          for (const auto& p : percepts_->items) {
            if (!p.has_position || p.colour != colour) continue;
            if (best == nullptr ||
                std::hypot(p.u - cx, p.v - cy) < std::hypot(best->u - cx, best->v - cy))
              best = &p;
          }
          if (best != nullptr)
            return Eigen::Vector3d(best->position_root[0], best->position_root[1],
                                   best->position_root[2]);
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return std::nullopt;
  }

  json state() {
    const std::lock_guard<std::mutex> lock(m_);
    json s;
    if (status_) {
      s["daemon"] = {{"state", status_->state},
                     {"version", status_->version},
                     {"components", status_->components},
                     {"estopped", status_->estopped}};
    } else {
      s["daemon"] = nullptr;
    }
    json joints = json::array();
    if (joints_) {
      for (std::size_t i = 0; i < joints_->position.size(); ++i) {
        json j = {{"position", joints_->position[i]}, {"command", joints_->command[i]}};
        if (status_ && i < status_->joint_names.size()) {
          j["name"] = status_->joint_names[i];
          j["min"] = status_->joint_min[i];
          j["max"] = status_->joint_max[i];
        } else {
          j["name"] = "joint " + std::to_string(i);
        }
        joints.push_back(j);
      }
      s["estopped"] = joints_->estopped;
      s["cycle"] = joints_->cycle;
    } else {
      s["estopped"] = status_ ? json(status_->estopped) : json(nullptr);
    }
    s["joints"] = joints;
    json items = json::array();
    if (percepts_) {
      for (const auto& p : percepts_->items) {
        json it = {{"u", p.u},
                   {"v", p.v},
                   {"size_px", p.size_px},
                   {"colour", p.colour},
                   {"area", p.area},
                   {"cell", p.cell},
                   {"saccade", {p.saccade[0], p.saccade[1]}}};
        it["position_root"] = p.has_position ? json(p.position_root) : json(nullptr);
        items.push_back(it);
      }
      s["percepts"] = {{"frame", percepts_->frame},
                       {"head", percepts_->head},
                       {"fixated", percepts_->fixated},
                       {"hand_found", percepts_->hand_found},
                       {"items", items}};
    } else {
      s["percepts"] = nullptr;
    }
    {
      const std::lock_guard<std::mutex> l(image_m_);
      if (image_)
        s["image"] = {{"frame", image_->frame},       {"head", image_->head},
                      {"bytes", image_->data.size()}, {"draw_us", image_->draw_us},
                      {"width", image_->width},       {"height", image_->height}};
      else
        s["image"] = nullptr;
    }
    s["events"] = json(std::vector<json>(events_.begin(), events_.end()));
    json behaviours = json::array();
    if (behaviours_) {
      for (const auto& e : behaviours_->entries)
        behaviours.push_back({{"name", e.name},
                              {"phase", e.phase},
                              {"enabled", e.enabled},
                              {"busy", e.busy},
                              {"reflex", e.reflex},
                              {"suspended", e.suspended},
                              {"progress", e.progress}});
    }
    s["behaviours"] = behaviours;
    json networks = json::array();
    for (const auto& [name, n] : learners_) {
      networks.push_back({{"network", name},
                          {"plugin", n.last.plugin},
                          {"active", n.last.active},
                          {"samples", n.last.samples},
                          {"stored", n.last.stored},
                          {"local_models", n.last.local_models},
                          {"recent_error", n.last.recent_error},
                          {"training_progress", n.last.training_progress},
                          {"errors", std::vector<double>(n.errors.begin(), n.errors.end())}});
    }
    s["learners"] = networks;
    return s;
  }

  /// A pixel of the image shown (its camera) to a root-frame point: the
  /// percept there when it has a 3-D position; on a percept without one,
  /// 0.5 m along the pixel's viewing ray; elsewhere the ray's meeting with
  /// the table's plane (z = 0) within 2 m, else 0.5 m along it. `exact`:
  /// from a percept's 3-D position.
  std::optional<Eigen::Vector3d> point_at(double u, double v, bool& exact, std::string& why,
                                          long* colour = nullptr) {
    exact = false;
    double clicked_size_px = 0;
    std::optional<hc::CameraImage> img;
    std::optional<hc::Percepts> ps;
    {
      const std::lock_guard<std::mutex> lock(m_);
      ps = percepts_;
      const std::lock_guard<std::mutex> l(image_m_);
      img = image_;
    }
    if (ps) {
      for (const auto& p : ps->items) {
        const double r = std::max(12.0, 0.5 * p.size_px + 6.0);
        if (std::hypot(p.u - u, p.v - v) > r) continue;
        if (colour != nullptr) *colour = p.colour;
        clicked_size_px = p.size_px;
        if (p.has_position) {
          exact = true;
          return Eigen::Vector3d(p.position_root[0], p.position_root[1], p.position_root[2]);
        }
      }
    }
    if (!img || img->intrinsics[0] <= 0) {
      why = "no image yet: the pixel has no ray";
      return std::nullopt;
    }
    // The ray is the image's: from the head's pose when it was taken.
    if (ps && std::max(std::fabs(img->head[0] - ps->head[0]),
                       std::fabs(img->head[1] - ps->head[1])) > 0.01) {
      why =
          "the image is from another head pose than the percepts: click again when the view has "
          "caught up";
      return std::nullopt;
    }
    const auto& P = img->camera_in_root;
    Eigen::Matrix3d R;
    R << P[0], P[1], P[2], P[4], P[5], P[6], P[8], P[9], P[10];
    const Eigen::Vector3d t(P[3], P[7], P[11]);
    const auto& k = img->intrinsics;
    const Eigen::Vector3d d =
        (R * Eigen::Vector3d((u - k[2]) / k[0], (v - k[3]) / k[1], 1.0)).normalized();
    // No depth there (a percept outside the central area, or no percept):
    // on the table top (the root frame's z = 0, where things rest in paper
    // A's set-up) along the ray within 2 m: a percept's centre as high
    // above it as half the width it looks at that distance (s such that
    // t.z + s d.z = size_px s / 2 fx), a bare pixel on the table itself.
    // Else 0.5 m along the ray (the innate saccade map's nominal depth).
    const double half = clicked_size_px > 0 ? 0.5 * clicked_size_px / k[0] : 0.0;
    if (d.z() < -1e-6 && t.z() > 0) {
      const double s = t.z() / (half - d.z());
      if (s > 0 && s < 2.0) return t + s * d;
    }
    return t + 0.5 * d;
  }

 private:
  hc::Client& client_;
  // m_ and image_m_ guard what the callbacks write; camera_m_ the camera
  // subscription. A subscription is made or dropped under camera_m_ alone:
  // its destructor waits for the client's running callbacks, which take
  // m_ or image_m_.
  std::mutex m_, image_m_, camera_m_;
  std::optional<hc::Status> status_;
  std::optional<hc::JointStates> joints_;
  std::optional<hc::Percepts> percepts_;
  std::optional<hc::CameraImage> image_;  // under image_m_
  std::optional<hc::Behaviours> behaviours_;
  struct Network {
    hc::Learner last;
    std::deque<double> errors;
  };
  std::map<std::string, Network> learners_;
  std::deque<json> events_;
  std::uint64_t event_seq_ = 0;
  std::unique_ptr<hc::Client::Subscription> joints_sub_, events_sub_, percepts_sub_,
      behaviours_sub_, learners_sub_;
  std::unique_ptr<hc::Client::Subscription> camera_sub_;  // under camera_m_
  Clock::time_point last_image_request_{};                // under camera_m_
  std::thread status_thread_;
};

bool number_of(const json& j, const char* key, double& out) {
  if (!j.contains(key) || !j[key].is_number()) return false;
  out = j[key].get<double>();
  return std::isfinite(out);
}

// The page's command to the daemon's, or an error saying what was wrong.
// A reach to a percept that has no 3-D point yet (outside the central
// area): the head looks at it first, then the arm reaches the percept of its
// colour the look brought into the central area.
struct LookFirst {
  long colour = -1;  ///< the percept's; -1: no look first
  bool wanted() const { return colour >= 0; }
  Eigen::Vector3d ray_point = Eigen::Vector3d::Zero();
};

std::optional<hc::Command> command_of(const json& body, Model& model, std::string& error,
                                      json& said, LookFirst& look_first) {
  using K = hc::Command::Kind;
  if (!body.is_object() || !body.contains("kind") || !body["kind"].is_string()) {
    error = "a command is {\"kind\": ...}";
    return std::nullopt;
  }
  const std::string kind = body["kind"].get<std::string>();
  if (kind == "look" || kind == "reach") {
    Eigen::Vector3d p;
    double u = 0, v = 0;
    if (body.contains("target")) {
      const json& t = body["target"];
      if (!t.is_array() || t.size() != 3 || !t[0].is_number() || !t[1].is_number() ||
          !t[2].is_number()) {
        error = kind + ": target must be [x, y, z] in metres";
        return std::nullopt;
      }
      p = Eigen::Vector3d(t[0].get<double>(), t[1].get<double>(), t[2].get<double>());
    } else if (number_of(body, "u", u) && number_of(body, "v", v)) {
      bool exact = false;
      long colour = -1;
      const auto at = model.point_at(u, v, exact, error, &colour);
      if (!at) return std::nullopt;
      if (kind == "reach" && !exact) {
        if (colour < 0) {
          error = "reach: no 3-D point there (a percept has one, once the eye looks at it)";
          return std::nullopt;
        }
        look_first = {colour, *at};
      }
      p = *at;
      said["from"] = exact ? "the percept's 3-D position" : "the pixel's viewing ray";
    } else {
      error = kind + ": give a target [x, y, z] or a pixel u, v";
      return std::nullopt;
    }
    said["target"] = {p.x(), p.y(), p.z()};
    hc::Command c =
        kind == "reach" ? hc::Command::reach(p.x(), p.y(), p.z()) : hc::Command::simple(K::look);
    if (kind == "look") c.target = {p.x(), p.y(), p.z()};
    return c;
  }
  if (kind == "babble") {
    double n = 0;
    if (!number_of(body, "count", n) || n < 1 || n > 1e6 || n != std::floor(n)) {
      error = "babble: count must be a whole number of movements, 1..1000000";
      return std::nullopt;
    }
    return hc::Command::babble(static_cast<std::uint32_t>(n));
  }
  const struct {
    const char* name;
    K kind;
  } simple[] = {{"confirm", K::confirm}, {"reject", K::reject},
                {"home", K::home},       {"stop", K::stop},
                {"estop", K::estop},     {"estop_release", K::estop_release},
                {"explore", K::explore}, {"workspace", K::workspace}};
  for (const auto& s : simple)
    if (kind == s.name) return hc::Command::simple(s.kind);
  error = "unknown command '" + kind + "'";
  return std::nullopt;
}

const char* outcome_name(hc::Outcome::Kind k) {
  switch (k) {
    case hc::Outcome::Kind::done: return "done";
    case hc::Outcome::Kind::failed: return "failed";
    case hc::Outcome::Kind::rejected: return "rejected";
    case hc::Outcome::Kind::no_daemon: return "no daemon";
    case hc::Outcome::Kind::not_allowed: return "not allowed";
  }
  return "?";
}

}  // namespace

int main(int argc, char** argv) {
  int port = 8080;
  std::string bind = "127.0.0.1", dds_config, identity, web;
  std::uint32_t domain = 0;
  CLI::App app{
      "Serves a live view of handeyed in the browser: the eye's image with the retina drawn on it, "
      "the joints, the behaviours, the networks, the events, e-stop and commands.",
      "handeye-view"};
  handeye::tools::configure(app);
  app.footer(
      "The domain is --domain, else HANDEYE_DDS_DOMAIN, else 0; --identity (else "
      "HANDEYE_DDS_IDENTITY) joins\n"
      "with DDS Security as an operator. Exit status: 0 stopped by a signal, 1 the port or DDS "
      "failed, 2 bad usage.");
  app.add_option("--port", port, "the port to listen on")
      ->check(CLI::Range(1, 65535))
      ->capture_default_str();
  app.add_option("--bind", bind, "the address to listen on (loopback by default)")
      ->capture_default_str();
  app.add_option("--domain", domain, "the DDS domain")
      ->envname("HANDEYE_DDS_DOMAIN")
      ->check(CLI::Range(0, 232));
  app.add_option("--dds-config", dds_config,
                 "Cyclone DDS's configuration (default: the clients' own)");
  app.add_option("--identity", identity, "a DDS Security identity, DIR/NAME");
  app.add_option("--web", web, "the page's directory (default: share/handeye/view)");
  if (const int rc = handeye::tools::parse(app, argc, argv); rc >= 0) return rc;
  const std::filesystem::path dir = web_dir(web);
  const std::string page = read_text(dir / "index.html");
  if (page.empty()) {
    std::fprintf(stderr, "handeye-view: %s/index.html cannot be read (--web DIR)\n", dir.c_str());
    return 2;
  }

  hc::Options options;
  options.domain = domain;
  options.config_file = dds_config.empty() ? handeye::tools::default_dds_config() : dds_config;
  options.identity = identity;
  hc::Client client(options);
  if (!client.connected()) {
    std::fprintf(stderr, "handeye-view: %s\n", client.error().c_str());
    return client.failure() == hc::Client::Failure::options ? 2 : 1;
  }
  Model model(client);
  model.start();

  httplib::Server server;
  g_server = &server;
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  // The page and its files, from the web directory only (no path walks).
  server.Get("/", [&](const httplib::Request&, httplib::Response& res) {
    res.set_content(page, "text/html; charset=utf-8");
  });
  for (const auto& [file, type] :
       {std::pair{"view.js", "text/javascript"}, std::pair{"view.css", "text/css"}}) {
    const std::string text = read_text(dir / file);
    server.Get(std::string("/") + file,
               [text, type = type](const httplib::Request&, httplib::Response& res) {
                 res.set_content(text, type);
               });
  }
  server.Get("/camera.jpg", [&](const httplib::Request&, httplib::Response& res) {
    const auto img = model.image();
    res.set_header("Cache-Control", "no-store");
    if (!img || img->data.empty()) {
      res.status = 503;
      res.set_content("no image yet (is an eye running, and dds.image_rate_hz > 0?)", "text/plain");
      return;
    }
    res.set_header("X-Frame", std::to_string(img->frame));
    res.set_content(std::string(reinterpret_cast<const char*>(img->data.data()), img->data.size()),
                    "image/jpeg");
  });
  server.Get("/state.json", [&](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(model.state().dump(), "application/json");
  });
  server.Post("/command", [&](const httplib::Request& req, httplib::Response& res) {
    json said;
    std::string error;
    const json body = json::parse(req.body, nullptr, false);
    if (body.is_discarded()) {
      error = "the body is not JSON";
    } else if (LookFirst look_first;
               const auto cmd = command_of(body, model, error, said, look_first)) {
      // The e-stop must not wait behind a long goal: every command's
      // outcome is waited for on this request's own thread.
      hc::Command to_send = *cmd;
      if (look_first.wanted()) {
        hc::Command look = hc::Command::simple(hc::Command::Kind::look);
        look.target = {look_first.ray_point.x(), look_first.ray_point.y(),
                       look_first.ray_point.z()};
        const hc::Outcome looked = client.call(look, {}, 3.0);
        // A look that ends at the head's limit may still have brought the
        // percept into the central area (the point looked at is on the
        // table behind it): then its 3-D point is there all the same.
        const auto p = looked.ok() || looked.kind == hc::Outcome::Kind::failed
                           ? model.centred_percept(look_first.colour, model.percepts_frame(), 2.0)
                           : std::nullopt;
        if (!p) {
          said["outcome"] = looked.ok() ? "failed" : outcome_name(looked.kind);
          said["reason"] =
              looked.ok()
                  ? "reach: the eye looked at it, and no percept of its colour has a 3-D point "
                    "in the central area"
                  : "looking at it first: " + looked.reason;
          res.set_content(said.dump(), "application/json");
          return;
        }
        said["look"] = looked.reason;
        said["from"] = "looked at first, then the fixated percept's 3-D position";
        said["target"] = {p->x(), p->y(), p->z()};
        to_send = hc::Command::reach(p->x(), p->y(), p->z());
      }
      const hc::Outcome o = client.call(to_send, {}, 3.0);
      said["outcome"] = outcome_name(o.kind);
      said["reason"] = o.reason;
      res.set_content(said.dump(), "application/json");
      return;
    }
    res.status = 400;
    said["outcome"] = "bad request";
    said["reason"] = error;
    res.set_content(said.dump(), "application/json");
  });
  if (!server.bind_to_port(bind, port)) {
    std::fprintf(stderr, "handeye-view: cannot listen on %s:%d (in use, or not an address here)\n",
                 bind.c_str(), port);
    g_stop = true;
    model.stop();
    return 1;
  }
  std::printf("handeye-view: http://%s:%d/ (domain %u)\n", bind.c_str(), port, domain);
  std::fflush(stdout);
  if (!g_stop) server.listen_after_bind();
  g_stop = true;
  model.stop();
  return 0;
}
