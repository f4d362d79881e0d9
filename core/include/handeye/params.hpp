// Parameters handed to a component's on_configure: the `params:` map of its
// entry in the daemon's configuration, flattened to dotted keys, each with the
// place it came from so that an error can name file, line and key.
//
// Thread contract: used on the lifecycle thread only (not RT-safe: allocates).
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "handeye/result.hpp"

namespace handeye {

class Params {
 public:
  /// One scalar or a sequence of scalars, as text; `where` is "file:line".
  struct Entry {
    std::string key;
    std::vector<std::string> items;
    bool is_sequence = false;
    std::string where;
    bool used = false;
  };

  Params() = default;
  /// @param prefix  the key path of the params map, used in error messages
  ///                (e.g. "components.arm.params").
  explicit Params(std::string prefix, std::string where = {})
      : prefix_(std::move(prefix)), where_(std::move(where)) {}

  /// Host side: adds a scalar entry.
  void add_scalar(std::string key, std::string value, std::string where) {
    entries_.push_back({std::move(key), {std::move(value)}, false, std::move(where), false});
  }
  /// Host side: adds a sequence entry.
  void add_sequence(std::string key, std::vector<std::string> values, std::string where) {
    entries_.push_back({std::move(key), std::move(values), true, std::move(where), false});
  }

  bool has(std::string_view key) const { return find(key) != nullptr; }
  /// A list of maps (`joints:` with `- name: ...` items) is flattened as
  /// key[0].name, key[1].name, ...: how many items it has (0 when absent).
  std::size_t items(std::string_view key) const {
    std::size_t n = 0;
    for (;;) {
      const std::string head = std::string(key) + "[" + std::to_string(n) + "].";
      bool found = false;
      for (const Entry& e : entries_) found = found || e.key.compare(0, head.size(), head) == 0;
      if (!found) return n;
      ++n;
    }
  }


  /// Host side: the directory relative file parameters are resolved against
  /// (the configuration file's).
  void set_base_dir(std::string dir) { base_dir_ = std::move(dir); }
  const std::string& base_dir() const noexcept { return base_dir_; }

  /// A file path: relative paths are taken relative to base_dir().
  std::string path(std::string_view key, std::string fallback) {
    std::string p = string(key, std::move(fallback));
    if (!p.empty() && p[0] != '/' && !base_dir_.empty()) p = base_dir_ + "/" + p;
    return p;
  }

  /// A real number in [min, max]; `fallback` when the key is absent.
  double number(std::string_view key, double fallback,
                double min = -std::numeric_limits<double>::infinity(),
                double max = std::numeric_limits<double>::infinity()) {
    Entry* e = take(key);
    if (e == nullptr) return fallback;
    double v = 0;
    if (e->is_sequence || !parse_number(e->items[0], v)) {
      error(*e, "expected a number, got " + describe(*e));
      return fallback;
    }
    if (!(v >= min && v <= max)) {
      error(*e, "must be in [" + text(min) + ", " + text(max) + "], got " + e->items[0]);
      return fallback;
    }
    return v;
  }

  /// A whole number in [min, max]; `fallback` when the key is absent.
  std::int64_t integer(std::string_view key, std::int64_t fallback,
                       std::int64_t min = std::numeric_limits<std::int64_t>::min(),
                       std::int64_t max = std::numeric_limits<std::int64_t>::max()) {
    Entry* e = take(key);
    if (e == nullptr) return fallback;
    std::int64_t v = 0;
    if (e->is_sequence || !parse_integer(e->items[0], v)) {
      error(*e, "expected a whole number, got " + describe(*e));
      return fallback;
    }
    if (v < min || v > max) {
      error(*e, "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
                    e->items[0]);
      return fallback;
    }
    return v;
  }

  /// true/false; `fallback` when the key is absent.
  bool boolean(std::string_view key, bool fallback) {
    Entry* e = take(key);
    if (e == nullptr) return fallback;
    if (!e->is_sequence && (e->items[0] == "true" || e->items[0] == "false")) {
      return e->items[0] == "true";
    }
    error(*e, "expected true or false, got " + describe(*e));
    return fallback;
  }

  /// Any scalar as text; `fallback` when the key is absent.
  std::string string(std::string_view key, std::string fallback) {
    Entry* e = take(key);
    if (e == nullptr) return fallback;
    if (e->is_sequence) {
      error(*e, "expected a single value, got a sequence");
      return fallback;
    }
    return e->items[0];
  }

