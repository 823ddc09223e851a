// Precondition checks that throw instead of aborting, so that a bad input coming
// from Python turns into a Python exception (pybind11 maps std::invalid_argument
// to ValueError and std::runtime_error to RuntimeError).
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace mavcore {

namespace detail {
[[noreturn]] inline void ThrowCheck(const char* file, int line, const char* expr,
                                    const std::string& message) {
  std::ostringstream os;
  os << message;
  if (!message.empty()) os << " ";
  os << "[check '" << expr << "' failed at " << file << ":" << line << "]";
  throw std::invalid_argument(os.str());
}
}  // namespace detail

}  // namespace mavcore

// MAVCORE_CHECK(cond, "message " << value): throws std::invalid_argument.
#define MAVCORE_CHECK(cond, msg)                                                         \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::ostringstream mavcore_check_os_;                                              \
      mavcore_check_os_ << msg;                                                          \
      ::mavcore::detail::ThrowCheck(__FILE__, __LINE__, #cond, mavcore_check_os_.str()); \
    }                                                                                    \
  } while (false)
