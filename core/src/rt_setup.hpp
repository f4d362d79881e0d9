// Real-time process and thread settings, applied where permitted and
// reported as warnings where not (an ordinary user gets EPERM for SCHED_FIFO
// and mlockall; the daemon runs anyway).
//
// Thread contract: setup thread only, before the RT path starts.
#pragma once

#include <pthread.h>

#include <string>
#include <vector>

namespace handeye {

struct RtSettings;

/// SCHED_FIFO priority and CPU affinity for `thread`.
void apply_thread_settings(pthread_t thread, const RtSettings& settings,
                           std::vector<std::string>& warnings);
/// mlockall(MCL_CURRENT | MCL_FUTURE): no page faults on the RT path later.
void lock_memory(std::vector<std::string>& warnings);
/// Touches the stack the RT thread will use, so it is resident.
void prefault_stack() noexcept;
void set_thread_name(pthread_t thread, const char* name) noexcept;

}  // namespace handeye
