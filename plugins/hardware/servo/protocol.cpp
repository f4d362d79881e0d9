#include "protocol.hpp"

#include <algorithm>
#include <cmath>

namespace handeye::servo {
namespace {

int clamp_int(double v, int lo, int hi) {
  if (!(v == v)) return lo;
  return static_cast<int>(std::lround(std::clamp(v, static_cast<double>(lo), static_cast<double>(hi))));
}

class Ssc32 final : public Protocol {
 public:
  const char* name() const noexcept override { return "ssc32"; }
  int channels() const noexcept override { return 32; }

  void group_move(std::span<const ChannelTarget> targets, std::string& out) const override {
    for (const ChannelTarget& t : targets) {
      out += '#';
      out += std::to_string(t.channel);
      out += 'P';
      // 0 turns the pulses off; otherwise 500-2500 us, whole microseconds.
      out += std::to_string(t.us == 0 ? 0 : clamp_int(t.us, 500, 2500));
      if (t.speed_us_s > 0) {
        out += 'S';
        out += std::to_string(clamp_int(t.speed_us_s, 1, 65535));
      }
    }
    out += '\r';
  }
  void set_speed(int, double, std::string&) const override {}  // S goes with each move
  void position_query(std::span<const int> channels, std::string& out) const override {
    for (int c : channels) {
      out += "QP";
      out += std::to_string(c);
    }
    out += '\r';
  }
  std::size_t position_reply_size(std::size_t n) const noexcept override { return n; }
  bool decode_positions(std::string_view reply, std::span<double> us) const override {
    if (reply.size() != us.size()) return false;
    for (std::size_t i = 0; i < us.size(); ++i) {
      const auto b = static_cast<unsigned char>(reply[i]);
      if (b != 0 && (b < 50 || b > 250)) return false;  // 500-2500 us, or off
      us[i] = 10.0 * b;
    }
    return true;
  }
  void input_query(int input, std::string& out) const override {
    out += static_cast<char>('A' + std::clamp(input, 0, 3));
    out += '\r';
  }
  std::size_t input_reply_size() const noexcept override { return 1; }
  bool decode_input(std::string_view reply, double& value) const override {
    if (reply.size() != 1 || (reply[0] != '0' && reply[0] != '1')) return false;
    value = reply[0] == '1' ? 1.0 : 0.0;
    return true;
  }
  void identity_query(std::string& out) const override { out += "VER\r"; }
  std::size_t identity_reply_size() const noexcept override { return 0; }
  std::string describe_identity(std::string_view reply) const override {
    std::string s(reply);
    while (!s.empty() && (s.back() == '\r' || s.back() == '\n')) s.pop_back();
    return s;
  }
};

class Maestro final : public Protocol {
 public:
  explicit Maestro(const MaestroOptions& o) : o_(o) {}
  const char* name() const noexcept override { return o_.pololu ? "maestro (pololu)" : "maestro"; }
  int channels() const noexcept override { return o_.channels; }

