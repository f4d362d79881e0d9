#include "lwpr_file.hpp"

#include "handeye/binary_file.hpp"
#include "handeye/files.hpp"

namespace handeye::lwpr {
namespace {

constexpr char kMagic[9] = "HEYELWPR";
using Writer = ByteWriter;
using Reader = ByteReader;

void write_rf(Writer& w, const ReceptiveField& rf, double activation) {
  w.u32(static_cast<std::uint32_t>(rf.n_reg));
  for (const auto* v :
       {&rf.c, &rf.mean_x, &rf.var_x,     &rf.D,      &rf.M,      &rf.alpha, &rf.b,      &rf.h,
        &rf.U, &rf.P,      &rf.SXresYres, &rf.SSXres, &rf.beta,   &rf.SSs2,  &rf.SSYres, &rf.H,
        &rf.r, &rf.sum_w,  &rf.sum_e_cv2, &rf.n_data, &rf.lambda, &rf.s}) {
    w.f64s(*v);
  }
  w.f64(rf.beta0);
  w.f64(rf.sum_e2);
  w.f64(rf.SSp);
  w.f64(activation);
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
    for (std::size_t i = 0; i < sm.rfs.size(); ++i) write_rf(w, sm.rfs[i], sm.w[i]);
  }
  return frame_file(kMagic, kFileVersion, w.bytes());
}

std::unique_ptr<Model> deserialize(const std::string& bytes, const std::string& name,
                                   std::string& error) {
  auto fail = [&](const std::string& what) -> std::unique_ptr<Model> {
    error = name + ": " + what;
    return nullptr;
  };
  if (const std::string bad = check_frame(bytes, kMagic, kFileVersion, "a handeye LWPR model");
      !bad.empty()) {
    return fail(bad);
  }
  Reader r(bytes, kFrameHeader, bytes.size() - 4);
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
      sm.w.push_back(r.f64());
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
