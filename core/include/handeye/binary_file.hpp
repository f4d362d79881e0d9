// Versioned, endian-explicit binary files with a checksum, for model files
// that must never be read torn or half-right:
//
//   magic (8 bytes) | u32 version | u64 payload size | payload | u32 CRC-32(payload)
//
// All numbers little-endian whatever the host; doubles as their IEEE-754 bits.
// Write the result with write_file_atomically (files.hpp).
//
// Thread contract: any non-RT thread (allocates).
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace handeye {

/// CRC-32 (IEEE 802.3, reflected, as zlib's crc32).
inline std::uint32_t crc32(const char* data, std::size_t n) noexcept {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i)
    c = table[(c ^ static_cast<std::uint8_t>(data[i])) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

class ByteWriter {
 public:
  void u8(std::uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void f64s(const double* v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) f64(v[i]);
  }
  void f64s(const std::vector<double>& v) { f64s(v.data(), v.size()); }
  void str(const std::string& v) {
    u32(static_cast<std::uint32_t>(v.size()));
    out_ += v;
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

/// Reads a byte range; after the first read past the end every read returns
/// 0 and ok() is false.
class ByteReader {
 public:
  ByteReader(const std::string& b, std::size_t begin, std::size_t end)
      : b_(b), pos_(begin), end_(end) {}
  bool ok() const noexcept { return ok_; }
  std::size_t offset() const noexcept { return pos_; }
  std::size_t left() const noexcept { return end_ - pos_; }
  std::uint8_t u8() { return need(1) ? static_cast<std::uint8_t>(b_[pos_++]) : 0; }
  std::uint32_t u32() {
    if (!need(4)) return 0;
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i)
      v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(b_[pos_++])) << (8 * i);
    return v;
  }
  std::uint64_t u64() {
    if (!need(8)) return 0;
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i)
      v |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(b_[pos_++])) << (8 * i);
    return v;
  }
  double f64() { return std::bit_cast<double>(u64()); }
  std::vector<double> f64s(std::size_t n) {
    std::vector<double> v;
    if (n > left() / 8 || !need(8 * n)) {
      ok_ = false;
      return v;
    }
    v.reserve(n);
    for (std::size_t i = 0; i < n; ++i) v.push_back(f64());
    return v;
  }
  /// A string of at most `max` bytes.
  std::string str(std::size_t max = 4096) {
    const std::uint32_t n = u32();
    if (n > max || !need(n)) {
      ok_ = false;
      return {};
    }
    std::string v = b_.substr(pos_, n);
    pos_ += n;
    return v;
  }

 private:
  bool need(std::size_t n) {
    if (!ok_ || end_ - pos_ < n) {
      ok_ = false;
      return false;
    }
    return true;
  }
  const std::string& b_;
  std::size_t pos_, end_;
  bool ok_ = true;
};

/// The file bytes for `payload`.
inline std::string frame_file(const char (&magic)[9], std::uint32_t version,
                              const std::string& payload) {
  ByteWriter head;
  for (int i = 0; i < 8; ++i) head.u8(static_cast<std::uint8_t>(magic[i]));
  head.u32(version);
  head.u64(payload.size());
  std::string out = std::move(head.bytes());
  out += payload;
  ByteWriter tail;
  tail.u32(crc32(payload.data(), payload.size()));
  out += tail.bytes();
  return out;
}

inline constexpr std::size_t kFrameHeader = 8 + 4 + 8;

/// Checks magic, version, size and checksum of `bytes`. Empty on success
/// (the payload is bytes[kFrameHeader, bytes.size() - 4)), else what is
/// wrong; `what` names the format in the message ("a handeye LWPR model").
inline std::string check_frame(const std::string& bytes, const char (&magic)[9],
                               std::uint32_t version, const std::string& what) {
  if (bytes.size() < kFrameHeader + 4 || std::memcmp(bytes.data(), magic, 8) != 0) {
    return "not " + what + " (no " + std::string(magic, 8) + " header)";
  }
  ByteReader head(bytes, 8, kFrameHeader);
  const std::uint32_t found = head.u32();
  const std::uint64_t size = head.u64();
  if (found != version) {
    return "format version " + std::to_string(found) + ", this build reads version " +
           std::to_string(version);
  }
  if (size != bytes.size() - kFrameHeader - 4) {
    return "truncated or padded: the header says " + std::to_string(size) +
           " bytes of model, the file holds " + std::to_string(bytes.size() - kFrameHeader - 4);
  }
  ByteReader crc(bytes, bytes.size() - 4, bytes.size());
  if (crc.u32() != crc32(bytes.data() + kFrameHeader, size))
    return "checksum mismatch: the file is corrupted";
  return {};
}

}  // namespace handeye
