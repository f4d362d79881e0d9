#include "rt_setup.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

#include "executive.hpp"

namespace handeye {

void apply_thread_settings(pthread_t thread, const RtSettings& settings,
                           std::vector<std::string>& warnings) {
  if (settings.priority > 0) {
    sched_param sp{};
    sp.sched_priority = settings.priority;
    const int rc = pthread_setschedparam(thread, SCHED_FIFO, &sp);
    if (rc != 0) {
      warnings.push_back("SCHED_FIFO priority " + std::to_string(settings.priority) +
                         " not granted (" + std::strerror(rc) +
                         "): the RT thread runs under SCHED_OTHER; grant LimitRTPRIO or "
                         "CAP_SYS_NICE for real-time scheduling");
    }
  }
  if (settings.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(settings.cpu), &set);
    const int rc = pthread_setaffinity_np(thread, sizeof(set), &set);
    if (rc != 0) {
      warnings.push_back("CPU affinity to CPU " + std::to_string(settings.cpu) + " not granted (" +
                         std::strerror(rc) + "): the RT thread may run on any CPU");
    }
  }
}

void lock_memory(std::vector<std::string>& warnings) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    const int e = errno;
    warnings.push_back(std::string("mlockall not granted (") + std::strerror(e) +
                       "): pages may fault on the RT path; grant LimitMEMLOCK=infinity");
  }
}

void prefault_stack() noexcept {
  constexpr std::size_t kBytes = std::size_t{128} * 1024;
  volatile unsigned char buffer[kBytes];
  for (std::size_t i = 0; i < kBytes; i += 4096) buffer[i] = 0;
  asm volatile("" : : "r"(buffer) : "memory");  // keep the touched pages
}

void set_thread_name(pthread_t thread, const char* name) noexcept {
  pthread_setname_np(thread, name);
}

}  // namespace handeye
