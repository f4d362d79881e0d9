// maestro: a Pololu Maestro servo controller (compact or Pololu protocol,
// optional CRC-7). Parameters in docs/servo-controllers.md; the driver in
// servo_hardware.hpp.
#include "handeye/plugin.hpp"
#include "servo_hardware.hpp"

namespace {
class Maestro final : public handeye::servo::ServoHardware {
 public:
  Maestro() : ServoHardware(handeye::servo::Family::maestro) {}
};
}  // namespace

HANDEYE_PLUGIN(hardware, Maestro, "maestro", "0.1.0")
