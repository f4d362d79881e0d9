// OpenGoals: the goals a behaviour has accepted and not yet finally
// answered, by ticket, in a fixed array (RT thread: no allocation).
//
// The control loop keeps one per behaviour slot and so holds every plugin
// to "each accepted goal gets exactly one final answer": a final event with
// a ticket closes it wherever it is open; a goal handed on (request) goes
// with its ticket; a behaviour that is idle again with goals still open has
// them answered for it (failed, saying it gave no answer), and so does a
// slot that leaves the RT path.
//
// Thread contract: RT thread only (the control loop's), every method.
#pragma once

#include <array>
#include <cstddef>
#include <cstring>

#include "handeye/behaviour.hpp"

namespace handeye {

class OpenGoals {
 public:
  static constexpr std::size_t kCapacity = 4;

  static bool same(const GoalTicket& a, const GoalTicket& b) noexcept {
    return a.request_id == b.request_id && std::strncmp(a.client, b.client, sizeof a.client) == 0;
  }
  /// A ticket of a goal from a client (the daemon's own goals have none).
  static bool has_client(const GoalTicket& t) noexcept { return t.client[0] != '\0'; }

  struct Entry {
    GoalTicket ticket;
    GoalKind kind = GoalKind::stop;
  };

  std::size_t size() const noexcept { return count_; }
  bool empty() const noexcept { return count_ == 0; }
  const Entry& operator[](std::size_t i) const noexcept { return open_[i]; }

  /// Opens the goal's ticket (once; a goal without a client is not kept).
  /// When full, the oldest is pushed out into `evicted` (true), for the
  /// caller to answer.
  bool add(const Goal& g, Entry& evicted) noexcept {
    if (!has_client(g.ticket) || contains(g.ticket)) return false;
    bool out = false;
    if (count_ == kCapacity) {
      evicted = open_[0];
      remove_at(0);
      out = true;
    }
    open_[count_++] = Entry{g.ticket, g.kind};
    return out;
  }
  bool contains(const GoalTicket& t) const noexcept {
    for (std::size_t i = 0; i < count_; ++i) {
      if (same(open_[i].ticket, t)) return true;
    }
    return false;
  }
  /// Closes `t` if open; true when it was.
  bool close(const GoalTicket& t) noexcept {
    for (std::size_t i = 0; i < count_; ++i) {
      if (same(open_[i].ticket, t)) {
        remove_at(i);
        return true;
      }
    }
    return false;
  }
  void clear() noexcept { count_ = 0; }

 private:
  void remove_at(std::size_t i) noexcept {
    for (std::size_t k = i + 1; k < count_; ++k) open_[k - 1] = open_[k];
    --count_;
  }
  std::array<Entry, kCapacity> open_{};
  std::size_t count_ = 0;
};

}  // namespace handeye
