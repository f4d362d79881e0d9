#include "lwpr_xml.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <vector>

#include "handeye/files.hpp"

namespace handeye::lwpr {
namespace {

// A minimal reader for the reference's XML: elements with attributes and
// numeric text, no mixed content that matters.
struct Element {
  std::string tag;
  std::map<std::string, std::string> attrs;
  std::vector<double> numbers;  // the text content, as numbers
  std::vector<Element> children;
  int line = 0;
};

class XmlReader {
 public:
  XmlReader(const std::string& text, std::string name) : t_(text), name_(std::move(name)) {}

  bool parse(Element& root) {
    skip_prolog();
    if (!element(root)) return false;
    return true;
  }
  const std::string& error() const { return error_; }

 private:
  bool fail(const std::string& what) {
    if (error_.empty()) error_ = name_ + ":" + std::to_string(line()) + ": " + what;
    return false;
  }
  int line() const {
    int n = 1;
    for (std::size_t i = 0; i < pos_ && i < t_.size(); ++i) n += t_[i] == '\n' ? 1 : 0;
    return n;
  }
  void skip_space() {
    while (pos_ < t_.size() && std::isspace(static_cast<unsigned char>(t_[pos_]))) ++pos_;
  }
  void skip_prolog() {
    for (;;) {
      skip_space();
      if (t_.compare(pos_, 5, "<?xml") == 0 || t_.compare(pos_, 2, "<!") == 0) {
        const std::size_t end = t_.find('>', pos_);
        pos_ = end == std::string::npos ? t_.size() : end + 1;
      } else {
        return;
      }
    }
  }
  bool element(Element& e) {
    skip_space();
    if (pos_ >= t_.size() || t_[pos_] != '<') return fail("expected an element");
    e.line = line();
    ++pos_;
    const std::size_t name_end = t_.find_first_of(" \t\r\n/>", pos_);
    if (name_end == std::string::npos) return fail("unterminated tag");
    e.tag = t_.substr(pos_, name_end - pos_);
    pos_ = name_end;
    for (;;) {
      skip_space();
      if (pos_ >= t_.size()) return fail("unterminated tag <" + e.tag + ">");
      if (t_[pos_] == '/') {
        if (t_.compare(pos_, 2, "/>") != 0) return fail("bad tag <" + e.tag + ">");
        pos_ += 2;
        return true;
      }
      if (t_[pos_] == '>') {
        ++pos_;
        break;
      }
      const std::size_t eq = t_.find('=', pos_);
      if (eq == std::string::npos) return fail("bad attribute in <" + e.tag + ">");
      std::string key = t_.substr(pos_, eq - pos_);
      while (!key.empty() && std::isspace(static_cast<unsigned char>(key.back()))) key.pop_back();
      pos_ = eq + 1;
      skip_space();
      if (pos_ >= t_.size() || (t_[pos_] != '\'' && t_[pos_] != '"')) {
        return fail("attribute " + key + " of <" + e.tag + "> is not quoted");
      }
      const char q = t_[pos_++];
      const std::size_t close = t_.find(q, pos_);
      if (close == std::string::npos) return fail("unterminated attribute " + key);
      e.attrs[key] = t_.substr(pos_, close - pos_);
      pos_ = close + 1;
    }
    // Content: child elements and numbers, up to </tag>.
    for (;;) {
      skip_space();
      if (pos_ >= t_.size()) return fail("<" + e.tag + "> is never closed");
      if (t_.compare(pos_, 2, "</") == 0) {
        const std::size_t end = t_.find('>', pos_);
        if (end == std::string::npos) return fail("unterminated closing tag");
        const std::string closing = t_.substr(pos_ + 2, end - pos_ - 2);
        if (closing != e.tag) return fail("</" + closing + "> closes <" + e.tag + ">");
        pos_ = end + 1;
        return true;
      }
      if (t_.compare(pos_, 4, "<!--") == 0) {
        const std::size_t end = t_.find("-->", pos_);
        pos_ = end == std::string::npos ? t_.size() : end + 3;
        continue;
      }
      if (t_[pos_] == '<') {
        e.children.emplace_back();
        if (!element(e.children.back())) return false;
        continue;
      }
      const char* begin = t_.c_str() + pos_;
      char* end = nullptr;
      const double v = std::strtod(begin, &end);
      if (end == begin)
        return fail("'" + t_.substr(pos_, 12) + "' in <" + e.tag + "> is not a number");
      e.numbers.push_back(v);
      pos_ += static_cast<std::size_t>(end - begin);
    }
  }

