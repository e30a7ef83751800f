// STUB of ros2_control's joint_limits (https://github.com/ros-controls/ros2_control) for gac's tests only.
// Source: joint_limits/include/joint_limits/joint_limits.hpp of ros2_control 6.8.0+ (commit 53b9999d19908a00403739e59b894b6d95de2f36, 2026-08-07),
// Apache-2.0. Only the two structs ControllerInterfaceParams holds (their fields are not used by gac's controller).
#pragma once

namespace joint_limits {
struct JointLimits {
  double min_position = 0.0, max_position = 0.0, max_velocity = 0.0, max_acceleration = 0.0, max_deceleration = 0.0,
         max_jerk = 0.0, max_effort = 0.0;
  bool has_position_limits = false, has_velocity_limits = false, has_acceleration_limits = false,
       has_deceleration_limits = false, has_jerk_limits = false, has_effort_limits = false, angle_wraparound = false;
};
struct SoftJointLimits {
  double min_position = 0.0, max_position = 0.0, k_position = 0.0, k_velocity = 0.0;
};
}  // namespace joint_limits
