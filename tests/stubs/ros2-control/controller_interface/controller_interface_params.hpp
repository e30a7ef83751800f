// STUB of ros2_control's controller_interface (https://github.com/ros-controls/ros2_control) for gac's tests only.
// Source: controller_interface/include/controller_interface/controller_interface_params.hpp of ros2_control 6.8.0+
// (commit 53b9999d19908a00403739e59b894b6d95de2f36, 2026-08-07), Apache-2.0. Copied.
#pragma once
#include <string>
#include <unordered_map>

#include "joint_limits/joint_limits.hpp"
#include "rclcpp/node_options.hpp"

namespace controller_interface {
struct ControllerInterfaceParams {
  ControllerInterfaceParams() = default;

  std::string controller_name = "";
  std::string robot_description = "";
  unsigned int update_rate = 0;
  unsigned int controller_manager_update_rate = 0;

  std::string node_namespace = "";
  rclcpp::NodeOptions node_options = rclcpp::NodeOptions();

  std::unordered_map<std::string, joint_limits::JointLimits> hard_joint_limits = {};
  std::unordered_map<std::string, joint_limits::SoftJointLimits> soft_joint_limits = {};
};
}  // namespace controller_interface
