// The state publisher: a thread of its own, so that the joint states keep
// their rate whatever the commands do (a flood of them is handled on other
// threads). It writes the joint states at dds.joint_rate_hz, the percepts as
// they come, the behaviours at 10 Hz, the camera's images while a reader is
// matched, and the latched status when the handler (an e-stop) or the
// manager (the components changed) asks for it.
#include <dds/dds.h>
#include <pthread.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <iterator>
#include <type_traits>

#include "control_loop.hpp"
#include "daemon.hpp"
#include "dds_bridge.hpp"
#include "dds_bridge_internal.hpp"
#include "handeye.h"
#include "handeye_dds.hpp"
#include "log.hpp"

namespace handeye {

namespace {

template <typename A>
constexpr std::size_t kCount = std::extent_v<A>;
static_assert(JointSnapshot::kMax == kCount<decltype(handeye_JointStates::position)>);
static_assert(BehaviourReport::kMax == kCount<decltype(handeye_BehaviourStatus::entries)>);
static_assert(sizeof(BehaviourReport::Entry::name) == sizeof(handeye_BehaviourEntry::name));
static_assert(sizeof(BehaviourReport::Entry::phase) == sizeof(handeye_BehaviourEntry::phase));
static_assert(PerceptSet::kMax == static_cast<int>(kCount<decltype(handeye_Percepts::items)>));

}  // namespace

void DdsBridge::run_state() {
  pthread_setname_np(pthread_self(), "handeye-state");
  // Absolute deadlines (CLOCK_MONOTONIC): the joint states' period does not
  // drift with the work between them; after a stall it starts again from
  // now rather than in a burst.
  using clock = std::chrono::steady_clock;
  const auto joint_period =
      options_.joint_rate_hz > 0
          ? std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / options_.joint_rate_hz))
          : std::chrono::nanoseconds(10'000'000);
  auto next = clock::now();
  auto next_behaviours = clock::now();
  std::uint64_t handler_seen = 0, manager_seen = 0;
  while (running_.load(std::memory_order_acquire)) {
    next += joint_period;
    const auto now = clock::now();
    if (next < now) next = now + joint_period;  // no bursts after a stall
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(next.time_since_epoch()).count();
    const timespec at{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr) == EINTR) {
    }
    if (!running_.load(std::memory_order_acquire)) break;
    if (options_.joint_rate_hz > 0) write_joints();
    // The latched status, when asked for.
    const std::uint64_t h = status_by_handler_.load(std::memory_order_acquire),
                        m = status_by_manager_.load(std::memory_order_acquire);
    if (h != handler_seen || m != manager_seen) {
      handler_seen = h;
      manager_seen = m;
      try {
        (void)write_status("running");
      } catch (...) {
      }
    }
    write_percepts();
    try {
      write_camera();
    } catch (...) {
    }
    if (clock::now() >= next_behaviours) {
      next_behaviours = clock::now() + std::chrono::milliseconds(100);
      write_behaviours();
    }
  }
}

dds_return_t DdsBridge::write_status(const char* state) {
  handeye_DaemonStatus st{};
  st.data_model_version = handeye_CURRENT_DATA_MODEL;
  ddsmodel::copy(st.version, HANDEYE_VERSION);
  ddsmodel::copy(st.state, state);
  {
    const std::lock_guard<std::mutex> lock(components_mutex_);
    ddsmodel::copy(st.components, components_);
  }
  ddsmodel::copy(st.config_digest, digest_);
  ddsmodel::copy(st.state_dir, options_.state_dir);
  st.started_ns = started_ns_;
  ControlLoop* loop = daemon_.loop();
  st.estopped = loop != nullptr && loop->estopped();
  if (loop != nullptr) {
    const auto& joints = loop->layout().joints();
    st.joint_count = static_cast<std::uint32_t>(std::min<std::size_t>(joints.size(), 16));
    for (std::uint32_t i = 0; i < st.joint_count; ++i) {
      ddsmodel::copy(st.joint_names[i], joints[i].name);
      st.joint_min[i] = joints[i].min_position;
      st.joint_max[i] = joints[i].max_position;
    }
  }
  return dds_write(e_->status_writer, &st);
}

void DdsBridge::write_joints() {
  ControlLoop* loop = daemon_.loop();
  JointSnapshot snap;
  if (loop == nullptr || !loop->joint_states().try_read(snap)) return;
  handeye_JointStates js{};
  js.cycle = snap.cycle;
  js.stamp_ns = snap.stamp_ns;
  js.count = std::min<std::uint32_t>(snap.count, std::size(js.position));
  for (std::uint32_t j = 0; j < js.count; ++j) {
    js.position[j] = snap.position[j];
    js.velocity[j] = snap.velocity[j];
    js.command[j] = snap.command[j];
  }
  js.estopped = snap.estopped;
  (void)dds_write(e_->joints_writer, &js);
}

