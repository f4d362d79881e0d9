#include "servo_emulator.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>

namespace handeye::emulator {
namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::size_t maestro_data_size(std::uint8_t cmd, const std::vector<std::uint8_t>& data) {
  switch (cmd) {
    case 0x84: case 0x87: case 0x89: return 3;
    case 0x90: return 1;
    case 0x93: case 0xA1: case 0xA2: return 0;
    case 0x9F: return data.empty() ? 1 : 2 + 2 * static_cast<std::size_t>(data[0]);
    default: return 0;
  }
}

std::uint8_t crc7(const std::uint8_t* p, std::size_t n) {
  unsigned crc = 0;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int b = 0; b < 8; ++b) {
      if (crc & 1) crc ^= 0x91;
      crc >>= 1;
    }
  }
  return static_cast<std::uint8_t>(crc);
}

}  // namespace

ServoEmulator::ServoEmulator(Options options) : o_(std::move(options)) {
  for (Channel& c : ch_) c.target_us = c.position_us = o_.initial_us;
  for (int c : o_.input_channels) {
    if (c >= 0 && c < kChannels) is_input_[static_cast<std::size_t>(c)] = true;
  }
}

ServoEmulator::~ServoEmulator() { stop(); }

std::string ServoEmulator::slave_path() const {
  std::lock_guard<std::mutex> l(m_);
  return slave_path_;
}

bool ServoEmulator::start(std::string& error) {
  char name[128] = {};
  int master = -1, slave = -1;
  if (openpty(&master, &slave, name, nullptr, nullptr) != 0) {
    error = std::string("openpty: ") + std::strerror(errno);
    return false;
  }
  termios t{};
  tcgetattr(slave, &t);
  cfmakeraw(&t);
  tcsetattr(slave, TCSANOW, &t);
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  {
    std::lock_guard<std::mutex> l(m_);
    master_ = master;
    slave_ = slave;
    slave_path_ = name;
    line_.clear();
    packet_.clear();
  }
  if (!o_.link.empty()) {
    std::error_code ec;
    std::filesystem::remove(o_.link, ec);
    std::filesystem::create_symlink(name, o_.link, ec);
    if (ec) {
      error = o_.link + ": " + ec.message();
      stop();
      return false;
    }
  }
  last_s_ = now_s();
  running_ = true;
  thread_ = std::thread([this] { serve(); });
  return true;
}

void ServoEmulator::stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
  std::lock_guard<std::mutex> l(m_);
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
  master_ = slave_ = -1;
}

void ServoEmulator::unplug() {
  stop();
  if (!o_.link.empty()) {
    std::error_code ec;
    std::filesystem::remove(o_.link, ec);
  }
}

bool ServoEmulator::replug(std::string& error) { return start(error); }

void ServoEmulator::set_input(int index, double value) {
  std::lock_guard<std::mutex> l(m_);
  if (index >= 0 && index < kChannels) input_[static_cast<std::size_t>(index)] = value;
}

ServoEmulator::Channel ServoEmulator::channel(int c) {
  std::lock_guard<std::mutex> l(m_);
  advance(now_s());
  return ch_[static_cast<std::size_t>(c)];
}

void ServoEmulator::advance(double t) {
  const double dt = std::max(0.0, t - last_s_);
  last_s_ = t;
  for (Channel& c : ch_) {
    if (c.target_us == 0) continue;  // pulses off: the servo stays where it is
    if (c.position_us == 0 || c.speed_us_s <= 0) {
      c.position_us = c.target_us;
      continue;
    }
    const double step = c.speed_us_s * dt;
    const double d = c.target_us - c.position_us;
    c.position_us = std::abs(d) <= step ? c.target_us : c.position_us + std::copysign(step, d);
  }
}

