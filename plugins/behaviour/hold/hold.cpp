// hold: takes `move` goals (handeye move J2=0.3 ...): a minimum-jerk move of
// the named joints from their targets at a safe speed, done when they arrive,
// after which they stay there (the loop keeps every joint at its last target;
// idle, hold writes none): the way a person commissioning a robot moves one
// joint. A move replaces the one under way, which ends "preempted by ...".
//
// params:
//   joints: [names]      the joints to hold (default: every joint)
//   move_speed: rad/s    a move's peak speed (0.5; never above a joint's
//                        own limit)
//   arrive_tolerance: rad  how close a moved joint must come (0.02)
//   settle_s: s          how long after the trajectory it may take to
//                        arrive before the move fails (2; a goal's
//                        timeout_s replaces the whole move's time)
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string_view>
#include <string>
#include <vector>

#include "handeye/plugin.hpp"

namespace {

using handeye::EventKind;

class Hold final : public handeye::Behaviour {
 public:
  handeye::Result on_configure(handeye::Params& p) override {
    names_ = p.strings("joints", {});
    move_speed_ = p.number("move_speed", 0.5, 1e-3, 10.0);
    arrive_tolerance_ = p.number("arrive_tolerance", 0.02, 1e-5, 1.0);
    settle_s_ = p.number("settle_s", 2.0, 0.0, 600.0);
    return p.finish();
  }

  handeye::Result bind(const handeye::JointLayout& layout) override {
    index_.clear();
    if (names_.empty()) {
      for (std::size_t i = 0; i < layout.size(); ++i) index_.push_back(i);
    }
    for (const std::string& n : names_) {
      auto i = layout.index_of(n);
      if (!i) return handeye::Result::failure("joints: no joint named '" + n + "'");
      index_.push_back(*i);
    }
    owned_.assign(layout.size(), false);
    for (std::size_t i : index_) owned_[i] = true;
    max_velocity_.clear();
    names_of_.clear();
    for (const auto& j : layout.joints()) {
      max_velocity_.push_back(j.max_velocity);
      names_of_.push_back(j.name);
    }
    return handeye::Result::success();
  }

  handeye::Result attach(handeye::BehaviourHost& host) override {
    host_ = &host;
    return handeye::Result::success();
  }

  bool accepts(handeye::GoalKind kind) const noexcept override {
    return kind == handeye::GoalKind::move;
  }

  const char* on_goal(const handeye::Goal& g) noexcept override {
    if (g.kind != handeye::GoalKind::move || g.joint_count == 0) return "not a move";
    for (std::uint32_t k = 0; k < g.joint_count; ++k) {
      if (g.joint[k] >= owned_.size() || !owned_[g.joint[k]]) return "a joint it does not hold";
    }
    // A move replaces the one under way (a person jogging joints expects
    // the newest to win), which ends first, saying by whom.
    if (moving_) preempted_by(g);
    goal_ = g;
    elapsed_s_ = 0;
    duration_s_ = 1;
    start_ = true;  // from where the joints' targets are, at the next update
    moving_ = true;
    return nullptr;
  }

  void cancel(const char* why) noexcept override {
    if (!moving_) return;
    // Holds where the move had got to.
    finish(EventKind::goal_failed, why);
  }

  handeye::BehaviourStatus status() const noexcept override {
    if (!moving_) return {false, "holding", 0.0};
    return {true, "moving", std::min(1.0, elapsed_s_ / duration_s_)};
  }

  void reseed(std::span<const handeye::JointState>) noexcept override {
    if (moving_) finish(EventKind::goal_failed, "interrupted (suspended or reactivated)");
  }