  void group_move(std::span<const ChannelTarget> targets, std::string& out) const override {
    // (Speeds are the channel's setting, sent once by set_speed.)
    const bool contiguous =
        o_.multi_target && targets.size() > 1 &&
        std::adjacent_find(targets.begin(), targets.end(), [](const ChannelTarget& a, const ChannelTarget& b) {
          return b.channel != a.channel + 1;
        }) == targets.end();
    if (contiguous) {
      std::string body;
      body += static_cast<char>(targets.size());
      body += static_cast<char>(targets.front().channel);
      for (const ChannelTarget& t : targets) add14(quarter_us(t.us), body);
      frame(0x9F, body, out);
      return;
    }
    for (const ChannelTarget& t : targets) {
      packet(0x84, {static_cast<std::uint8_t>(t.channel)}, quarter_us(t.us), out);
    }
  }
  void set_speed(int channel, double us_per_s, std::string& out) const override {
    packet(0x87, {static_cast<std::uint8_t>(channel)}, maestro_speed_units(us_per_s), out);
  }
  void position_query(std::span<const int> channels, std::string& out) const override {
    for (int c : channels) frame(0x90, std::string(1, static_cast<char>(c)), out);
  }
  std::size_t position_reply_size(std::size_t n) const noexcept override { return 2 * n; }
  bool decode_positions(std::string_view reply, std::span<double> us) const override {
    if (reply.size() != 2 * us.size()) return false;
    for (std::size_t i = 0; i < us.size(); ++i) {
      const unsigned v = static_cast<unsigned char>(reply[2 * i]) |
                         (static_cast<unsigned>(static_cast<unsigned char>(reply[2 * i + 1])) << 8);
      if (v != 0 && (v < 64 * 4 || v > 4000 * 4)) return false;  // beyond any servo's range
      us[i] = v / 4.0;
    }
    return true;
  }
  void input_query(int input, std::string& out) const override {
    frame(0x90, std::string(1, static_cast<char>(input)), out);
  }
  std::size_t input_reply_size() const noexcept override { return 2; }
  bool decode_input(std::string_view reply, double& value) const override {
    if (reply.size() != 2) return false;
    const unsigned v = static_cast<unsigned char>(reply[0]) |
                       (static_cast<unsigned>(static_cast<unsigned char>(reply[1])) << 8);
    if (v > 1023) return false;  // an input reads 0-1023 (0-5 V)
    value = v;
    return true;
  }
  void identity_query(std::string& out) const override { frame(0xA1, {}, out); }
  std::size_t identity_reply_size() const noexcept override { return 2; }
  std::string describe_identity(std::string_view reply) const override {
    if (reply.size() != 2) return "no answer";
    const unsigned e = static_cast<unsigned char>(reply[0]) |
                       (static_cast<unsigned>(static_cast<unsigned char>(reply[1])) << 8);
    return std::string("Maestro, error flags 0x") + hex(e);
  }

 private:
  static int quarter_us(double us) { return us == 0 ? 0 : clamp_int(us * 4.0, 0, 16383); }
  static void add14(int v, std::string& out) {
    out += static_cast<char>(v & 0x7F);
    out += static_cast<char>((v >> 7) & 0x7F);
  }
  static std::string hex(unsigned v) {
    static const char* d = "0123456789abcdef";
    std::string s;
    for (int shift = 12; shift >= 0; shift -= 4) s += d[(v >> shift) & 0xF];
    return s;
  }
  void packet(std::uint8_t cmd, std::initializer_list<std::uint8_t> head, int value14,
              std::string& out) const {
    std::string body;
    for (std::uint8_t b : head) body += static_cast<char>(b);
    add14(value14, body);
    frame(cmd, body, out);
  }
  void frame(std::uint8_t cmd, const std::string& body, std::string& out) const {
    std::string p;
    if (o_.pololu) {
      p += static_cast<char>(0xAA);
      p += static_cast<char>(o_.device_number & 0x7F);
      p += static_cast<char>(cmd & 0x7F);
    } else {
      p += static_cast<char>(cmd);
    }
    p += body;
    if (o_.crc) p += static_cast<char>(maestro_crc7(p));
    out += p;
  }
  MaestroOptions o_;
};

}  // namespace

std::unique_ptr<Protocol> make_ssc32() { return std::make_unique<Ssc32>(); }
std::unique_ptr<Protocol> make_maestro(const MaestroOptions& options) {
  return std::make_unique<Maestro>(options);
}

std::uint8_t maestro_crc7(std::string_view bytes) noexcept {
  unsigned crc = 0;
  for (const char c : bytes) {
    crc ^= static_cast<unsigned char>(c);
    for (int i = 0; i < 8; ++i) {
      if (crc & 1) crc ^= 0x91;
      crc >>= 1;
    }
  }
  return static_cast<std::uint8_t>(crc);
}

int maestro_speed_units(double us_per_s) noexcept {
  if (!(us_per_s > 0)) return 0;
  // 1 unit = 0.25 us per 10 ms = 25 us/s; rounded down, so never faster.
  return std::clamp(static_cast<int>(std::floor(us_per_s / 25.0)), 1, 16383);
}

}  // namespace handeye::servo
