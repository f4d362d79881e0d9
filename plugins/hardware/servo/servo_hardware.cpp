#include "servo_hardware.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace handeye::servo {
namespace {

std::int64_t monotonic_ns() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

// The first bytes of a reply, for an error message: "3 bytes: 96 ff 00".
std::string hex_bytes(const std::string& b) {
  static const char* d = "0123456789abcdef";
  std::string s = std::to_string(b.size()) + " bytes:";
  for (std::size_t i = 0; i < b.size() && i < 16; ++i) {
    const auto c = static_cast<unsigned char>(b[i]);
    s += ' ';
    s += d[c >> 4];
    s += d[c & 15];
  }
  return s;
}

}  // namespace

ServoHardware::~ServoHardware() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

Result ServoHardware::check_params(Params& p) {
  const ServoConfig c = read_servo_config(family_, p);
  if (Result r = p.finish(); !r) return r;
  if (c.joints.size() > kMaxJoints) {
    return Result::failure("at most " + std::to_string(kMaxJoints) + " joints on one controller");
  }
  return Result::success();
}

Result ServoHardware::on_configure(Params& p) {
  config_ = read_servo_config(family_, p);
  if (Result r = p.finish(); !r) return r;
  if (config_.joints.size() > kMaxJoints) {
    return Result::failure("at most " + std::to_string(kMaxJoints) + " joints on one controller");
  }
  protocol_ = make_protocol(config_);
  joints_.clear();
  channels_.clear();
  for (const JointCalibration& j : config_.joints) {
    joints_.push_back({j.name, j.min_rad(), j.max_rad(), j.speed_limit, j.role});
    channels_.push_back(j.channel);
  }
  stale_ns_ = static_cast<std::int64_t>(config_.stale_s * 1e9);
  tx_.reserve(512);
  rx_.reserve(512);
  // The port, and the controller's identity: a configuration error names
  // the port and what it found, and the rest of the daemon runs on.
  if (Result r = port_.open(config_.device, config_.baud); !r) return r;
  tx_.clear();
  protocol_->identity_query(tx_);
  const std::size_t size = protocol_->identity_reply_size();
  IoStatus st = port_.write_all(tx_, config_.timeout_ms);
  if (st == IoStatus::ok) {
    st = size == 0 ? port_.read_until('\r', 64, rx_, config_.timeout_ms)
                   : port_.read_exact(size, rx_, config_.timeout_ms);
  }
  if (st != IoStatus::ok) {
    const std::string why = port_.last_error();
    port_.close();
    return Result::failure(why + ": no answer to the identity query (is it " +
                           (family_ == Family::ssc32 ? "an SSC-32" : "a Maestro") + " at " +
                           std::to_string(config_.baud) + " baud?)");
  }
  identity_ = protocol_->describe_identity(rx_);
  // The joints as they stand, so the first cycle commands where they are.
  last_ = {};
  if (const FaultCode f = exchange(nullptr, last_); f != FaultCode::none) {
    const std::string why = f == FaultCode::bad_reply ? exchange_error_ : port_.last_error();
    port_.close();
    return Result::failure(why);
  }
  // The controller's own speed limits (Maestro), so a servo never outruns
  // the joint's speed_limit even between two device cycles.
  tx_.clear();
  for (const JointCalibration& j : config_.joints) protocol_->set_speed(j.channel, j.speed_us_s(), tx_);
  if (!tx_.empty() && port_.write_all(tx_, config_.timeout_ms) != IoStatus::ok) {
    const std::string why = port_.last_error();
    port_.close();
    return Result::failure(why);
  }
  return Result::success();
}

Result ServoHardware::on_activate() {
  if (!port_.is_open()) return Result::failure(config_.device + ": not open");
  running_.store(false, std::memory_order_release);
  if (thread_.joinable()) thread_.join();  // one that ended on a fault
  fault_.store(0, std::memory_order_relaxed);
  fault_text_.clear();
  consecutive_timeouts_ = 0;
  sent_any_ = false;
  // A fresh reading before the RT side sees the component.
  Reading r{};
  if (const FaultCode f = exchange(nullptr, r); f != FaultCode::none) {
    return Result::failure(f == FaultCode::bad_reply ? exchange_error_ : port_.last_error());
  }
  last_ = r;
  readings_.write(r);
  rt_targets_ = {};
  rt_targets_.count = static_cast<std::uint32_t>(config_.joints.size());
  for (std::size_t i = 0; i < config_.joints.size(); ++i) {
    rt_targets_.pw[i] = config_.joints[i].to_pw(r.position[i]);
  }
  running_.store(true, std::memory_order_release);
  thread_ = std::thread([this] { device_loop(); });
  return Result::success();
}