void ServoEmulator::set_target(int ch, double us, double speed_us_s, double time_s) {
  if (ch < 0 || ch >= kChannels) return;
  Channel& c = ch_[static_cast<std::size_t>(ch)];
  ++c.moves;
  if (us == 0) {
    ++c.offs;
    c.target_us = 0;
    return;
  }
  c.min_sent_us = std::min(c.min_sent_us, us);
  c.max_sent_us = std::max(c.max_sent_us, us);
  double speed = speed_us_s;
  if (time_s > 0 && c.position_us != 0) {
    const double by_time = std::abs(us - c.position_us) / time_s;
    speed = speed > 0 ? std::min(speed, by_time) : by_time;
  }
  c.speed_us_s = speed;
  c.target_us = us;
}

void ServoEmulator::reply(const std::string& bytes) {
  if (silent_) return;
  std::string out = bytes;
  if (garbage_) std::fill(out.begin(), out.end(), static_cast<char>(0xFF));
  if (short_ && !out.empty()) out.pop_back();
  if (const int d = delay_ms_.load(); d > 0) std::this_thread::sleep_for(std::chrono::milliseconds(d));
  std::size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::write(master_, out.data() + done, out.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && errno != EAGAIN && errno != EINTR) {
      return;
    }
  }
  bytes_out_ += out.size();
}

void ServoEmulator::handle_ssc32(const std::string& raw) {
  std::string s;
  for (char c : raw) {
    if (c != ' ' && c != '\n') s += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  ++commands_;
  if (s == "VER") {
    reply(o_.version + "\r");
    return;
  }
  if (s == "Q") {
    bool moving = false;
    for (const Channel& c : ch_) moving = moving || (c.target_us != 0 && c.position_us != c.target_us);
    reply(moving ? "+" : ".");
    return;
  }
  if (s.size() == 1 && s[0] >= 'A' && s[0] <= 'D') {
    reply(input_[static_cast<std::size_t>(s[0] - 'A')] >= 0.5 ? "1" : "0");
    return;
  }
  if (s.rfind("QP", 0) == 0) {
    std::string out;
    std::size_t i = 0;
    while (i + 2 <= s.size() && s.compare(i, 2, "QP") == 0) {
      i += 2;
      int ch = 0;
      bool digits = false;
      while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) {
        ch = ch * 10 + (s[i++] - '0');
        digits = true;
      }
      if (!digits || ch >= kChannels) return;  // the device ignores what it cannot parse
      const double us = ch_[static_cast<std::size_t>(ch)].position_us;
      out += static_cast<char>(static_cast<unsigned char>(std::lround(us / 10.0)));
    }
    reply(out);
    return;
  }
  if (s.rfind("STOP", 0) == 0) {
    const int ch = std::atoi(s.c_str() + 4);
    if (ch >= 0 && ch < kChannels) ch_[static_cast<std::size_t>(ch)].target_us = ch_[static_cast<std::size_t>(ch)].position_us;
    return;
  }
  if (!s.empty() && s[0] == '#') {
    // #<ch>P<pw>[S<spd>] ... [T<ms>]: one group move.
    struct Item { int ch; double pw, speed; };
    std::vector<Item> items;
    double time_ms = 0;
    std::size_t i = 0;
    auto number = [&](double& out) {
      std::size_t start = i;
      while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
      if (i == start) return false;
      out = std::stod(s.substr(start, i - start));
      return true;
    };
    while (i < s.size()) {
      const char c = s[i++];
      double v = 0;
      if (c == '#') {
        if (!number(v)) return;
        items.push_back({static_cast<int>(v), -1, 0});
      } else if (c == 'P' && !items.empty()) {
        if (!number(v)) return;
        items.back().pw = v;
      } else if (c == 'S' && !items.empty()) {
        if (!number(v)) return;
        items.back().speed = v;
      } else if (c == 'T') {
        if (!number(v)) return;
        time_ms = v;
      } else {
        return;  // malformed: the whole line is ignored
      }
    }
    for (const Item& it : items) {
      if (it.pw < 0) continue;
      if (it.pw != 0 && (it.pw < 500 || it.pw > 2500)) continue;  // out of range: ignored
      set_target(it.ch, it.pw, it.speed, time_ms / 1000.0);
    }
  }
}

