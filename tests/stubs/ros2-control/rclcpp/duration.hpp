// STUB of rclcpp (https://github.com/ros2/rclcpp) for gac's compile and replay tests only (tests/test_glue_ros2.py).
// Source: rclcpp/include/rclcpp/duration.hpp of rclcpp 29.3.0, commit a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5
// (2024-12-20), Apache-2.0. Only the declarations gac's generated ros2_control controller (and the test's fake
// controller manager) use, signatures copied; implemented inline here (the real ones are in rclcpp's library).
#pragma once
#include <chrono>
#include <cstdint>

namespace rclcpp {
using rcl_duration_value_t = int64_t;  // rcl/time.h: typedef rcutils_duration_value_t rcl_duration_value_t (int64_t)

class Duration {
 public:
  Duration(int32_t seconds, uint32_t nanoseconds) : ns_(static_cast<int64_t>(seconds) * 1000000000LL + nanoseconds) {}
  explicit Duration(std::chrono::nanoseconds nanoseconds) : ns_(nanoseconds.count()) {}
  template <class Rep, class Period>
  Duration(const std::chrono::duration<Rep, Period>& duration)  // NOLINT(runtime/explicit)
      : Duration(std::chrono::duration_cast<std::chrono::nanoseconds>(duration)) {}
  Duration(const Duration& rhs) = default;
  Duration& operator=(const Duration& rhs) = default;
  bool operator==(const rclcpp::Duration& rhs) const { return ns_ == rhs.ns_; }
  bool operator<(const rclcpp::Duration& rhs) const { return ns_ < rhs.ns_; }
  Duration operator+(const rclcpp::Duration& rhs) const { return Duration(std::chrono::nanoseconds(ns_ + rhs.ns_)); }
  rcl_duration_value_t nanoseconds() const { return ns_; }
  double seconds() const { return static_cast<double>(ns_) * 1e-9; }  // real: std::chrono::duration<double>(ns)
  static Duration from_seconds(double seconds) {
    return Duration(std::chrono::nanoseconds(static_cast<int64_t>(seconds * 1e9)));
  }
  static Duration from_nanoseconds(rcl_duration_value_t nanoseconds) {
    return Duration(std::chrono::nanoseconds(nanoseconds));
  }

 private:
  Duration() = default;
  int64_t ns_ = 0;
};
}  // namespace rclcpp
