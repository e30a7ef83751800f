// STUB of rclcpp (https://github.com/ros2/rclcpp) for gac's compile and replay tests only (tests/test_glue_ros2.py).
// Source: rclcpp/include/rclcpp/time.hpp of rclcpp 29.3.0, commit a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5
// (2024-12-20), Apache-2.0. Only the declarations used, signatures copied; implemented inline here.
#pragma once
#include <cstdint>

#include "rclcpp/duration.hpp"

// rcl/time.h
typedef enum rcl_clock_type_e { RCL_CLOCK_UNINITIALIZED = 0, RCL_ROS_TIME, RCL_SYSTEM_TIME, RCL_STEADY_TIME } rcl_clock_type_t;

namespace rclcpp {
using rcl_time_point_value_t = int64_t;

class Time {
 public:
  Time(int32_t seconds, uint32_t nanoseconds, rcl_clock_type_t clock_type = RCL_SYSTEM_TIME)
      : ns_(static_cast<int64_t>(seconds) * 1000000000LL + nanoseconds), clock_type_(clock_type) {}
  explicit Time(int64_t nanoseconds = 0, rcl_clock_type_t clock_type = RCL_SYSTEM_TIME)
      : ns_(nanoseconds), clock_type_(clock_type) {}
  Time(const Time& rhs) = default;
  virtual ~Time() = default;
  Time& operator=(const Time& rhs) = default;
  Time operator+(const rclcpp::Duration& rhs) const { return Time(ns_ + rhs.nanoseconds(), clock_type_); }
  Duration operator-(const rclcpp::Time& rhs) const { return Duration::from_nanoseconds(ns_ - rhs.ns_); }
  rcl_time_point_value_t nanoseconds() const { return ns_; }
  double seconds() const { return static_cast<double>(ns_) * 1e-9; }
  rcl_clock_type_t get_clock_type() const { return clock_type_; }

 private:
  int64_t ns_;
  rcl_clock_type_t clock_type_;
};
}  // namespace rclcpp