  /// A sequence of numbers, each in [min, max]; `fallback` when absent.
  std::vector<double> numbers(std::string_view key, std::vector<double> fallback,
                              double min = -std::numeric_limits<double>::infinity(),
                              double max = std::numeric_limits<double>::infinity()) {
    Entry* e = take(key);
    if (e == nullptr) return fallback;
    if (!e->is_sequence) {
      error(*e, "expected a sequence of numbers, got " + describe(*e));
      return fallback;
    }
    std::vector<double> out;
    out.reserve(e->items.size());
    for (std::size_t i = 0; i < e->items.size(); ++i) {
      double v = 0;
      if (!parse_number(e->items[i], v)) {
        error(*e, "item " + std::to_string(i) + ": expected a number, got '" + e->items[i] + "'");
        return fallback;
      }
      if (!(v >= min && v <= max)) {
        error(*e, "item " + std::to_string(i) + ": must be in [" + text(min) + ", " + text(max) +
                      "], got " + e->items[i]);
        return fallback;
      }
      out.push_back(v);
    }
    return out;
  }

  /// One number or a sequence of them, each in [min, max]: a single value
  /// gives a one-element list (`init_D: 50` or `init_D: [50, 0, 0, 50]`).
  /// `fallback` when absent.
  std::vector<double> number_or_numbers(std::string_view key, std::vector<double> fallback,
                                        double min = -std::numeric_limits<double>::infinity(),
                                        double max = std::numeric_limits<double>::infinity()) {
    const Entry* e = find(key);
    if (e == nullptr) return fallback;
    if (e->is_sequence) return numbers(key, std::move(fallback), min, max);
    return {number(key, fallback.empty() ? 0.0 : fallback[0], min, max)};
  }

  /// A sequence of strings; `fallback` when absent.
  std::vector<std::string> strings(std::string_view key, std::vector<std::string> fallback) {
    Entry* e = take(key);
    if (e == nullptr) return fallback;
    if (!e->is_sequence) {
      error(*e, "expected a sequence, got " + describe(*e));
      return fallback;
    }
    return e->items;
  }

  /// Records an error about `key` found by the component's own checks
  /// (for instance two sequences of different length).
  void fail(std::string_view key, const std::string& what) {
    if (const Entry* e = find(key)) {
      error(*e, what);
    } else {
      errors_.push_back(where_prefix(where_) + qualified(key) + ": " + what);
    }
  }

  /// Unknown keys become errors; returns every error as one failure, each on
  /// its own line as "file:line: key: what is wrong".
  Result finish() {
    for (const Entry& e : entries_) {
      if (!e.used) error(e, "unknown key");
    }
    if (errors_.empty()) return Result::success();
    std::string all;
    for (const std::string& m : errors_) {
      if (!all.empty()) all += '\n';
      all += m;
    }
    return Result::failure(all);
  }

  const std::vector<std::string>& errors() const noexcept { return errors_; }
  const std::vector<Entry>& entries() const noexcept { return entries_; }

 private:
  const Entry* find(std::string_view key) const {
    for (const Entry& e : entries_) {
      if (e.key == key) return &e;
    }
    return nullptr;
  }
  Entry* take(std::string_view key) {
    for (Entry& e : entries_) {
      if (e.key == key) {
        e.used = true;
        return &e;
      }
    }
    return nullptr;
  }
  static std::string where_prefix(const std::string& where) {
    return where.empty() ? std::string() : where + ": ";
  }
  std::string qualified(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
  }
  void error(const Entry& e, const std::string& what) {
    errors_.push_back(where_prefix(e.where) + qualified(e.key) + ": " + what);
  }
  static std::string describe(const Entry& e) {
    return e.is_sequence ? std::string("a sequence") : "'" + e.items[0] + "'";
  }
  static std::string text(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }
  static bool parse_number(const std::string& s, double& out) {
    const char* end = s.data() + s.size();
    auto [p, ec] = std::from_chars(s.data(), end, out);
    return ec == std::errc() && p == end && std::isfinite(out);
  }
  static bool parse_integer(const std::string& s, std::int64_t& out) {
    const char* end = s.data() + s.size();
    auto [p, ec] = std::from_chars(s.data(), end, out);
    return ec == std::errc() && p == end;
  }

  std::string prefix_;
  std::string where_;
  std::string base_dir_;
  std::vector<Entry> entries_;
  std::vector<std::string> errors_;
};

}  // namespace handeye
