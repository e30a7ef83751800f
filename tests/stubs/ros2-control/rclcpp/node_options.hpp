// STUB of rclcpp (https://github.com/ros2/rclcpp) for gac's compile and replay tests only (tests/test_glue_ros2.py).
// Source: rclcpp/include/rclcpp/node_options.hpp of rclcpp 29.3.0, commit a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5
// (2024-12-20), Apache-2.0. Only the parameter overrides (how the controller_manager passes a controller's
// parameters from its YAML file), signatures copied; implemented inline here.
#pragma once
#include <string>
#include <vector>

#include "rclcpp/parameter.hpp"

namespace rclcpp {
class NodeOptions {
 public:
  NodeOptions() = default;
  virtual ~NodeOptions() = default;
  NodeOptions(const NodeOptions& other) = default;
  NodeOptions& operator=(const NodeOptions& other) = default;
  std::vector<rclcpp::Parameter>& parameter_overrides() { return overrides_; }
  const std::vector<rclcpp::Parameter>& parameter_overrides() const { return overrides_; }
  NodeOptions& parameter_overrides(const std::vector<rclcpp::Parameter>& parameter_overrides) {
    overrides_ = parameter_overrides;
    return *this;
  }
  template <typename ParameterT>
  NodeOptions& append_parameter_override(const std::string& name, const ParameterT& value) {
    this->parameter_overrides().emplace_back(name, rclcpp::ParameterValue(value));
    return *this;
  }

 private:
  std::vector<rclcpp::Parameter> overrides_;
};
}  // namespace rclcpp
