// What the command-line tools share: CSV text quoting and starting and
// stopping child processes (daemons, ddsperf, the figure script) with their
// output in a log file. Header-only, for tools only (not the RT path).
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/types.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

extern char** environ;

namespace handeye::tools {

#ifdef HANDEYE_SYSCONF_DIR
/// The clients' Cyclone configuration: HANDEYE_DDS_CONFIG, else the source
/// tree's etc/cyclonedds.xml when run from a build tree, else the
/// installed one.
inline std::string default_dds_config() {
  if (const char* e = std::getenv("HANDEYE_DDS_CONFIG")) return e;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto tree =
        (exe.parent_path().parent_path().parent_path() / "etc/cyclonedds.xml").lexically_normal();
    if (std::filesystem::exists(tree, ec)) return tree.string();
  }
  return HANDEYE_SYSCONF_DIR "/cyclonedds.xml";
}
#endif

/// `s` as one quoted CSV field (RFC 4180: quotes doubled), its line breaks
/// and other control characters as spaces.
inline std::string csv_text(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"')
      out += "\"\"";
    else
      out += static_cast<unsigned char>(c) < 0x20 ? ' ' : c;
  }
  return out + "\"";
}

/// Starts argv[0] (a path) with standard output and error in `log`
/// (truncated). The child's pid, or -1 when it could not be started.
inline pid_t spawn(const std::vector<std::string>& argv, const std::string& log) {
  if (argv.empty()) return -1;
  std::vector<char*> a;
  a.reserve(argv.size() + 1);
  for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = -1;
  if (posix_spawn(&pid, a[0], &fa, nullptr, a.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

/// Asks a child to stop (SIGTERM) and waits for it; its exit status as
/// waitpid gives it, or -1 for no child.
inline int stop(pid_t pid) {
  if (pid <= 0) return -1;
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

/// Waits for a child to end by itself; its exit status as waitpid gives it.
inline int wait_for(pid_t pid) {
  if (pid <= 0) return -1;
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

}  // namespace handeye::tools