void ServoEmulator::maestro_command(std::uint8_t cmd, const std::vector<std::uint8_t>& d) {
  ++commands_;
  auto v14 = [&](std::size_t i) { return d[i] | (d[i + 1] << 7); };
  switch (cmd) {
    case 0x84:
      if (d[0] < kChannels) set_target(d[0], v14(1) / 4.0, ch_[d[0]].speed_us_s, 0);
      break;
    case 0x87:
      if (d[0] < kChannels) ch_[d[0]].speed_us_s = v14(1) * 25.0;  // 0.25 us per 10 ms
      break;
    case 0x89: break;  // acceleration: accepted, not modelled
    case 0x9F:
      for (std::size_t k = 0; k < d[0]; ++k) {
        const int ch = d[1] + static_cast<int>(k);
        if (ch < kChannels) set_target(ch, v14(2 + 2 * k) / 4.0, ch_[static_cast<std::size_t>(ch)].speed_us_s, 0);
      }
      break;
    case 0x90: {
      if (d[0] >= kChannels) break;
      const unsigned q = is_input_[d[0]] ? static_cast<unsigned>(input_[d[0]])
                                         : static_cast<unsigned>(std::lround(ch_[d[0]].position_us * 4.0));
      std::string r;
      r += static_cast<char>(q & 0xFF);
      r += static_cast<char>((q >> 8) & 0xFF);
      reply(r);
      break;
    }
    case 0x93: {
      bool moving = false;
      for (const Channel& c : ch_) moving = moving || (c.target_us != 0 && c.position_us != c.target_us);
      reply(std::string(1, moving ? '\x01' : '\x00'));
      break;
    }
    case 0xA1: {
      std::string r;
      r += static_cast<char>(maestro_errors_ & 0xFF);
      r += static_cast<char>(maestro_errors_ >> 8);
      maestro_errors_ = 0;
      reply(r);
      break;
    }
    case 0xA2:
      for (Channel& c : ch_) c.target_us = o_.initial_us;
      break;
    default:
      maestro_errors_ |= 1u << 3;  // serial protocol error
  }
}

void ServoEmulator::handle_maestro_byte(std::uint8_t b) {
  if (b & 0x80) packet_.clear();
  if (packet_.empty() && !(b & 0x80)) {
    maestro_errors_ |= 1u << 3;  // a data byte with no command
    return;
  }
  packet_.push_back(b);
  const bool pololu = packet_[0] == 0xAA;
  const std::size_t head = pololu ? 3 : 1;
  if (packet_.size() < head) return;
  const std::uint8_t cmd = pololu ? static_cast<std::uint8_t>(packet_[2] | 0x80) : packet_[0];
  std::vector<std::uint8_t> data(packet_.begin() + static_cast<long>(head), packet_.end());
  const std::size_t need = maestro_data_size(cmd, data);
  if (data.size() < need + (o_.crc ? 1 : 0)) return;
  if (o_.crc) {
    if (crc7(packet_.data(), packet_.size() - 1) != packet_.back()) {
      maestro_errors_ |= 1u << 4;  // CRC error
      packet_.clear();
      return;
    }
    data.pop_back();
  }
  if (pololu && packet_[1] != o_.device_number) {
    packet_.clear();
    return;  // another device's packet
  }
  packet_.clear();
  maestro_command(cmd, data);
}

void ServoEmulator::serve() {
  char buf[256];
  while (running_) {
    pollfd p{master_, POLLIN, 0};
    const int r = ::poll(&p, 1, 5);
    std::lock_guard<std::mutex> l(m_);
    advance(now_s());
    if (r <= 0) continue;
    const ssize_t n = ::read(master_, buf, sizeof buf);
    if (n <= 0) continue;
    bytes_in_ += static_cast<std::uint64_t>(n);
    for (ssize_t i = 0; i < n; ++i) {
      const char c = buf[i];
      if (o_.kind == Kind::ssc32) {
        if (c == '\r') {
          handle_ssc32(line_);
          line_.clear();
        } else if (line_.size() < 4096) {
          line_ += c;
        }
      } else {
        handle_maestro_byte(static_cast<std::uint8_t>(c));
      }
    }
  }
}

}  // namespace handeye::emulator
