// The wire protocols of the two servo controllers paper A's kind of arm is
// driven by: the Lynxmotion SSC-32/SSC-32U (ASCII) and the Pololu Maestro
// (binary: compact or Pololu framing, optional CRC-7). Pure encoders and
// decoders of bytes, with no I/O, so that each is held to the reference's
// examples byte for byte (tests/plugins/hardware/servo).
//
// Units on this side are the device's: pulse widths in microseconds. The
// joint calibration (servo_config.hpp) turns radians into them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace handeye::servo {

/// One channel's target: its pulse width in microseconds (0: pulses off),
/// and its speed limit in microseconds per second (0: none; SSC-32 only,
/// which takes it with each move: a Maestro's is set_speed's).
struct ChannelTarget {
  int channel = 0;
  double us = 0;
  double speed_us_s = 0;
};

class Protocol {
 public:
  virtual ~Protocol() = default;
  virtual const char* name() const noexcept = 0;
  /// Channels the controller has (SSC-32: 32; Maestro: up to 24).
  virtual int channels() const noexcept = 0;
  /// Appends one group move: every target starts and ends together.
  virtual void group_move(std::span<const ChannelTarget> targets, std::string& out) const = 0;
  /// Appends the channel's speed setting (Maestro 0x87; SSC-32: nothing).
  virtual void set_speed(int channel, double us_per_s, std::string& out) const = 0;
  /// Appends a query of these channels' positions; the reply has
  /// position_reply_size(n) bytes.
  virtual void position_query(std::span<const int> channels, std::string& out) const = 0;
  virtual std::size_t position_reply_size(std::size_t n) const noexcept = 0;
  /// Positions in microseconds from a whole reply; false if malformed.
  virtual bool decode_positions(std::string_view reply, std::span<double> us) const = 0;
  /// Appends a query of one input (SSC-32: 0-3 for A-D; Maestro: a channel
  /// configured as input); the reply has input_reply_size() bytes.
  virtual void input_query(int input, std::string& out) const = 0;
  virtual std::size_t input_reply_size() const noexcept = 0;
  /// The input's value (SSC-32: 0 or 1; Maestro: 0-1023); false if malformed.
  virtual bool decode_input(std::string_view reply, double& value) const = 0;
  /// Appends the identity query: SSC-32 `VER` (a line ending in \r),
  /// Maestro `get errors` (2 bytes, which also clears them).
  virtual void identity_query(std::string& out) const = 0;
  /// Bytes of the identity reply, 0 when it is a line ending in \r.
  virtual std::size_t identity_reply_size() const noexcept = 0;
  /// The reply in words, for logs and `handeye-servo probe`.
  virtual std::string describe_identity(std::string_view reply) const = 0;
};

/// SSC-32: `#<ch>P<pw>[S<speed>]...\r`, `QP<ch>...\r` (one byte per
/// channel, pw / 10), `A\r`..`D\r` ('0' or '1'), `VER\r`.
std::unique_ptr<Protocol> make_ssc32();

/// Maestro framing.
struct MaestroOptions {
  bool pololu = false;      ///< Pololu protocol: 0xAA, device, cmd & 0x7F, data
  int device_number = 12;   ///< its device number (Pololu protocol)
  bool crc = false;         ///< CRC-7 after every packet
  bool multi_target = false;  ///< Mini Maestro: 0x9F for contiguous channels
  int channels = 24;
};
std::unique_ptr<Protocol> make_maestro(const MaestroOptions& options);

/// CRC-7 as the Maestro computes it (polynomial 0x91, bits in from the LSB).
std::uint8_t maestro_crc7(std::string_view bytes) noexcept;

/// Maestro speed units (0.25 us per 10 ms) for a speed in us per second,
/// rounded down (at least 1) so that the limit is never exceeded; 0 (no
/// limit) for none.
int maestro_speed_units(double us_per_s) noexcept;

}  // namespace handeye::servo
