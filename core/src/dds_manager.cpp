// The manager thread's part of the bridge (serve_manager, called by the
// daemon's main loop): the jobs that change components or models, which
// only that thread may do (reload, learner set, save, load, train, train
// cancel, obstacles clear), training runs until they end, the obstacle map
// (it owns it: contacts come from the bridge thread; its file, its topic and
// the behaviours' copy follow its changes), and the learners' and the
// executive's status at 1 Hz. Replies go to the bridge thread's outbox.
#include <dds/dds.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iterator>
#include <thread>
#include <type_traits>

#include "control_loop.hpp"
#include "daemon.hpp"
#include "dds_bridge.hpp"
#include "dds_bridge_internal.hpp"
#include "handeye.h"
#include "handeye/files.hpp"
#include "handeye_dds.hpp"
#include "log.hpp"

namespace handeye {

namespace {

template <typename A>
constexpr std::size_t kCount = std::extent_v<A>;

}  // namespace

void DdsBridge::serve_manager() {
  const auto now = std::chrono::steady_clock::now();
  if (e_ != nullptr && now >= next_slow_) {
    next_slow_ = now + std::chrono::seconds(1);
    write_learners();
    write_executive();
  }
  if (e_ != nullptr && now >= next_components_) {
    // The latched status follows the components' states (faults, recovery).
    next_components_ = now + std::chrono::milliseconds(100);
    std::string summary = daemon_.components_summary();
    bool changed = false;
    {
      const std::lock_guard<std::mutex> lock(components_mutex_);
      changed = summary != components_;
      if (changed) components_ = std::move(summary);
    }
    if (changed) status_by_manager_.fetch_add(1, std::memory_order_release);
  }
  serve_training();
  take_contacts();
  serve_obstacles(false);
  serve_jobs();
}

void DdsBridge::manager_reply(const ManagerCommand& m, handeye_ReplyKind kind,
                              const std::string& reason, bool final) {
  Note n;
  n.kind = Note::Kind::reply;
  n.reply = dds_detail::reply_for(m.cmd, kind, reason);
  n.sender = m.sender;
  n.release_request = final;
  post_from_manager(n);
}

void DdsBridge::post_from_manager(const Note& n) {
  // The bridge thread drains this queue within milliseconds: should it
  // still be full, the note waits for room (up to a second).
  for (int tries = 0; !notes_from_manager_.try_push(n); ++tries) {
    if (tries == 1000 || !running_.load(std::memory_order_acquire)) {
      log::error("dds: the reply to ", n.reply.client, " request ", n.reply.request_id,
                 " was lost: the outbox's queue stayed full");
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  manager_notes_posted_.fetch_add(1, std::memory_order_release);
  if (e_ != nullptr) (void)dds_waitset_set_trigger(e_->waitset, true);
}

void DdsBridge::serve_jobs() {
  ManagerCommand m;
  while (e_ != nullptr && to_manager_.try_pop(m)) {
    const handeye_Command& c = m.cmd;
    auto reply = [&](handeye_ReplyKind kind, const std::string& reason) {
      manager_reply(m, kind, reason, true);
    };
    switch (c.kind) {
      case handeye_CMD_TRAIN: {
        TrainingJob job;
        if (c.count > 0) job.iterations = c.count;
        job.test = c.test;
        job.newest = c.samples;
        std::string refused;
        auto started = daemon_.train_networks(c.name, job, refused);
        if (!started) {
          reply(handeye_REPLY_FAILED, "train: " + started.error());
          break;
        }
        manager_reply(m, handeye_REPLY_ACCEPTED,
                      "train: " + std::to_string(job.iterations) + " iterations started on " +
                          std::to_string(started.value().size()) + " network(s)",
                      false);
        training_.push_back({c, m.sender, started.value(), "", refused});
        break;
      }
      case handeye_CMD_TRAIN_CANCEL: {
        const auto cancelled = daemon_.cancel_training(c.name);
        std::string names;
        if (cancelled) {
          for (const std::string& n : cancelled.value()) names += (names.empty() ? "" : ", ") + n;
        }
        if (!m.reply) {
          // A stop's part: what training it ended goes into the stop's reply.
          Note part;
          part.kind = Note::Kind::stop_training;
          part.reply = dds_detail::reply_for(c, handeye_REPLY_DONE,
                                             names.empty() ? "" : "cancelled training on " + names);
          part.sender = m.sender;
          post_from_manager(part);
          break;
        }
        if (!cancelled) {
          reply(handeye_REPLY_FAILED, "train cancel: " + cancelled.error());
        } else {
          reply(handeye_REPLY_DONE, names.empty() ? "train cancel: no training run is going on"
                                                  : "train cancel: cancelled on " + names);
        }
        break;
      }
      case handeye_CMD_LOAD: {
        auto r = daemon_.load_networks(c.name, c.value);
        reply(r ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
              "load: " + (r ? r.value() : r.error()));
        break;
      }
      case handeye_CMD_SAVE: {
        auto r = daemon_.save_networks(c.name, c.value);
        reply(r ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
              "save: " + (r ? r.value() : r.error()));
        break;
      }
      case handeye_CMD_SET_LEARNER:
      case handeye_CMD_RELOAD: {
        const Result r = c.kind == handeye_CMD_RELOAD ? daemon_.reload(c.name)
                                                      : daemon_.set_learner(c.name, c.value);
        // The components changed: the latched status says so.
        {
          const std::lock_guard<std::mutex> lock(components_mutex_);
          components_ = daemon_.components_summary();
        }
        status_by_manager_.fetch_add(1, std::memory_order_release);
        if (c.kind == handeye_CMD_RELOAD) {
          reply(r ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
                r ? std::string("reload: ") + c.name + " reloaded" : "reload: " + r.message());
        } else {
          reply(r ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
                r ? std::string("learner set: ") + c.name + " learns with " + c.value +
                        " (default parameters), from an empty model; train learns the stored "
                        "samples"
                  : "learner set: " + r.message());
        }
        break;
      }
      case handeye_CMD_CLEAR_OBSTACLES: {
        take_contacts();  // those that came before the clear go with it
        const std::size_t n = obstacles_.estimates().size();
        obstacles_.clear();
        serve_obstacles(false);
        log::info("obstacles: cleared ", n, " estimate(s), by ", c.client);
        reply(obstacles_dirty_file_ ? handeye_REPLY_FAILED : handeye_REPLY_DONE,
              obstacles_dirty_file_ ? "obstacles clear: cleared, but the map's file could not be written (the journal says why)"
                                    : "obstacles clear: " + std::to_string(n) + " estimate(s) cleared");
        break;
      }
      default:
        reply(handeye_REPLY_FAILED, "not a manager command");
        break;
    }
  }
}

void DdsBridge::serve_training() {
  for (const Daemon::TrainingOutcome& o : daemon_.finished_training()) {
    for (auto it = training_.begin(); it != training_.end();) {
      auto& names = it->waiting;
      const auto n = std::find(names.begin(), names.end(), o.network);
      if (n == names.end()) {
        ++it;
        continue;
      }
      names.erase(n);
      (o.ok ? it->done : it->failed) += o.network + ": " + o.message + "; ";
      const ManagerCommand m{it->cmd, it->sender, true};
      if (names.empty()) {
        manager_reply(m, it->failed.empty() ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
                      "train: " + (it->failed.empty() ? it->done : it->failed), true);
        it = training_.erase(it);
      } else {
        manager_reply(m, handeye_REPLY_ACCEPTED, "train: " + it->done, false);
        ++it;
      }
    }
  }
}

void DdsBridge::take_contacts() {
  // The obstacle events' contacts, from the bridge thread: each joins the
  // nearest estimate or starts one (obstacle_map.hpp).
  Contact c;
  while (contacts_.try_pop(c)) {
    const int i = obstacles_.add_segment(c.a, c.b, c.stamp_ns, c.kind);
    if (i < 0) continue;
    const ObstacleEstimate& o = obstacles_.estimates()[static_cast<std::size_t>(i)];
    const bool segment = c.a != c.b;
    const std::string at = log::cat("(", c.a[0], ", ", c.a[1], ", ", c.a[2], ")");
    const std::string where =
        segment ? log::cat(" along ", at, "-(", c.b[0], ", ", c.b[1], ", ", c.b[2], ")") : " at " + at;
    log::info("obstacles: a ", c.kind, where, " m: estimate ", i + 1, " of ",
              obstacles_.estimates().size(), ", ", o.contacts, " contact(s), radius ", o.radius, " m");
  }
}

void DdsBridge::load_obstacles() {
  // Manager thread, at start. A file that does not parse is kept aside
  // (never overwritten) and the map starts empty.
  if (options_.state_dir.empty()) return;
  const std::string path = options_.state_dir + "/obstacles";
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return;
  ObstacleMap read;
  if (const Result r = read_obstacles(path, read); !r) {
    const std::string aside = path + ".bad";
    std::filesystem::rename(path, aside, ec);
    log::error("obstacles: ", r.message(), "; the map starts empty",
               ec ? " (and the file could not be moved aside: " + ec.message() + ")"
                  : " (the file is kept as " + aside + ")");
    return;
  }
  obstacles_.assign(read.estimates());
  obstacles_saved_ = obstacles_.revision();
  log::info("obstacles: ", obstacles_.estimates().size(), " estimate(s) from ", path);
}

void DdsBridge::serve_obstacles(bool force) {
  // Manager thread: the map's file and topic follow its changes.
  handeye_Obstacles out{};
  std::string text;
  std::uint64_t revision = 0;
  ControlLoop* loop = daemon_.loop();
  {
    revision = obstacles_.revision();
    const bool retry = obstacles_dirty_file_ && std::chrono::steady_clock::now() >= next_obstacles_try_;
    const bool to_loop = loop != nullptr && (loop != obstacles_loop_ || revision != obstacles_in_loop_);
    if (!force && revision == obstacles_saved_ && revision == obstacles_published_ && !retry && !to_loop)
      return;
    if (to_loop) {
      // The behaviours' copy (reach plans around it), from the next cycle.
      ObstacleSet set;
      set.revision = revision;
      for (const ObstacleEstimate& e : obstacles_.estimates()) {
        if (set.count >= ObstacleSet::kMax) break;
        ObstacleSet::Capsule& c = set.items[set.count++];
        for (int k = 0; k < 3; ++k) {
          c.a[k] = e.a[static_cast<std::size_t>(k)];
          c.b[k] = e.b[static_cast<std::size_t>(k)];
        }
        c.radius = e.radius;
      }
      loop->set_obstacles(set);
      obstacles_loop_ = loop;
      obstacles_in_loop_ = revision;
    }
    if (revision != obstacles_saved_ || retry) text = format_obstacles(obstacles_);
    out.revision = revision;
    const auto& es = obstacles_.estimates();
    out.count = static_cast<std::uint32_t>(std::min<std::size_t>(es.size(), kCount<decltype(out.items)>));
    for (std::uint32_t i = 0; i < out.count; ++i) {
      const ObstacleEstimate& e = es[i];
      handeye_ObstacleEstimate& o = out.items[i];
      ddsmodel::copy(o.kind, e.kind);
      o.contacts = e.contacts;
      for (int k = 0; k < 3; ++k) {
        o.a[k] = e.a[static_cast<std::size_t>(k)];
        o.b[k] = e.b[static_cast<std::size_t>(k)];
      }
      o.radius = e.radius;
      o.first_ns = e.first_ns;
      o.last_ns = e.last_ns;
    }
  }
  if (!text.empty() && !options_.state_dir.empty()) {
    const std::string path = options_.state_dir + "/obstacles";
    if (const Result r = write_file_atomically(path, text); !r) {
      if (!obstacles_dirty_file_) log::error("obstacles: ", path, ": ", r.message(), "; tried again each second");
      obstacles_dirty_file_ = true;
      next_obstacles_try_ = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    } else {
      obstacles_dirty_file_ = false;
    }
  }
  obstacles_saved_ = revision;
  if (force || revision != obstacles_published_) {
    if (e_->obstacles_writer > 0) (void)dds_write(e_->obstacles_writer, &out);
    obstacles_published_ = revision;
  }
}

void DdsBridge::write_learners() {
  const auto now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now().time_since_epoch())
                          .count();
  for (const std::string& name : daemon_.network_names()) {
    handeye_LearnerStatus out{};
    ddsmodel::copy(out.network, name);
    if (ManagedComponent* mc = daemon_.component(name)) {
      ddsmodel::copy(out.plugin, mc->spec().plugin);
    }
    out.stamp_ns = now_ns;
    if (Trainer* t = daemon_.trainer(name)) {
      out.active = true;
      const TrainerCounters c = t->counters();
      out.trained = c.updated;
      out.dropped = c.dropped;
      out.recent_error = t->recent_error();
      out.stored = t->stored();
      out.training_progress = t->training_progress();
      if (const auto map = t->latest()) {
        const LearnerStats st = map->stats();
        out.samples = st.samples;
        out.outputs = static_cast<std::uint32_t>(
            std::min<std::size_t>(st.local_models.size(), std::size(out.local_models)));
        for (std::uint32_t i = 0; i < out.outputs; ++i) out.local_models[i] =
            static_cast<std::uint32_t>(st.local_models[i]);
      }
    }
    (void)dds_write(e_->learners_writer, &out);
  }
}

void DdsBridge::write_executive() {
  const Executive& x = daemon_.executive();
  handeye_ExecutiveStats out{};
  out.cycles = x.cycles();
  out.overruns = x.overruns();
  out.missed_deadlines = x.missed_deadlines();
  out.period_us = static_cast<double>(x.period_ns()) / 1e3;
  auto three = [](const Histogram& h, double (&dst)[3]) {
    const LatencySummary s = h.summary();
    dst[0] = s.p50_us;
    dst[1] = s.p99_us;
    dst[2] = s.max_us;
  };
  three(x.period_seen(), out.period_seen_us);
  three(x.wake_latency(), out.wake_latency_us);
  three(x.cycle_time(), out.cycle_us);
  out.count = static_cast<std::uint32_t>(std::min<std::size_t>(x.task_count(), std::size(out.tasks)));
  for (std::uint32_t i = 0; i < out.count; ++i) {
    ddsmodel::copy(out.tasks[i].name, x.task_name(i));
    out.tasks[i].every = x.task_every(i);
    out.tasks[i].runs = x.task_runs(i);
    three(x.task_exec_time(i), out.tasks[i].exec_us);
  }
  (void)dds_write(e_->executive_writer, &out);
}

}  // namespace handeye
