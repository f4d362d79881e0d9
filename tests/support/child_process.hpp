// Real processes for integration tests: the daemon started as a child, and
// a systemd notification socket to hear what it tells its service manager.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace handeye::test {

class ChildProcess {
 public:
  /// Starts argv[0] with argv; stdout and stderr go to `output_path`.
  /// `env` entries ("KEY=value") are added to the environment.
  ChildProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env,
               const std::string& output_path);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const noexcept { return pid_; }
  void signal(int sig) const;
  /// Stops the child with SIGSTOP and returns once every thread of it has
  /// stopped (kill() returns before the group stop is done: a thread that is
  /// running, or is scheduled first, can still act on what arrives).
  /// False if it has not stopped within `timeout`.
  bool stop(std::chrono::milliseconds timeout);
  /// Continues a child stopped by stop().
  void resume() const;
  /// Exit code, or 128 + signal if killed; nullopt if still running after
  /// `timeout`.
  std::optional<int> wait(std::chrono::milliseconds timeout);

 private:
  /// waitpid's status for the child (WNOHANG | options), polled until it
  /// reports one or `timeout` passes; an end marks the child reaped.
  std::optional<int> wait_status(int options, std::chrono::milliseconds timeout);

  pid_t pid_ = -1;
  bool reaped_ = false;
};

/// Runs a command to completion; returns its exit code and fills `output`.
int run_command(const std::vector<std::string>& argv, std::string& output,
                std::chrono::milliseconds timeout = std::chrono::seconds(60));

/// An AF_UNIX datagram socket standing in for systemd's NOTIFY_SOCKET.
class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path);
  ~NotifySocket();
  const std::string& path() const noexcept { return path_; }
  /// The next datagram, or nullopt after `timeout`.
  std::optional<std::string> receive(std::chrono::milliseconds timeout);
  /// Waits for a datagram containing `needle`; collects all seen into `seen`.
  bool wait_for(const std::string& needle, std::chrono::milliseconds timeout,
                std::vector<std::string>* seen = nullptr);

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace handeye::test
