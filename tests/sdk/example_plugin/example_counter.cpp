// An out-of-tree behaviour: counts its updates and holds every joint.
#include <vector>

#include "handeye/plugin.hpp"

namespace {

class ExampleCounter final : public handeye::Behaviour {
 public:
  handeye::Result on_configure(handeye::Params& p) override { return p.finish(); }
  handeye::Result bind(const handeye::JointLayout& l) override {
    hold_.assign(l.size(), 0.0);
    return handeye::Result::success();
  }
  void reseed(std::span<const handeye::JointState> m) noexcept override {
    for (std::size_t i = 0; i < hold_.size(); ++i) hold_[i] = m[i].position;
  }
  handeye::ReturnType update(const handeye::CycleContext&, std::span<const handeye::JointState>,
                             std::span<double> target) noexcept override {
    for (std::size_t i = 0; i < hold_.size(); ++i) target[i] = hold_[i];
    ++updates_;
    return handeye::ReturnType::ok;
  }

 private:
  std::vector<double> hold_;
  unsigned long updates_ = 0;
};

}  // namespace

HANDEYE_PLUGIN(behaviour, ExampleCounter, "example_counter", "1.0.0")
