// STUB of rclcpp_lifecycle (https://github.com/ros2/rclcpp) for gac's compile and replay tests only.
// Source: rclcpp_lifecycle/include/rclcpp_lifecycle/lifecycle_node.hpp and lifecycle_node_impl.hpp of rclcpp 29.3.0,
// commit a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5 (2024-12-20), Apache-2.0. Only the parameter, name, logger and
// state declarations gac's controller (and the fake controller manager) use, signatures copied; the non-template
// members are implemented by the fake (tests/stubs/ros2-control/fake_controller_manager.cpp) with the real rules:
// get_parameter() of an undeclared name throws ParameterNotDeclaredException, declaring twice throws
// ParameterAlreadyDeclaredException, an override of another type than the default's throws
// InvalidParameterTypeException.
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "rcl_interfaces/msg/parameter_descriptor.hpp"
#include "rclcpp/exceptions.hpp"
#include "rclcpp/logger.hpp"
#include "rclcpp/node_options.hpp"
#include "rclcpp/parameter.hpp"
#include "rclcpp/parameter_value.hpp"
#include "rclcpp_lifecycle/node_interfaces/lifecycle_node_interface.hpp"
#include "rclcpp_lifecycle/state.hpp"

namespace rclcpp_lifecycle {
class LifecycleNode : public node_interfaces::LifecycleNodeInterface, public std::enable_shared_from_this<LifecycleNode> {
 public:
  LifecycleNode(const std::string& node_name, const std::string& namespace_,
                const rclcpp::NodeOptions& options = rclcpp::NodeOptions(), bool enable_communication_interface = true);
  virtual ~LifecycleNode();
  const char* get_name() const;
  const char* get_namespace() const;
  rclcpp::Logger get_logger() const;

  const rclcpp::ParameterValue& declare_parameter(
      const std::string& name, const rclcpp::ParameterValue& default_value,
      const rcl_interfaces::msg::ParameterDescriptor& parameter_descriptor = rcl_interfaces::msg::ParameterDescriptor(),
      bool ignore_override = false);
  template <typename ParameterT>
  auto declare_parameter(
      const std::string& name, const ParameterT& default_value,
      const rcl_interfaces::msg::ParameterDescriptor& parameter_descriptor = rcl_interfaces::msg::ParameterDescriptor(),
      bool ignore_override = false) {
    return this->declare_parameter(name, rclcpp::ParameterValue(default_value), parameter_descriptor, ignore_override)
        .get<ParameterT>();
  }
  bool has_parameter(const std::string& name) const;
  rclcpp::Parameter get_parameter(const std::string& name) const;
  bool get_parameter(const std::string& name, rclcpp::Parameter& parameter) const;
  template <typename ParameterT>
  bool get_parameter(const std::string& name, ParameterT& parameter) const {
    rclcpp::Parameter p;
    if (!get_parameter(name, p)) return false;
    parameter = p.get_value<ParameterT>();
    return true;
  }
  const State& get_current_state() const;

  // the fake's own (not in the real header): the state the fake controller manager moved the node to
  void stub_set_state(const State& state);

 private:
  std::string name_, namespace_;
  rclcpp::NodeOptions options_;
  std::map<std::string, rclcpp::Parameter> parameters_;
  State state_;
};
}  // namespace rclcpp_lifecycle
