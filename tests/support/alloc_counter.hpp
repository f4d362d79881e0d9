// Counts heap calls (malloc, free and friends, and so every operator new and
// delete) made by threads marked as tracked while the counter is armed. Link
// alloc_counter.cpp into a test binary to interpose the allocator for the
// whole process, shared objects and plugins included.
#pragma once

namespace handeye::test {

void track_this_thread(bool on) noexcept;
void arm_alloc_counter(bool on) noexcept;
long alloc_count() noexcept;
void reset_alloc_count() noexcept;

}  // namespace handeye::test
