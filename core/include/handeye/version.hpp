// The SDK's version and the plugin ABI version it speaks.
#pragma once

#include <cstdint>

namespace handeye {

/// Plugin ABI major: a plugin built against another major is refused.
inline constexpr std::uint16_t kAbiMajor = 7;
/// Plugin ABI minor: the host accepts plugins with a minor up to its own.
inline constexpr std::uint16_t kAbiMinor = 1;

}  // namespace handeye
