// Wall-clock stopwatch helpers shared by the timed stages (tracker, mapper, merge).
#pragma once

#include <chrono>

namespace mavcore {

// Milliseconds of steady_clock time elapsed since `since`.
inline double MillisSince(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

}  // namespace mavcore
