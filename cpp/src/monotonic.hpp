// CLOCK_MONOTONIC in nanoseconds and a sleep to an absolute deadline on it: the one clock of
// the session host's loop and the virtual device's (real time: neither allocates nor throws).
#ifndef ARMWEIGHT_SRC_MONOTONIC_HPP
#define ARMWEIGHT_SRC_MONOTONIC_HPP

#include <time.h>

#include <cerrno>
#include <cstdint>

namespace armweight::monotonic {

constexpr std::int64_t kNs = 1000000000;

inline std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNs + ts.tv_nsec;
}

//! Sleep until `deadline_ns` on CLOCK_MONOTONIC (resumed after a signal).
inline void sleep_until(std::int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNs);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNs);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace armweight::monotonic

#endif  // ARMWEIGHT_SRC_MONOTONIC_HPP
