// ssc32: a Lynxmotion SSC-32 / SSC-32U servo controller (ASCII protocol).
// Parameters in docs/servo-controllers.md; the driver in servo_hardware.hpp.
#include "handeye/plugin.hpp"
#include "servo_hardware.hpp"

namespace {
class Ssc32 final : public handeye::servo::ServoHardware {
 public:
  Ssc32() : ServoHardware(handeye::servo::Family::ssc32) {}
};
}  // namespace

HANDEYE_PLUGIN(hardware, Ssc32, "ssc32", "0.1.0")