  const std::string& t_;
  std::string name_;
  std::size_t pos_ = 0;
  std::string error_;
};

std::string attr(const Element& e, const std::string& key) {
  auto it = e.attrs.find(key);
  return it == e.attrs.end() ? std::string() : it->second;
}

// The named values of an element's children: name -> element.
std::map<std::string, const Element*> named(const Element& e) {
  std::map<std::string, const Element*> out;
  for (const Element& c : e.children) {
    auto it = c.attrs.find("name");
    if (it != c.attrs.end()) out[it->second] = &c;
  }
  return out;
}

class Builder {
 public:
  Builder(std::string name) : name_(std::move(name)) {}
  const std::string& error() const { return error_; }
  bool ok() const { return error_.empty(); }

  // Values of a named child, reordered from the file's rows to column-major.
  std::vector<double> values(const std::map<std::string, const Element*>& m, const Element& parent,
                             const std::string& key, std::size_t rows, std::size_t cols) {
    auto it = m.find(key);
    if (it == m.end()) {
      fail(parent.line, "<" + parent.tag + "> has no '" + key + "'");
      return std::vector<double>(rows * cols, 0.0);
    }
    const Element& e = *it->second;
    if (e.numbers.size() != rows * cols) {
      fail(e.line, "'" + key + "' has " + std::to_string(e.numbers.size()) + " values, expected " +
                       std::to_string(rows * cols));
      return std::vector<double>(rows * cols, 0.0);
    }
    std::vector<double> out(rows * cols);
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t c = 0; c < cols; ++c) out[r + c * rows] = e.numbers[r * cols + c];
    }
    return out;
  }
  double value(const std::map<std::string, const Element*>& m, const Element& parent,
               const std::string& key) {
    return values(m, parent, key, 1, 1)[0];
  }
  void fail(int line, const std::string& what) {
    if (error_.empty()) error_ = name_ + ":" + std::to_string(line) + ": " + what;
  }

 private:
  std::string name_;
  std::string error_;
};

}  // namespace

