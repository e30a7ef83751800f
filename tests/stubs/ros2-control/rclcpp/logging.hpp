// STUB of rclcpp (https://github.com/ros2/rclcpp) for gac's compile and replay tests only (tests/test_glue_ros2.py).
// Source: rclcpp/resource/logging.hpp.em (generated rclcpp/logging.hpp) of rclcpp 29.3.0, commit
// a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5 (2024-12-20), Apache-2.0. The plain RCLCPP_<SEVERITY>(logger, ...)
// macros as generated: the same static_assert on the logger's type, and the printf-style format checked as
// rcutils_log checks it (RCUTILS_ATTRIBUTE_PRINTF_FORMAT(4, 5) in rcutils/logging.h), so a format mistake fails
// -Wall -Werror as it does with the real headers. Messages go to stderr.
#pragma once
#include <cstdarg>
#include <cstdio>
#include <type_traits>

#include "rclcpp/logger.hpp"

namespace rclcpp {
namespace stub {
__attribute__((format(printf, 3, 4))) inline void log(const char* severity, const char* name, const char* format, ...) {
  va_list args;
  va_start(args, format);
  std::fprintf(stderr, "[%s] [%s]: ", severity, name ? name : "");
  std::vfprintf(stderr, format, args);
  std::fprintf(stderr, "\n");
  va_end(args);
}
}  // namespace stub
}  // namespace rclcpp

#define RCLCPP_STUB_LOG(severity, logger, ...)                                                             \
  do {                                                                                                     \
    static_assert(::std::is_same<typename std::remove_cv_t<typename std::remove_reference_t<decltype(logger)>>, \
                                 typename ::rclcpp::Logger>::value,                                        \
                  "First argument to logging macros must be an rclcpp::Logger");                          \
    ::rclcpp::stub::log(severity, (logger).get_name(), __VA_ARGS__);                                      \
  } while (0)
#define RCLCPP_DEBUG(logger, ...) RCLCPP_STUB_LOG("DEBUG", logger, __VA_ARGS__)
#define RCLCPP_INFO(logger, ...) RCLCPP_STUB_LOG("INFO", logger, __VA_ARGS__)
#define RCLCPP_WARN(logger, ...) RCLCPP_STUB_LOG("WARN", logger, __VA_ARGS__)
#define RCLCPP_ERROR(logger, ...) RCLCPP_STUB_LOG("ERROR", logger, __VA_ARGS__)
#define RCLCPP_FATAL(logger, ...) RCLCPP_STUB_LOG("FATAL", logger, __VA_ARGS__)
