// What the command-line programs share for their arguments and their JSON:
// CLI11 parsing whose errors name the program, the subcommand and the option
// and end with the usage line; the words bash completes, taken from the same
// parser (`PROGRAM __complete WORD...`, used by tools/completion/handeye);
// and nlohmann-json for every JSON line written. Header-only, for programs
// only (never the RT path).
#pragma once

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace handeye::tools {

/// JSON objects keep their keys in the order written.
using Json = nlohmann::ordered_json;

/// `j` as one JSON Lines record on standard output, flushed. Text that is
/// not UTF-8 is written with U+FFFD in place of the bad bytes; NaN and
/// infinity are written as null (JSON has neither).
inline void print_json(const Json& j) {
  std::string s = j.dump(-1, ' ', false, Json::error_handler_t::replace);
  s += '\n';
  std::fputs(s.c_str(), stdout);
  std::fflush(stdout);
}

/// `x` rounded to `decimals` places, for figures whose further digits are
/// noise (the JSON then shows the short form).
inline double rounded(double x, int decimals) {
  if (!std::isfinite(x)) return x;
  const double scale = std::pow(10.0, decimals);
  return std::round(x * scale) / scale;
}

/// An App whose help and errors say "usage:" and "COMMAND", and whose
/// subcommands take their parent's options after their own name.
inline void configure(CLI::App& app) {
  auto f = std::make_shared<CLI::Formatter>();
  f->label("Usage", "usage");
  f->label("SUBCOMMAND", "COMMAND");
  f->label("SUBCOMMANDS", "COMMAND");
  f->column_width(34);
  app.formatter(f);
  app.fallthrough();
  app.option_defaults()->always_capture_default();
}

/// A positional whose default is not worth showing (a coordinate).
inline CLI::Option* no_default(CLI::Option* o) {
  return o->default_str("");
}

/// "handeye reach" for the reach subcommand of handeye.
inline std::string full_name(const CLI::App* a) {
  std::string name;
  for (; a != nullptr; a = a->get_parent()) name = a->get_name() + (name.empty() ? "" : " " + name);
  return name;
}

/// The deepest subcommand a parse reached (the App itself when none).
inline const CLI::App* deepest(const CLI::App& app) {
  const CLI::App* a = &app;
  for (;;) {
    const auto subs = a->get_subcommands();
    if (subs.empty()) return a;
    a = subs.front();
  }
}

/// The options a word after `app`'s name may be: its own, and those of
/// the parents its options fall through to.
inline std::vector<const CLI::Option*> options_in_scope(const CLI::App* app) {
  std::vector<const CLI::Option*> out;
  for (const CLI::App* a = app; a != nullptr; a = a->get_fallthrough() ? a->get_parent() : nullptr)
    for (const CLI::Option* o : a->get_options())
      if (o->nonpositional()) out.push_back(o);
  return out;
}

/// The words that may come at the last of `words` (the arguments after
/// the program's name, the last one the word being completed, perhaps
/// empty): options when it starts with '-', else subcommands; after an
/// option that takes one of a set, that set; the single word "__files"
/// where a file name or other free value goes.
inline std::vector<std::string> completions(const CLI::App& root,
                                            const std::vector<std::string>& words) {
  const CLI::App* app = &root;
  auto find_option = [&](const std::string& w) -> const CLI::Option* {
    for (const CLI::Option* o : options_in_scope(app))
      if (o->check_name(w)) return o;
    return nullptr;
  };
  bool value_next = false;
  const CLI::Option* value_of = nullptr;
  for (std::size_t i = 0; i + 1 < words.size(); ++i) {
    const std::string& w = words[i];
    if (value_next) {
      value_next = false;
      continue;
    }
    if (w.size() > 1 && w[0] == '-' && w.find('=') == std::string::npos) {
      value_of = find_option(w);
      value_next = value_of != nullptr && value_of->get_items_expected_max() > 0;
      continue;
    }
    for (const CLI::App* s : app->get_subcommands([](const CLI::App*) { return true; })) {
      if (s->check_name(w)) {
        app = s;
        break;
      }
    }
  }
  if (value_next) {
    // The choices of an option that takes one of a set ("TEXT:{a,b,c}").
    const std::string type = value_of->get_type_name();
    const auto open = type.find(":{");
    if (open == std::string::npos || type.back() != '}') return {"__files"};
    std::vector<std::string> choices;
    std::string word;
    for (char c : type.substr(open + 2, type.size() - open - 3)) {
      if (c == ',') {
        choices.push_back(word);
        word.clear();
      } else {
        word += c;
      }
    }
    choices.push_back(word);
    return choices;
  }
  const std::string cur = words.empty() ? std::string() : words.back();
  std::vector<std::string> out;
  if (!cur.empty() && cur[0] == '-') {
    for (const CLI::Option* o : options_in_scope(app))
      if (!o->get_group().empty())
        for (const std::string& n : o->get_lnames())
          if (std::find(out.begin(), out.end(), "--" + n) == out.end())
            out.push_back("--" + n);  // --help once
    return out;
  }
  for (const CLI::App* s :
       app->get_subcommands([](const CLI::App* s) { return !s->get_group().empty(); }))
    out.push_back(s->get_name());
  if (out.empty() &&
      !app->get_options([](const CLI::Option* o) { return o->get_positional(); }).empty())
    out.push_back("__files");
  return out;
}

/// The subcommands listed under "Commands" in the help.
inline void name_command_groups(CLI::App& app) {
  for (CLI::App* s : app.get_subcommands([](CLI::App*) { return true; })) {
    if (s->get_group() == "Subcommands") s->group("Commands");
    name_command_groups(*s);
  }
}

/// Parses argv into `app`: -1 to go on; else the exit status to end with,
/// 0 after --help (or a completion), 2 after a usage error, which goes to
/// standard error as "PROGRAM SUBCOMMAND: what was wrong", the usage line
/// and where the help is.
inline int parse(CLI::App& app, int argc, char** argv) {
  name_command_groups(app);
  if (argc >= 2 && std::string(argv[1]) == "__complete") {
    const std::vector<std::string> words(argv + 2, argv + argc);
    for (const std::string& w : completions(app, words)) std::printf("%s\n", w.c_str());
    return 0;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    const CLI::App* at = deepest(app);
    const std::string name = full_name(at);
    std::string what = e.what();
    // A word that is no command where one was wanted.
    if (at->get_require_subcommand_min() > 0 && at->get_subcommands().empty()) {
      // (An unknown word after a command is kept by the root, through fallthrough.)
      auto words = at->remaining();
      if (words.empty()) words = app.remaining();
      if (!words.empty() && words.front().rfind('-', 0) != 0)
        what = "unknown command '" + words.front() + "'";
    }
    const auto formatter = std::dynamic_pointer_cast<CLI::Formatter>(app.get_formatter());
    std::string usage = formatter ? formatter->make_usage(at, name) : "usage: " + name + "\n";
    while (!usage.empty() && (usage.front() == '\n')) usage.erase(0, 1);
    std::fprintf(stderr, "%s: %s\n%sRun '%s --help' for more.\n", name.c_str(), what.c_str(),
                 usage.c_str(), name.c_str());
    return 2;
  }
  return -1;
}

/// `v` in the shortest of %g's forms that gives it back.
inline std::string number_text(double v) {
  char buf[32];
  if (v == std::floor(v) && std::fabs(v) < 1e18)
    std::snprintf(buf, sizeof buf, "%.0f", v);
  else
    std::snprintf(buf, sizeof buf, "%.15g", v);
  return buf;
}

/// True when all of `s` is one number (NaN and infinity included).
inline bool all_number(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return !s.empty() && *end == '\0';
}

/// A validator: whole numbers in [lo, hi] (counts, seeds), whatever the
/// type the value is stored in.
inline CLI::Validator whole_in(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& s) -> std::string {
        double v = 0;
        if (!all_number(s, v) || !(v >= lo && v <= hi) || v != std::floor(v))
          return "'" + s + "' is not a whole number in [" + number_text(lo) + ", " +
                 number_text(hi) + "]";
        return {};
      },
      "INT in [" + number_text(lo) + ", " + number_text(hi) + "]");
}

/// A validator: a number (NaN and infinity too: what is sent is checked
/// where it is used).
inline CLI::Validator number() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        double v = 0;
        return all_number(s, v) ? std::string() : "'" + s + "' is not a number";
      },
      "NUMBER");
}

/// A validator: a finite number greater than 0 (a duration, a distance).
inline CLI::Validator positive() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        double v = 0;
        if (!all_number(s, v) || !(v > 0) || !std::isfinite(v))
          return "'" + s + "' is not a number greater than 0";
        return {};
      },
      "POSITIVE");
}

}  // namespace handeye::tools
