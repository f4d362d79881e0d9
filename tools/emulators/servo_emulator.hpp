// An SSC-32 or a Maestro on a pseudo-terminal, so that the real `ssc32` and
// `maestro` plugins run unchanged against it: per-channel target and
// position advanced by the real clock (SSC-32 group moves interpolate over
// their time or speed; Maestro targets ramp by the channel's speed every
// 10 ms), inputs, version and error queries. It can be "unplugged" (the
// pseudo-terminal closed, its link removed) and plugged in again at the
// same link, and made silent, slow or garbled.
//
// It records what crossed the wire: every pulse width it was sent per
// channel, so that a test can hold the driver to its limits on the wire.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace handeye::emulator {

enum class Kind { ssc32, maestro };

struct Options {
  Kind kind = Kind::ssc32;
  std::string link;          ///< a symlink to the pseudo-terminal, like /dev/serial/by-id/...
  bool pololu = false;       ///< Maestro: also accept (and answer) Pololu-framed packets
  bool crc = false;          ///< Maestro: every packet carries a CRC-7 (bad ones set an error)
  int device_number = 12;
  std::string version = "SSC32-V2.50USB";
  /// Maestro channels configured as inputs: they read 0-1023 (set_input).
  std::vector<int> input_channels;
  /// Starting pulse widths, microseconds (every channel).
  double initial_us = 1500;
};

class ServoEmulator {
 public:
  static constexpr int kChannels = 32;
  explicit ServoEmulator(Options options);
  ~ServoEmulator();
  ServoEmulator(const ServoEmulator&) = delete;
  ServoEmulator& operator=(const ServoEmulator&) = delete;

  /// Opens the pseudo-terminal, makes the link and starts serving. False
  /// with `error` set if that failed.
  bool start(std::string& error);
  void stop();
  /// Closes the pseudo-terminal and removes the link, as a USB cable pulled.
  void unplug();
  /// A new pseudo-terminal at the same link.
  bool replug(std::string& error);

  // Faults.
  void set_silent(bool on) { silent_ = on; }          ///< reads, never answers
  void set_garbage(bool on) { garbage_ = on; }        ///< answers with wrong bytes
  void set_delay_ms(int ms) { delay_ms_ = ms; }       ///< before each answer
  void set_short_replies(bool on) { short_ = on; }    ///< answers one byte short

  /// Inputs: SSC-32 A-D (0/1), Maestro channel readings (0-1023).
  void set_input(int index, double value);

  struct Channel {
    double target_us = 0, position_us = 0;
    double speed_us_s = 0;  ///< 0: immediate (SSC-32: the move's S or T)
    double min_sent_us = 1e9, max_sent_us = -1e9;  ///< over every nonzero target received
    std::uint64_t moves = 0, offs = 0;
  };
  Channel channel(int c);
  std::uint64_t bytes_received() const { return bytes_in_.load(); }
  std::uint64_t bytes_sent() const { return bytes_out_.load(); }
  std::uint64_t commands() const { return commands_.load(); }
  /// The pseudo-terminal's device path (/dev/pts/N).
  std::string slave_path() const;

 private:
  void serve();
  void advance(double now_s);
  void handle_ssc32(const std::string& line);
  void handle_maestro_byte(std::uint8_t b);
  void maestro_command(std::uint8_t cmd, const std::vector<std::uint8_t>& data);
  void reply(const std::string& bytes);
  void set_target(int ch, double us, double speed_us_s, double time_s);

  Options o_;
  int master_ = -1, slave_ = -1;
  std::string slave_path_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  mutable std::mutex m_;  // channels, inputs
  std::array<Channel, kChannels> ch_{};
  std::array<double, kChannels> input_{};
  std::array<bool, kChannels> is_input_{};
  std::array<double, kChannels> move_end_s_{};  // SSC-32 timed group moves
  double last_s_ = 0;
  std::string line_;                 // SSC-32
  std::vector<std::uint8_t> packet_;  // Maestro
  std::uint16_t maestro_errors_ = 0;
  std::atomic<bool> silent_{false}, garbage_{false}, short_{false};
  std::atomic<int> delay_ms_{0};
  std::atomic<std::uint64_t> bytes_in_{0}, bytes_out_{0}, commands_{0};
};

}  // namespace handeye::emulator