void DdsBridge::write_behaviours() {
  ControlLoop* loop = daemon_.loop();
  BehaviourReport r;
  if (loop == nullptr || !loop->behaviour_report().try_read(r)) return;
  handeye_BehaviourStatus out{};
  out.cycle = r.cycle;
  out.count = std::min<std::uint32_t>(r.count, std::size(out.entries));
  for (std::uint32_t i = 0; i < out.count; ++i) {
    const BehaviourReport::Entry& e = r.entries[i];
    handeye_BehaviourEntry& o = out.entries[i];
    ddsmodel::copy(o.name, std::string(e.name));
    ddsmodel::copy(o.phase, std::string(e.phase));
    o.enabled = e.enabled;
    o.busy = e.busy;
    o.reflex = e.reflex;
    o.suspended = e.suspended;
    o.progress = e.progress;
  }
  (void)dds_write(e_->behaviours_writer, &out);
}

void DdsBridge::write_percepts() {
  ControlLoop* loop = daemon_.loop();
  PerceptSet p;
  if (loop == nullptr || !loop->percepts_out().try_read(p)) return;
  handeye_Percepts out{};
  out.frame = p.sequence;
  out.stamp_ns = p.stamp_ns;
  out.head[0] = p.head_pan;
  out.head[1] = p.head_tilt;
  out.count = static_cast<std::uint32_t>(std::clamp(p.count, 0, PerceptSet::kMax));
  out.fixated = -1;
  for (std::uint32_t i = 0; i < out.count; ++i) {
    const Percept& s = p.items[i];
    handeye_Percept& o = out.items[i];
    o.u = s.u;
    o.v = s.v;
    o.size_px = s.size_px;
    o.colour = s.colour;
    o.area = static_cast<handeye_RetinaArea>(static_cast<int>(s.area));
    o.cell = s.cell;
    o.saccade[0] = s.saccade_pan;
    o.saccade[1] = s.saccade_tilt;
    o.has_position = s.has_position;
    for (int k = 0; k < 3; ++k) {
      o.position[k] = s.position[k];
      o.position_root[k] = s.position_root[k];
    }
    o.size_m = s.size_m;
    if (s.area == RetinaArea::central && out.fixated < 0) out.fixated = static_cast<std::int32_t>(i);
  }
  if (out.count > 0) {
    out.saccade[0] = p.items[0].saccade_pan;
    out.saccade[1] = p.items[0].saccade_tilt;
  }
  out.hand_found = p.hand.found;
  out.hand[0] = p.hand.u;
  out.hand[1] = p.hand.v;
  (void)dds_write(e_->percepts_writer, &out);
}

void DdsBridge::write_camera() {
  if (e_->camera_writer <= 0 || options_.image_rate_hz <= 0) return;
  const auto now = std::chrono::steady_clock::now();
  if (now >= next_camera_check_) {
    // Drawn only while someone looks: a matched reader.
    next_camera_check_ = now + std::chrono::milliseconds(200);
    dds_publication_matched_status_t st{};
    const bool wanted = dds_get_publication_matched_status(e_->camera_writer, &st) == DDS_RETCODE_OK &&
                        st.current_count > 0;
    if (wanted != image_wanted_) {
      image_wanted_ = wanted;
      daemon_.images().want(wanted ? 1.0 / options_.image_rate_hz : 0.0, options_.image_quality);
    }
  }
  if (!image_wanted_ || !daemon_.images().take(image_, image_.sequence)) return;
  handeye_CameraImage out{};
  out.frame = image_.frame;
  out.stamp_ns = image_.stamp_ns;
  out.head[0] = image_.head_pan;
  out.head[1] = image_.head_tilt;
  out.width = static_cast<std::uint32_t>(image_.width);
  out.height = static_cast<std::uint32_t>(image_.height);
  ddsmodel::copy(out.encoding, "jpeg");
  out.draw_us = image_.draw_us;
  for (int i = 0; i < 12; ++i) out.camera_in_root[i] = image_.camera_in_root[static_cast<std::size_t>(i)];
  for (int i = 0; i < 4; ++i) out.intrinsics[i] = image_.intrinsics[static_cast<std::size_t>(i)];
  if (image_.jpeg.size() > 4194304) return;  // beyond the IDL's bound: never at 1024 x 768
  out.data._buffer = image_.jpeg.data();
  out.data._length = static_cast<std::uint32_t>(image_.jpeg.size());
  out.data._maximum = out.data._length;
  out.data._release = false;
  (void)dds_write(e_->camera_writer, &out);
}

}  // namespace handeye