std::unique_ptr<Model> parse_reference_xml(const std::string& text, const std::string& name,
                                           std::string& error) {
  Element root;
  XmlReader reader(text, name);
  if (!reader.parse(root)) {
    error = reader.error();
    return nullptr;
  }
  if (root.tag != "LWPR") {
    error =
        name + ":" + std::to_string(root.line) + ": not an LWPR model (root <" + root.tag + ">)";
    return nullptr;
  }
  Builder b(name);
  const int n_in = std::atoi(attr(root, "nIn").c_str());
  const int n_out = std::atoi(attr(root, "nOut").c_str());
  if (n_in < 1 || n_in > 4096 || n_out < 1 || n_out > 4096) {
    error = name + ":" + std::to_string(root.line) + ": implausible nIn/nOut";
    return nullptr;
  }
  const auto n = static_cast<std::size_t>(n_in);
  const auto top = named(root);
  Parameters p;
  p.n_in = n_in;
  p.n_out = n_out;
  p.kernel = attr(root, "kernel") == "BiSquare" ? Kernel::bisquare : Kernel::gaussian;
  p.diag_only = b.value(top, root, "diag_only") != 0;
  p.update_D = b.value(top, root, "update_D") != 0;
  p.meta = b.value(top, root, "meta") != 0;
  p.meta_rate = b.value(top, root, "meta_rate");
  p.penalty = b.value(top, root, "penalty");
  p.init_alpha = b.values(top, root, "init_alpha", n, n);
  p.norm_in = b.values(top, root, "norm_in", n, 1);
  p.norm_out = b.values(top, root, "norm_out", static_cast<std::size_t>(n_out), 1);
  p.init_D = b.values(top, root, "init_D", n, n);
  p.w_gen = b.value(top, root, "w_gen");
  p.w_prune = b.value(top, root, "w_prune");
  p.init_lambda = b.value(top, root, "init_lambda");
  p.final_lambda = b.value(top, root, "final_lambda");
  p.tau_lambda = b.value(top, root, "tau_lambda");
  p.init_S2 = b.value(top, root, "init_S2");
  p.add_threshold = b.value(top, root, "add_threshold");
  const double samples = b.value(top, root, "n_data");
  std::vector<SubModel> subs(static_cast<std::size_t>(n_out));
  int seen = 0;
  for (const Element& sm_el : root.children) {
    if (sm_el.tag != "SubModel") continue;
    const int d = std::atoi(attr(sm_el, "out_dim").c_str());
    if (d < 0 || d >= n_out) {
      b.fail(sm_el.line, "SubModel out_dim " + std::to_string(d) + " is outside nOut");
      break;
    }
    ++seen;
    SubModel& sm = subs[static_cast<std::size_t>(d)];
    const auto sm_named = named(sm_el);
    sm.n_pruned = static_cast<int>(b.value(sm_named, sm_el, "n_pruned"));
    for (const Element& rf_el : sm_el.children) {
      if (rf_el.tag != "ReceptiveField") continue;
      const int reg = std::atoi(attr(rf_el, "nReg").c_str());
      if (reg < 1 || reg > n_in) {
        b.fail(rf_el.line, "nReg " + std::to_string(reg) + " is not in [1, nIn]");
        break;
      }
      const auto R = static_cast<std::size_t>(reg);
      const auto f = named(rf_el);
      ReceptiveField rf;
      rf.n_reg = reg;
      rf.D = b.values(f, rf_el, "D", n, n);
      rf.M = b.values(f, rf_el, "M", n, n);
      rf.alpha = b.values(f, rf_el, "alpha", n, n);
      rf.beta0 = b.value(f, rf_el, "beta0");
      rf.beta = b.values(f, rf_el, "beta", R, 1);
      rf.c = b.values(f, rf_el, "c", n, 1);
      rf.SXresYres = b.values(f, rf_el, "SXresYres", n, R);
      rf.SSs2 = b.values(f, rf_el, "SSs2", R, 1);
      rf.SSYres = b.values(f, rf_el, "SSYres", R, 1);
      rf.SSXres = b.values(f, rf_el, "SSXres", n, R);
      rf.U = b.values(f, rf_el, "U", n, R);
      rf.P = b.values(f, rf_el, "P", n, R);
      rf.H = b.values(f, rf_el, "H", R, 1);
      rf.r = b.values(f, rf_el, "r", R, 1);
      rf.h = b.values(f, rf_el, "h", n, n);
      rf.b = b.values(f, rf_el, "b", n, n);
      rf.sum_w = b.values(f, rf_el, "sum_w", R, 1);
      rf.sum_e_cv2 = b.values(f, rf_el, "sum_e_cv2", R, 1);
      rf.sum_e2 = b.value(f, rf_el, "sum_e2");
      rf.SSp = b.value(f, rf_el, "SSp");
      rf.n_data = b.values(f, rf_el, "n_data", R, 1);
      rf.trustworthy = b.value(f, rf_el, "trustworthy") != 0;
      rf.lambda = b.values(f, rf_el, "lambda", R, 1);
      rf.mean_x = b.values(f, rf_el, "mean_x", n, 1);
      rf.var_x = b.values(f, rf_el, "var_x", n, 1);
      sm.w.push_back(b.value(f, rf_el, "w"));
      rf.s = b.values(f, rf_el, "s", R, 1);
      sm.rfs.push_back(std::move(rf));
    }
    const std::string numrfs = attr(sm_el, "numRFS");
    const int declared = numrfs.empty() ? -1 : std::atoi(numrfs.c_str());
    if (b.ok() && declared != static_cast<int>(sm.rfs.size())) {
      b.fail(sm_el.line, "numRFS says " + std::to_string(declared) + ", the file holds " +
                             std::to_string(sm.rfs.size()));
    }
  }
  if (b.ok() && seen != n_out)
    b.fail(root.line, std::to_string(seen) + " SubModels for nOut " + std::to_string(n_out));
  if (!b.ok()) {
    error = b.error();
    return nullptr;
  }
  if (const std::string bad = Model::validate(p); !bad.empty()) {
    error = name + ": parameters: " + bad;
    return nullptr;
  }
  return std::make_unique<Model>(std::move(p), std::move(subs),
                                 static_cast<std::uint64_t>(samples < 0 ? 0 : samples));
}

