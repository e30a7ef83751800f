// STUB of ros2_control's hardware_interface (https://github.com/ros-controls/ros2_control) for gac's tests only.
// Source: hardware_interface/include/hardware_interface/types/hardware_interface_type_values.hpp of ros2_control
// 6.8.0+ (commit 53b9999d19908a00403739e59b894b6d95de2f36, 2026-08-07), Apache-2.0. The interface-name constants, copied.
#pragma once

namespace hardware_interface {
constexpr char HW_IF_POSITION[] = "position";
constexpr char HW_IF_VELOCITY[] = "velocity";
constexpr char HW_IF_ACCELERATION[] = "acceleration";
constexpr char HW_IF_EFFORT[] = "effort";
constexpr char HW_IF_TORQUE[] = "torque";
constexpr char HW_IF_FORCE[] = "force";
constexpr char HW_IF_CURRENT[] = "current";
constexpr char HW_IF_TEMPERATURE[] = "temperature";
}  // namespace hardware_interface
