// STUB of rcl_interfaces (https://github.com/ros2/rcl_interfaces) for gac's compile and replay tests only.
// Source: rcl_interfaces/msg/ParameterDescriptor.msg (the generated C++ struct
// rcl_interfaces::msg::ParameterDescriptor), rcl_interfaces 2.x as used by rclcpp 29.3.0; Apache-2.0. Only the
// fields a node's declare_parameter() default argument needs.
#pragma once
#include <string>

namespace rcl_interfaces {
namespace msg {
struct ParameterDescriptor {
  std::string name;
  uint8_t type = 0;
  std::string description;
  std::string additional_constraints;
  bool read_only = false;
  bool dynamic_typing = false;
};
}  // namespace msg
}  // namespace rcl_interfaces