std::unique_ptr<Model> load_reference_xml(const std::string& path, std::string& error) {
  std::string text;
  if (const Result r = read_file(path, text); !r) {
    error = r.message();
    return nullptr;
  }
  return parse_reference_xml(text, path, error);
}

}  // namespace handeye::lwpr

namespace handeye::lwpr {
namespace {

// The reference writer's number format: fixed with 6 decimals, or
// exponential when the first value of the element is >= 1000 or below 0.01
// (and not 0) in magnitude; one format for a whole vector or matrix.
const char* format_for(double first) {
  const double a = std::fabs(first);
  return (a >= 1000 || (a != 0 && a < 0.01)) ? " %12.6e" : " %12.6f";
}

class XmlWriter {
 public:
  std::string& text() { return out_; }
  void line(int depth, const std::string& s) {
    out_.append(static_cast<std::size_t>(depth), '\t');
    out_ += s;
    out_ += '\n';
  }
  void integer(int depth, const char* name, long long v) {
    line(depth, "<integer name='" + std::string(name) + "'> " + std::to_string(v) + " </integer>");
  }
  void scalar(int depth, const char* name, double v) {
    char buf[64];
    if (v == 0) {
      std::snprintf(buf, sizeof buf, " 0.0");  // the reference's way with a zero scalar
    } else {
      std::snprintf(buf, sizeof buf, format_for(v), v);
    }
    line(depth, "<scalar name='" + std::string(name) + "'>" + buf + " </scalar>");
  }
  // `v` column-major rows x cols; written row by row.
  void matrix(int depth, const char* name, const std::vector<double>& v, std::size_t rows,
              std::size_t cols) {
    const char* fmt = format_for(v.empty() ? 0.0 : v[0]);
    if (cols == 1) {
      line(depth,
           "<vector name='" + std::string(name) + "' length='" + std::to_string(rows) + "'>");
    } else {
      line(depth, "<matrix name='" + std::string(name) + "' rows='" + std::to_string(rows) +
                      "' columns='" + std::to_string(cols) + "'>");
    }
    char buf[64];
    for (std::size_t r = 0; r < rows; ++r) {
      std::string row;
      for (std::size_t c = 0; c < cols; ++c) {
        std::snprintf(buf, sizeof buf, fmt, v[r + c * rows]);
        row += buf;
      }
      line(depth, row);
    }
    line(depth, cols == 1 ? "</vector>" : "</matrix>");
  }