  handeye::ReturnType update(const handeye::CycleContext& ctx,
                             std::span<const handeye::JointState> measured,
                             std::span<double> target) noexcept override {
    if (moving_ && start_) {
      // Minimum jerk peaks at 1.875 x the mean speed: the slowest joint
      // sets the time so that none exceeds its safe speed.
      start_ = false;
      double duration = 0.2;
      for (std::uint32_t k = 0; k < goal_.joint_count; ++k) {
        const std::size_t j = goal_.joint[k];
        from_[k] = target[j];
        const double speed = std::min(move_speed_, max_velocity_[j]);
        duration = std::max(duration, 1.875 * std::abs(goal_.position[k] - from_[k]) / speed);
      }
      duration_s_ = duration;
      deadline_s_ = goal_.timeout_s > 0 ? goal_.timeout_s : duration + settle_s_;
    }
    if (moving_) {
      elapsed_s_ += static_cast<double>(ctx.period_ns) * 1e-9;
      const double tau = std::min(1.0, elapsed_s_ / duration_s_);
      const double s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
      bool arrived = tau >= 1.0;
      double worst = 0;
      std::uint32_t worst_k = 0;
      for (std::uint32_t k = 0; k < goal_.joint_count; ++k) {
        const std::size_t j = goal_.joint[k];
        target[j] = from_[k] + s * (goal_.position[k] - from_[k]);
        const double off = std::abs(measured[j].position - goal_.position[k]);
        if (off > worst) {
          worst = off;
          worst_k = k;
        }
      }
      arrived = arrived && worst <= arrive_tolerance_;
      if (arrived) {
        finish(EventKind::goal_done, "arrived");
      } else if (elapsed_s_ > deadline_s_) {
        handeye::Event e;
        e.kind = EventKind::goal_failed;
        e.ticket = goal_.ticket;
        e.set_text("move: ");
        e.add_text(names_of_[goal_.joint[worst_k]]);
        e.add_text(" did not arrive in time (");
        append_number(e, worst);
        e.add_text(" rad off)");
        moving_ = false;
        if (host_ != nullptr) (void)host_->emit(e);
      }
    }
    // Idle, it writes nothing: the loop keeps every joint at its last target
    // (the measured one after an activation), so hold sits beside behaviours
    // that move the arm without pulling it back where it was.
    return handeye::ReturnType::ok;
  }

 private:
  void finish(EventKind kind, const char* why) noexcept {
    moving_ = false;
    if (host_ == nullptr) return;
    handeye::Event e;
    e.kind = kind;
    e.ticket = goal_.ticket;
    e.set_text("move: ");
    e.add_text(why);
    e.value = 1.0;
    (void)host_->emit(e);
  }
  void preempted_by(const handeye::Goal& g) noexcept {
    moving_ = false;
    if (host_ == nullptr) return;
    handeye::Event e;
    e.kind = EventKind::goal_failed;
    e.ticket = goal_.ticket;
    e.set_text("move: preempted by ");
    const std::string_view client(g.ticket.client, strnlen(g.ticket.client, sizeof g.ticket.client));
    if (client.empty()) {
      e.add_text("a move of the daemon's own");
    } else {
      e.add_text(client);
      e.add_text("'s move (request ");
      char digits[24];
      int d = 0;
      std::uint64_t v = g.ticket.request_id;
      do {
        digits[d++] = static_cast<char>('0' + v % 10);
        v /= 10;
      } while (v > 0);
      char text[24];
      int n = 0;
      while (d > 0) text[n++] = digits[--d];
      e.add_text(std::string_view(text, static_cast<std::size_t>(n)));
      e.add_text(")");
    }
    (void)host_->emit(e);
  }
  static void append_number(handeye::Event& e, double v) noexcept {
    // v >= 0 with three decimals; no locale, no allocation (RT thread).
    long milli = std::lround(std::min(v, 1e6) * 1000.0);
    char buf[24];
    int n = 0;
    char digits[16];
    int d = 0;
    do {
      digits[d++] = static_cast<char>('0' + milli % 10);
      milli /= 10;
    } while (milli > 0 || d < 4);
    while (d > 3) buf[n++] = digits[--d];
    buf[n++] = '.';
    while (d > 0) buf[n++] = digits[--d];
    e.add_text(std::string_view(buf, static_cast<std::size_t>(n)));
  }

  std::vector<std::string> names_;
  std::vector<std::size_t> index_;
  std::vector<bool> owned_;
  std::vector<double> max_velocity_;
  std::vector<std::string> names_of_;
  handeye::BehaviourHost* host_ = nullptr;
  double move_speed_ = 0.5, arrive_tolerance_ = 0.02, settle_s_ = 2.0;
  // The move in progress.
  bool moving_ = false, start_ = false;
  handeye::Goal goal_;
  double from_[handeye::Goal::kMaxJoints] = {};
  double duration_s_ = 1, deadline_s_ = 1, elapsed_s_ = 0;
};

}  // namespace

HANDEYE_PLUGIN(behaviour, Hold, "hold", "0.1.0")
