// hold: keeps the joints it owns where they were when it was activated.
// The safe resting behaviour: after start, after a recovery, or while no
// other behaviour commands the arm.
//
// params:
//   joints: [names]   the joints to hold (default: every joint)
#include <string>
#include <vector>

#include "handeye/plugin.hpp"

namespace {

class Hold final : public handeye::Behaviour {
 public:
  handeye::Result on_configure(handeye::Params& p) override {
    names_ = p.strings("joints", {});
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
    hold_.assign(layout.size(), 0.0);
    return handeye::Result::success();
  }

  void reseed(std::span<const handeye::JointState> measured) noexcept override {
    for (std::size_t i : index_) hold_[i] = measured[i].position;
  }

  handeye::ReturnType update(const handeye::CycleContext&, std::span<const handeye::JointState>,
                             std::span<double> target) noexcept override {
    for (std::size_t i : index_) target[i] = hold_[i];
    return handeye::ReturnType::ok;
  }

 private:
  std::vector<std::string> names_;
  std::vector<std::size_t> index_;
  std::vector<double> hold_;
};

}  // namespace

HANDEYE_PLUGIN(behaviour, Hold, "hold", "0.1.0")
