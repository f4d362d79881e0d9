#include "sample_store.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "handeye/binary_file.hpp"
#include "handeye/files.hpp"

namespace handeye {
namespace {

constexpr char kMagic[9] = "HEYESMPL";
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeader = 8 + 4 * 3;

std::size_t record_size(int n_in, int n_out) {
  return (static_cast<std::size_t>(n_in) + static_cast<std::size_t>(n_out)) * 8 + 4;
}

std::string header(int n_in, int n_out) {
  ByteWriter w;
  w.bytes().append(kMagic, 8);
  w.u32(kVersion);
  w.u32(static_cast<std::uint32_t>(n_in));
  w.u32(static_cast<std::uint32_t>(n_out));
  return w.bytes();
}

// Checks the header and counts the whole, valid records. `valid_bytes`: the
// length up to the last good record.
Result scan(const std::string& path, const std::string& bytes, int n_in, int n_out,
            std::uint64_t& records, std::size_t& valid_bytes, bool& torn) {
  if (bytes.size() < kHeader || std::memcmp(bytes.data(), kMagic, 8) != 0)
    return Result::failure(path + ": not a handeye sample file");
  ByteReader r(bytes, 8, kHeader);
  const std::uint32_t version = r.u32(), in = r.u32(), out = r.u32();
  if (version != kVersion)
    return Result::failure(path + ": sample file version " + std::to_string(version) +
                           ", this build reads " + std::to_string(kVersion));
  if (static_cast<int>(in) != n_in || static_cast<int>(out) != n_out)
    return Result::failure(path + ": samples of " + std::to_string(in) + " inputs and " +
                           std::to_string(out) + " outputs, the network has " +
                           std::to_string(n_in) + " and " + std::to_string(n_out));
  const std::size_t rs = record_size(n_in, n_out);
  records = 0;
  valid_bytes = kHeader;
  torn = false;
  for (std::size_t off = kHeader; off < bytes.size(); off += rs) {
    if (off + rs > bytes.size()) {
      torn = true;  // a short last record
      break;
    }
    ByteReader c(bytes, off + rs - 4, off + rs);
    if (c.u32() != crc32(bytes.data() + off, rs - 4)) {
      if (off + rs == bytes.size()) {
        torn = true;  // the last record, unsynced at a crash
        break;
      }
      return Result::failure(path + ": sample " + std::to_string(records) +
                             " is corrupt (CRC mismatch at byte " + std::to_string(off) + ")");
    }
    ++records;
    valid_bytes = off + rs;
  }
  return Result::success();
}

}  // namespace

SampleStore::~SampleStore() {
  close();
}

Result SampleStore::open(const std::string& path, int n_in, int n_out, std::string* note) {
  close();
  std::string bytes;
  std::uint64_t records = 0;
  std::size_t valid = 0;
  bool torn = false;
  struct stat st{};
  const bool exists = ::stat(path.c_str(), &st) == 0 && st.st_size > 0;
  if (exists) {
    if (Result r = read_file(path, bytes); !r) return r;
    if (Result r = scan(path, bytes, n_in, n_out, records, valid, torn); !r) return r;
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Result::failure(path + ": " + std::strerror(errno));
  if (!exists) {
    const std::string h = header(n_in, n_out);
    if (::write(fd, h.data(), h.size()) != static_cast<ssize_t>(h.size()) || ::fsync(fd) != 0) {
      const int e = errno;
      ::close(fd);
      return Result::failure(path + ": " + std::strerror(e));
    }
    valid = h.size();
  } else if (torn) {
    if (::ftruncate(fd, static_cast<off_t>(valid)) != 0) {
      const int e = errno;
      ::close(fd);
      return Result::failure(path + ": cutting the torn last sample off: " + std::strerror(e));
    }
    if (note != nullptr) {
      *note = path + ": the last sample was torn (a crash while writing); cut off, " +
              std::to_string(records) + " kept";
    }
  }
  if (::lseek(fd, static_cast<off_t>(valid), SEEK_SET) < 0) {
    const int e = errno;
    ::close(fd);
    return Result::failure(path + ": " + std::strerror(e));
  }
  fd_ = fd;
  path_ = path;
  n_in_ = n_in;
  n_out_ = n_out;
  count_ = records;
  return Result::success();
}

Result SampleStore::append(std::span<const double> x, std::span<const double> y) {
  if (fd_ < 0) return Result::failure("sample store not open");
  ByteWriter w;
  for (double v : x) w.f64(v);
  for (double v : y) w.f64(v);
  const std::uint32_t crc = crc32(w.bytes().data(), w.bytes().size());
  w.u32(crc);
  const std::string& rec = w.bytes();
  std::size_t done = 0;
  while (done < rec.size()) {
    const ssize_t n = ::write(fd_, rec.data() + done, rec.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return Result::failure(path_ + ": " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  ++count_;
  dirty_ = true;
  return Result::success();
}

Result SampleStore::sync() {
  if (fd_ < 0 || !dirty_) return Result::success();
  if (::fdatasync(fd_) != 0) return Result::failure(path_ + ": " + std::strerror(errno));
  dirty_ = false;
  return Result::success();
}

void SampleStore::close() noexcept {
  if (fd_ < 0) return;
  (void)sync();
  ::close(fd_);
  fd_ = -1;
}

Expected<std::vector<std::vector<double>>> SampleStore::read_all(const std::string& path,
                                                                  int n_in, int n_out) {
  std::string bytes;
  if (Result r = read_file(path, bytes); !r) return Error{r.message()};
  std::uint64_t records = 0;
  std::size_t valid = 0;
  bool torn = false;
  if (Result r = scan(path, bytes, n_in, n_out, records, valid, torn); !r)
    return Error{r.message()};
  std::vector<std::vector<double>> rows;
  const std::size_t rs = record_size(n_in, n_out);
  const std::size_t n = static_cast<std::size_t>(n_in) + static_cast<std::size_t>(n_out);
  for (std::uint64_t i = 0; i < records; ++i) {
    const std::size_t off = kHeader + i * rs;
    ByteReader r(bytes, off, off + rs - 4);
    std::vector<double> row(n);
    for (double& v : row) v = r.f64();
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace handeye