Result ServoHardware::on_deactivate() {
  running_.store(false, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  return Result::success();
}

Result ServoHardware::on_cleanup() {
  running_.store(false, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  port_.close();
  return Result::success();
}

// ---- RT side ----------------------------------------------------------------

ReturnType ServoHardware::read(const CycleContext& ctx, std::span<JointState> state) noexcept {
  if (fault_.load(std::memory_order_acquire) != 0) return ReturnType::error;
  const Reading& r = readings_.read();
  if (ctx.now_ns - r.stamp_ns > stale_ns_) {
    int none = 0;
    (void)fault_.compare_exchange_strong(none, static_cast<int>(FaultCode::stale),
                                         std::memory_order_acq_rel);
    return ReturnType::error;
  }
  const std::size_t n = std::min<std::size_t>(state.size(), r.count);
  for (std::size_t i = 0; i < n; ++i) {
    state[i].position = r.position[i];
    state[i].velocity = r.velocity[i];
  }
  touch_.contact = r.touch;
  touch_.point_known = false;
  touch_.stamp_ns = r.stamp_ns;
  return ReturnType::ok;
}

ReturnType ServoHardware::write(const CycleContext&, std::span<const double> target) noexcept {
  if (fault_.load(std::memory_order_acquire) != 0) return ReturnType::error;
  std::uint64_t clamps = 0;
  const std::size_t n = std::min<std::size_t>(target.size(), config_.joints.size());
  for (std::size_t i = 0; i < n; ++i) {
    const JointCalibration& j = config_.joints[i];
    double pw = j.to_pw(target[i]);
    if (!(pw == pw)) pw = rt_targets_.pw[i];  // NaN: hold
    // Never outside [min_pw, max_pw], whatever the limiter let through.
    const double held = std::clamp(pw, j.min_pw, j.max_pw);
    if (held != pw) ++clamps;
    rt_targets_.pw[i] = held;
  }
  rt_targets_.gripper_closed = gripper_closed_;
  targets_.write(rt_targets_);
  if (clamps != 0) clamps_.fetch_add(clamps, std::memory_order_relaxed);
  return ReturnType::ok;
}

// ---- Device thread ------------------------------------------------------------

ServoHardware::FaultCode ServoHardware::fault_of(IoStatus status) noexcept {
  switch (status) {
    case IoStatus::ok: return FaultCode::none;
    case IoStatus::timeout: return FaultCode::timeout;
    case IoStatus::gone: return FaultCode::gone;
    case IoStatus::error: break;
  }
  return FaultCode::io;
}

ServoHardware::FaultCode ServoHardware::exchange(const Targets* move, Reading& out) {
  tx_.clear();
  if (move != nullptr) {
    ChannelTarget group[kMaxJoints + 1];
    std::size_t g = 0;
    for (std::size_t i = 0; i < config_.joints.size() && i < move->count; ++i) {
      const JointCalibration& j = config_.joints[i];
      // Held again here: nothing outside [min_pw, max_pw] reaches the wire.
      const double pw = std::clamp(move->pw[i], j.min_pw, j.max_pw);
      group[g++] = {j.channel, pw * j.us_per_unit,
                    family_ == Family::ssc32 ? j.speed_us_s() : 0.0};
    }
    if (config_.has_gripper) {
      const double pw = move->gripper_closed ? config_.gripper_closed_pw : config_.gripper_open_pw;
      group[g++] = {config_.gripper_channel, pw * config_.gripper_us_per_unit, 0.0};
    }
    protocol_->group_move({group, g}, tx_);
  }
  protocol_->position_query(channels_, tx_);
  if (IoStatus st = port_.write_all(tx_, config_.timeout_ms); st != IoStatus::ok) {
    return fault_of(st);
  }
  const IoStatus st = port_.read_exact(protocol_->position_reply_size(channels_.size()), rx_,
                                       config_.timeout_ms);
  if (st != IoStatus::ok) {
    return fault_of(st);
  }
  double us[kMaxJoints];
  if (!protocol_->decode_positions(rx_, {us, channels_.size()})) {
    exchange_error_ = config_.device + ": a malformed reply to the position query (" + hex_bytes(rx_) + ")";
    return FaultCode::bad_reply;
  }
  const std::int64_t now = monotonic_ns();
  out.count = static_cast<std::uint32_t>(channels_.size());
  for (std::size_t i = 0; i < channels_.size(); ++i) {
    const JointCalibration& j = config_.joints[i];
    // Pulses off reads 0: the joint's last known position stands.
    out.position[i] = us[i] == 0 ? last_.position[i] : j.to_rad(us[i] / j.us_per_unit);
    const double dt = last_.stamp_ns > 0 ? static_cast<double>(now - last_.stamp_ns) * 1e-9 : 0;
    out.velocity[i] = dt > 0 ? (out.position[i] - last_.position[i]) / dt : 0.0;
  }
  out.touch = false;
  if (config_.has_touch) {
    tx_.clear();
    protocol_->input_query(config_.touch_input, tx_);
    IoStatus s = port_.write_all(tx_, config_.timeout_ms);
    if (s == IoStatus::ok) s = port_.read_exact(protocol_->input_reply_size(), rx_, config_.timeout_ms);
    if (s != IoStatus::ok) {
      return fault_of(s);
    }
    double v = 0;
    if (!protocol_->decode_input(rx_, v)) {
      exchange_error_ = config_.device + ": a malformed reply to the touch input's query" +
                        (family_ == Family::maestro ? " (is its channel configured as an input?)" : "");
      return FaultCode::bad_reply;
    }
    out.touch = (v >= config_.touch_threshold) != config_.touch_invert;
  }
  out.stamp_ns = now;
  return FaultCode::none;
}

void ServoHardware::set_fault(FaultCode code, const std::string& text) {
  fault_text_ = text;
  int none = 0;
  (void)fault_.compare_exchange_strong(none, static_cast<int>(code), std::memory_order_acq_rel);
}

void ServoHardware::pulses_off() {
  tx_.clear();
  ChannelTarget off[kMaxJoints + 1];
  std::size_t g = 0;
  for (const JointCalibration& j : config_.joints) off[g++] = {j.channel, 0.0, 0.0};
  if (config_.has_gripper) off[g++] = {config_.gripper_channel, 0.0, 0.0};
  protocol_->group_move({off, g}, tx_);
  (void)port_.write_all(tx_, config_.timeout_ms);
}

void ServoHardware::device_loop() {
  const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / config_.rate_hz));
  auto next = std::chrono::steady_clock::now();
  while (running_.load(std::memory_order_acquire)) {
    if (fault_.load(std::memory_order_acquire) != 0) break;  // the RT side saw it stale
    Targets t;
    const bool fresh = targets_.try_read(t);
    bool move = false;
    if (fresh) {
      move = !sent_any_ || t.gripper_closed != sent_.gripper_closed;
      for (std::size_t i = 0; i < t.count && !move; ++i) move = t.pw[i] != sent_.pw[i];
    }
    Reading r{};
    const FaultCode f = exchange(move ? &t : nullptr, r);
    if (f == FaultCode::none) {
      if (move) {
        sent_ = t;
        sent_any_ = true;
      }
      consecutive_timeouts_ = 0;
      last_ = r;
      readings_.write(r);
      exchanges_.fetch_add(1, std::memory_order_relaxed);
    } else if (f == FaultCode::timeout || f == FaultCode::bad_reply) {
      (f == FaultCode::timeout ? timeouts_ : bad_replies_).fetch_add(1, std::memory_order_relaxed);
      // A late or garbled reply may still be arriving: let it, then drop
      // it, so that the next reply is not read out of step (a late touch
      // input's '0' read as a position).
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min(50, config_.timeout_ms / 2 + 1)));
      port_.drain_input();
      if (++consecutive_timeouts_ >= config_.max_timeouts) {
        set_fault(f, config_.device + ": " + std::to_string(consecutive_timeouts_) +
                         (f == FaultCode::timeout ? " replies in a row did not come in time ("
                                                  : " replies in a row were malformed (") +
                         (f == FaultCode::timeout ? port_.last_error() : exchange_error_) + ")");
        break;
      }
    } else {
      set_fault(f, port_.last_error().empty() ? config_.device + ": I/O error" : port_.last_error());
      break;
    }
    next += period;
    const auto now = std::chrono::steady_clock::now();
    if (next < now) next = now;  // late: no burst to catch up
    std::this_thread::sleep_until(next);
  }
  if (fault_.load(std::memory_order_acquire) != 0 && config_.pulses_off_on_fault) pulses_off();
}

std::string ServoHardware::fault() const {
  switch (static_cast<FaultCode>(fault_.load(std::memory_order_acquire))) {
    case FaultCode::none: return {};
    case FaultCode::stale:
      return config_.device + ": no reading for over " + std::to_string(config_.stale_s) +
             " s (the device thread is stuck)";
    default: break;
  }
  return fault_text_;
}

Hardware::Counters ServoHardware::counters() const noexcept {
  Counters c;
  c.clamps = clamps_.load(std::memory_order_relaxed);
  c.exchanges = exchanges_.load(std::memory_order_relaxed);
  c.timeouts = timeouts_.load(std::memory_order_relaxed);
  c.bad_replies = bad_replies_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace handeye::servo
