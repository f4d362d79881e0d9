// What a learner plugin gives the host: a map from inputs to outputs that is
// trained one sample at a time and read as immutable snapshots.
//
// Paper A trains two such maps: the forward network (target 3-D position and
// head pan/tilt -> arm joints) and the reverse network (arm joints -> the
// hand's position in visual space; paper A also gives it the head, see
// plugins/behaviour/coordination/coordination.hpp).
//
// Thread contract
// - A Learner (component.hpp) is trained by one trainer thread at a time:
//   reset(), update(), load() and snapshot() never run concurrently with each
//   other. They run off the RT thread and may allocate.
// - A LearnedMap is immutable. Every const member is safe from any number of
//   threads at once, also while the trainer goes on updating the Learner it
//   came from: a snapshot shares nothing mutable with its learner.
//   LearnedMap::predict() is RT-safe: no allocation, lock, system call or
//   exception (for at most kMaxLearnerDims inputs).
// - MapChannel hands snapshots from the trainer to one RT reader without
//   blocking either side (two wait-free queues; the reader never frees).
// - A snapshot holds code of the plugin that made it: the host drops every
//   snapshot of a learner before it unloads that learner's shared object.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "handeye/channel.hpp"

namespace handeye {

/// The most inputs (and outputs) LearnedMap::predict() serves without
/// allocating.
inline constexpr int kMaxLearnerDims = 32;

/// The map's inputs and outputs by name (paper A's forward network: x, y, z,
/// pan, tilt -> J1, J2, J3). Names travel with the model into its file.
struct MapShape {
  std::vector<std::string> inputs, outputs;
  int n_in() const noexcept { return static_cast<int>(inputs.size()); }
  int n_out() const noexcept { return static_cast<int>(outputs.size()); }
};

/// Per-column range of the training data, for learners that normalise by it
/// (the `range` setting of norm_in / norm_out). Sizes: inputs and outputs.
struct DataRange {
  std::vector<double> in_min, in_max, out_min, out_max;
};

/// How far a learner has come.
struct LearnerStats {
  std::uint64_t samples = 0;              ///< updates since the model was created
  std::vector<std::size_t> local_models;  ///< per output (LWPR: receptive fields)
  std::size_t bytes = 0;  ///< memory the model holds (0: unknown)
};

/// One immutable trained map.
class LearnedMap {
 public:
  virtual ~LearnedMap() = default;
  virtual const MapShape& shape() const noexcept = 0;
  int inputs() const noexcept { return shape().n_in(); }
  int outputs() const noexcept { return shape().n_out(); }
  /// True when predict() can fill a Jacobian.
  virtual bool has_jacobian() const noexcept = 0;
  /// y: outputs() values. conf: outputs() confidence bounds (one standard
  /// deviation, in output units; 1e20 where the map knows nothing), or null.
  /// jacobian: dy/dx, outputs() x inputs() column-major
  /// (J[i + j * outputs()] = dy_i/dx_j), or null; ignored when
  /// !has_jacobian(). Returns false when no local model covers x (y is then
  /// the map's default, 0 for LWPR).
  virtual bool predict(const double* x, double* y, double* conf,
                       double* jacobian) const noexcept = 0;
  /// Local models per output and samples seen, at the time of the snapshot.
  virtual LearnerStats stats() const = 0;
};

/// Trainer -> one RT reader: the newest snapshot, handed over without
/// blocking. The trainer publishes and collects; the reader acquires. The
/// reader only swaps pointers: snapshots it is done with go back to the
/// trainer, which frees them in publish() or collect(). The reader sees
/// every snapshot in publication order, or skips to a newer one.
class MapChannel {
 public:
  MapChannel() = default;
  MapChannel(const MapChannel&) = delete;
  MapChannel& operator=(const MapChannel&) = delete;
  ~MapChannel() {
    Slot* s = nullptr;
    while (to_reader_.try_pop(s)) delete s;
    while (to_trainer_.try_pop(s)) delete s;
    delete current_;
  }

  /// Trainer thread: makes `map` the newest snapshot. True when it is queued
  /// for the reader now; false when the reader is behind (kDepth - 1
  /// snapshots not taken yet): it is then kept and queued by the next
  /// publish() or collect(), unless a newer one replaces it first.
  bool publish(std::shared_ptr<const LearnedMap> map) {
    pending_ = std::move(map);
    return flush();
  }

  /// Trainer thread: frees the snapshots the reader has given back and
  /// queues a kept one. True when nothing is left waiting.
  bool collect() {
    Slot* s = nullptr;
    while (to_trainer_.try_pop(s)) delete s;
    return flush();
  }

  /// Reader thread (RT-safe): the newest published snapshot, or the one it
  /// had, or null before the first publication. The pointer stays valid
  /// until the reader's next acquire().
  const LearnedMap* acquire() noexcept {
    Slot* s = nullptr;
    while (to_reader_.try_pop(s)) {
      // Cannot fail: flush() empties the return queue before it queues,
      // so at most kDepth slots are ever out, and the return queue holds
      // kDepth + 1.
      if (current_ != nullptr) (void)to_trainer_.try_push(current_);
      current_ = s;
    }
    return current_ != nullptr ? current_->map.get() : nullptr;
  }

 private:
  struct Slot {
    std::shared_ptr<const LearnedMap> map;
  };
  bool flush() {
    Slot* s = nullptr;
    while (to_trainer_.try_pop(s)) delete s;
    if (!pending_) return true;
    // The producer's view of the room (the queue allows size_approx() only
    // to the consumer): at most kDepth - 1 snapshots wait for the reader.
    if (to_reader_.room_approx() <= 1) return false;
    auto* slot = new Slot{std::move(pending_)};
    pending_.reset();
    if (!to_reader_.try_push(slot)) {  // cannot happen: one producer, room checked
      pending_ = std::move(slot->map);
      delete slot;
      return false;
    }
    return true;
  }
  static constexpr std::size_t kDepth = 8;
  SpscQueue<Slot*, kDepth> to_reader_;
  SpscQueue<Slot*, kDepth + 1> to_trainer_;
  Slot* current_ = nullptr;                      // reader-owned
  std::shared_ptr<const LearnedMap> pending_;    // trainer-owned
};

}  // namespace handeye
