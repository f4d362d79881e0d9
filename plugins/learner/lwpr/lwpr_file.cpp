#include "lwpr_file.hpp"

#include <array>
#include <bit>
#include <cstring>

#include "handeye/files.hpp"

namespace handeye::lwpr {
namespace {

constexpr char kMagic[8] = {'H', 'E', 'Y', 'E', 'L', 'W', 'P', 'R'};
constexpr std::size_t kHeader = 8 + 4 + 8;

std::uint32_t crc32(const char* data, std::size_t n) {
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
  for (std::size_t i = 0; i < n; ++i) {
    c = table[(c ^ static_cast<std::uint8_t>(data[i])) & 0xFFu] ^ (c >> 8);
  }
  return c ^ 0xFFFFFFFFu;
}

class Writer {
 public:
  void u8(std::uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
  }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void f64s(const std::vector<double>& v) {
    for (double x : v) f64(x);
  }
  void str(const std::string& v) {
    u32(static_cast<std::uint32_t>(v.size()));
    out_ += v;
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const std::string& b, std::size_t begin, std::size_t end) : b_(b), pos_(begin), end_(end) {}
  bool ok() const { return ok_; }
  std::size_t offset() const { return pos_; }
  std::uint8_t u8() { return need(1) ? static_cast<std::uint8_t>(b_[pos_++]) : 0; }
  std::uint32_t u32() {
    if (!need(4)) return 0;
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(b_[pos_++])) << (8 * i);
    return v;
  }
  std::uint64_t u64() {
    if (!need(8)) return 0;
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(b_[pos_++])) << (8 * i);
    return v;
  }
  double f64() { return std::bit_cast<double>(u64()); }
  std::vector<double> f64s(std::size_t n) {
    std::vector<double> v;
    if (!need(8 * n)) return v;
    v.reserve(n);
    for (std::size_t i = 0; i < n; ++i) v.push_back(f64());
    return v;
  }
  std::size_t left() const { return end_ - pos_; }
  std::string str() {
    const std::uint32_t n = u32();
    if (!need(n) || n > 4096) {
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

void write_rf(Writer& w, const ReceptiveField& rf) {
  w.u32(static_cast<std::uint32_t>(rf.n_reg));
  for (const auto* v : {&rf.c, &rf.mean_x, &rf.var_x, &rf.D, &rf.M, &rf.alpha, &rf.b, &rf.h, &rf.U,
                        &rf.P, &rf.SXresYres, &rf.SSXres, &rf.beta, &rf.SSs2, &rf.SSYres, &rf.H,
                        &rf.r, &rf.sum_w, &rf.sum_e_cv2, &rf.n_data, &rf.lambda, &rf.s}) {
    w.f64s(*v);
  }
  w.f64(rf.beta0);
  w.f64(rf.sum_e2);
  w.f64(rf.SSp);
  w.f64(rf.w);
  w.u8(rf.trustworthy ? 1 : 0);
}

}  // namespace

std::string serialize(const Model& m) {
  const Parameters& p = m.parameters();
  Writer w;
  w.u32(static_cast<std::uint32_t>(p.n_in));
  w.u32(static_cast<std::uint32_t>(p.n_out));
  w.f64s(p.init_D);
  w.f64s(p.init_alpha);
  w.f64s(p.norm_in);
  w.f64s(p.norm_out);
  for (double v : {p.w_gen, p.w_prune, p.meta_rate, p.penalty, p.init_lambda, p.final_lambda,
                   p.tau_lambda, p.init_S2, p.add_threshold}) {
    w.f64(v);
  }
  w.u8(p.diag_only ? 1 : 0);
  w.u8(p.meta ? 1 : 0);
  w.u8(p.update_D ? 1 : 0);
  w.u8(p.kernel == Kernel::gaussian ? 0 : 1);
  for (const auto* names : {&p.input_names, &p.output_names}) {
    for (const std::string& name : *names) w.str(name);
  }
  w.u64(m.samples());
  for (const SubModel& sm : m.sub_models()) {
    w.u32(static_cast<std::uint32_t>(sm.n_pruned));
    w.u32(static_cast<std::uint32_t>(sm.rfs.size()));
    for (const ReceptiveField& rf : sm.rfs) write_rf(w, rf);
  }
  const std::string payload = std::move(w.bytes());
  Writer file;
  for (char c : kMagic) file.u8(static_cast<std::uint8_t>(c));
  file.u32(kFileVersion);
  file.u64(payload.size());
  std::string out = std::move(file.bytes());
  out += payload;
  Writer tail;
  tail.u32(crc32(payload.data(), payload.size()));
  out += tail.bytes();
  return out;
}

std::unique_ptr<Model> deserialize(const std::string& bytes, const std::string& name,
                                   std::string& error) {
  auto fail = [&](const std::string& what) -> std::unique_ptr<Model> {
    error = name + ": " + what;
    return nullptr;
  };
  if (bytes.size() < kHeader + 4 || std::memcmp(bytes.data(), kMagic, 8) != 0) {
    return fail("not a handeye LWPR model (no HEYELWPR header)");
  }
  Reader head(bytes, 8, kHeader);
  const std::uint32_t version = head.u32();
  const std::uint64_t size = head.u64();
  if (version != kFileVersion) {
    return fail("format version " + std::to_string(version) + ", this build reads version " +
                std::to_string(kFileVersion));
  }
  if (size != bytes.size() - kHeader - 4) {
    return fail("truncated or padded: the header says " + std::to_string(size) +
                " bytes of model, the file holds " + std::to_string(bytes.size() - kHeader - 4));
  }
  Reader crc_reader(bytes, bytes.size() - 4, bytes.size());
  if (crc_reader.u32() != crc32(bytes.data() + kHeader, size)) {
    return fail("checksum mismatch: the file is corrupted");
  }
  Reader r(bytes, kHeader, kHeader + size);
  Parameters p;
  const std::uint32_t n_in = r.u32(), n_out = r.u32();
  if (!r.ok() || n_in < 1 || n_in > 4096 || n_out < 1 || n_out > 4096) {
    return fail("implausible dimensions " + std::to_string(n_in) + " x " + std::to_string(n_out));
  }
  const std::size_t n = n_in, nn = n * n;
  p.n_in = static_cast<int>(n_in);
  p.n_out = static_cast<int>(n_out);
  p.init_D = r.f64s(nn);
  p.init_alpha = r.f64s(nn);
  p.norm_in = r.f64s(n);
  p.norm_out = r.f64s(n_out);
  for (double* v : {&p.w_gen, &p.w_prune, &p.meta_rate, &p.penalty, &p.init_lambda, &p.final_lambda,
                    &p.tau_lambda, &p.init_S2, &p.add_threshold}) {
    *v = r.f64();
  }
  p.diag_only = r.u8() != 0;
  p.meta = r.u8() != 0;
  p.update_D = r.u8() != 0;
  p.kernel = r.u8() == 0 ? Kernel::gaussian : Kernel::bisquare;
  for (std::uint32_t i = 0; i < n_in; ++i) p.input_names.push_back(r.str());
  for (std::uint32_t i = 0; i < n_out; ++i) p.output_names.push_back(r.str());
  const std::uint64_t samples = r.u64();
  if (!r.ok()) return fail("ends inside the parameters");
  if (const std::string bad = Model::validate(p); !bad.empty()) return fail("parameters: " + bad);
  std::vector<SubModel> subs(n_out);
  for (std::size_t d = 0; d < n_out; ++d) {
    SubModel& sm = subs[d];
    sm.n_pruned = static_cast<int>(r.u32());
    const std::uint32_t count = r.u32();
    // Each RF needs at least its fixed fields: refuse counts the file cannot hold.
    if (!r.ok() || static_cast<std::uint64_t>(count) * (8 * (3 * n + 5 * nn)) > r.left()) {
      return fail("output " + std::to_string(d) + ": receptive field count " +
                  std::to_string(count) + " does not fit the file");
    }
    sm.rfs.resize(count);
    for (ReceptiveField& rf : sm.rfs) {
      const std::uint32_t reg = r.u32();
      if (!r.ok() || reg < 1 || reg > n_in) {
        return fail("at byte " + std::to_string(r.offset()) + ": projection count " +
                    std::to_string(reg) + " is not in [1, " + std::to_string(n_in) + "]");
      }
      rf.n_reg = static_cast<int>(reg);
      const std::size_t R = reg;
      rf.c = r.f64s(n);
      rf.mean_x = r.f64s(n);
      rf.var_x = r.f64s(n);
      for (auto* v : {&rf.D, &rf.M, &rf.alpha, &rf.b, &rf.h}) *v = r.f64s(nn);
      for (auto* v : {&rf.U, &rf.P, &rf.SXresYres, &rf.SSXres}) *v = r.f64s(n * R);
      for (auto* v : {&rf.beta, &rf.SSs2, &rf.SSYres, &rf.H, &rf.r, &rf.sum_w, &rf.sum_e_cv2,
                      &rf.n_data, &rf.lambda, &rf.s}) {
        *v = r.f64s(R);
      }
      rf.beta0 = r.f64();
      rf.sum_e2 = r.f64();
      rf.SSp = r.f64();
      rf.w = r.f64();
      rf.trustworthy = r.u8() != 0;
      if (!r.ok()) return fail("ends inside a receptive field of output " + std::to_string(d));
    }
  }
  if (r.left() != 0) return fail(std::to_string(r.left()) + " unexpected bytes after the model");
  return std::make_unique<Model>(std::move(p), std::move(subs), samples);
}

std::string save(const Model& m, const std::string& path) {
  const Result r = write_file_atomically(path, serialize(m));
  return r.ok() ? std::string() : r.message();
}

std::unique_ptr<Model> load(const std::string& path, std::string& error) {
  std::string bytes;
  if (const Result r = read_file(path, bytes); !r) {
    error = r.message();
    return nullptr;
  }
  return deserialize(bytes, path, error);
}

}  // namespace handeye::lwpr