 private:
  std::string out_;
};

}  // namespace

std::string to_reference_xml(const Model& m, const std::string& name) {
  const Parameters& p = m.parameters();
  const auto n = static_cast<std::size_t>(p.n_in);
  XmlWriter w;
  w.line(0, "<?xml version='1.0' encoding='US-ASCII' ?>");
  w.line(0, "<LWPR name='" + name + "' nIn='" + std::to_string(p.n_in) + "' nOut='" +
                std::to_string(p.n_out) + "' kernel='" +
                (p.kernel == Kernel::gaussian ? "Gaussian" : "BiSquare") + "'>");
  w.integer(1, "n_data", static_cast<long long>(m.samples()));
  // The model-level running statistics of the raw inputs, which learning
  // never uses, are not kept here: written as 0.
  w.matrix(1, "mean_x", std::vector<double>(n, 0.0), n, 1);
  w.matrix(1, "var_x", std::vector<double>(n, 0.0), n, 1);
  w.integer(1, "diag_only", p.diag_only ? 1 : 0);
  w.integer(1, "update_D", p.update_D ? 1 : 0);
  w.integer(1, "meta", p.meta ? 1 : 0);
  w.scalar(1, "meta_rate", p.meta_rate);
  w.scalar(1, "penalty", p.penalty);
  w.matrix(1, "init_alpha", p.init_alpha, n, n);
  w.matrix(1, "norm_in", p.norm_in, n, 1);
  w.matrix(1, "norm_out", p.norm_out, static_cast<std::size_t>(p.n_out), 1);
  w.matrix(1, "init_D", p.init_D, n, n);
  // init_M: the upper Cholesky factor of init_D.
  std::vector<double> M(n * n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    double d = p.init_D[i + i * n];
    for (std::size_t k = 0; k < i; ++k) d -= M[k + i * n] * M[k + i * n];
    M[i + i * n] = std::sqrt(std::max(d, 0.0));
    for (std::size_t j = i + 1; j < n; ++j) {
      double v = p.init_D[i + j * n];
      for (std::size_t k = 0; k < i; ++k) v -= M[k + i * n] * M[k + j * n];
      M[i + j * n] = M[i + i * n] > 0 ? v / M[i + i * n] : 0.0;
    }
  }
  w.matrix(1, "init_M", M, n, n);
  w.scalar(1, "w_gen", p.w_gen);
  w.scalar(1, "w_prune", p.w_prune);
  w.scalar(1, "init_lambda", p.init_lambda);
  w.scalar(1, "final_lambda", p.final_lambda);
  w.scalar(1, "tau_lambda", p.tau_lambda);
  w.scalar(1, "init_S2", p.init_S2);
  w.scalar(1, "add_threshold", p.add_threshold);
  for (std::size_t d = 0; d < m.sub_models().size(); ++d) {
    const SubModel& sm = m.sub_models()[d];
    w.line(1, "<SubModel out_dim='" + std::to_string(d) + "' numRFS='" +
                  std::to_string(sm.rfs.size()) + "'>");
    w.integer(2, "n_pruned", sm.n_pruned);
    for (std::size_t i = 0; i < sm.rfs.size(); ++i) {
      const ReceptiveField& rf = sm.rfs[i];
      const double activation = sm.w[i];
      const auto R = static_cast<std::size_t>(rf.n_reg);
      w.line(2, "<ReceptiveField nReg='" + std::to_string(rf.n_reg) + "'>");
      w.matrix(3, "D", rf.D, n, n);
      w.matrix(3, "M", rf.M, n, n);
      w.matrix(3, "alpha", rf.alpha, n, n);
      w.scalar(3, "beta0", rf.beta0);
      w.matrix(3, "beta", rf.beta, R, 1);
      w.matrix(3, "c", rf.c, n, 1);
      w.matrix(3, "SXresYres", rf.SXresYres, n, R);
      w.matrix(3, "SSs2", rf.SSs2, R, 1);
      w.matrix(3, "SSYres", rf.SSYres, R, 1);
      w.matrix(3, "SSXres", rf.SSXres, n, R);
      w.matrix(3, "U", rf.U, n, R);
      w.matrix(3, "P", rf.P, n, R);
      w.matrix(3, "H", rf.H, R, 1);
      w.matrix(3, "r", rf.r, R, 1);
      w.matrix(3, "h", rf.h, n, n);
      w.matrix(3, "b", rf.b, n, n);
      w.matrix(3, "sum_w", rf.sum_w, R, 1);
      w.matrix(3, "sum_e_cv2", rf.sum_e_cv2, R, 1);
      w.scalar(3, "sum_e2", rf.sum_e2);
      w.scalar(3, "SSp", rf.SSp);
      w.matrix(3, "n_data", rf.n_data, R, 1);
      w.integer(3, "trustworthy", rf.trustworthy ? 1 : 0);
      w.matrix(3, "lambda", rf.lambda, R, 1);
      w.matrix(3, "mean_x", rf.mean_x, n, 1);
      w.matrix(3, "var_x", rf.var_x, n, 1);
      w.scalar(3, "w", activation);
      w.matrix(3, "s", rf.s, R, 1);
      w.line(2, "</ReceptiveField>");
    }
    w.line(1, "</SubModel>");
  }
  w.line(0, "</LWPR>");
  return std::move(w.text());
}

std::string save_reference_xml(const Model& m, const std::string& path, const std::string& name) {
  const Result r = write_file_atomically(path, to_reference_xml(m, name));
  return r.ok() ? std::string() : r.message();
}

}  // namespace handeye::lwpr
