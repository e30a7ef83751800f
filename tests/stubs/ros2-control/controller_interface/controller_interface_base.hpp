// STUB of ros2_control's controller_interface (https://github.com/ros-controls/ros2_control) for gac's compile and
// replay tests only (tests/test_glue_ros2.py).
// Source: controller_interface/include/controller_interface/controller_interface_base.hpp of ros2_control 6.8.0+
// (master after the 6.8.0 tag, commit 53b9999d19908a00403739e59b894b6d95de2f36, 2026-08-07), Apache-2.0. The class's declarations copied (the pure
// virtual on_init, command/state_interface_configuration, update and the chainable ones; auto_declare as in the
// real header), without the async handler, the introspection and pal_statistics. The non-inline members
// (the real controller_interface_base.cpp) are implemented by the test's fake controller manager
// (tests/stubs/ros2-control/fake_controller_manager.cpp).
#pragma once
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "controller_interface/controller_interface_params.hpp"
#include "hardware_interface/handle.hpp"
#include "hardware_interface/loaned_command_interface.hpp"
#include "hardware_interface/loaned_state_interface.hpp"
#include "lifecycle_msgs/msg/state.hpp"
#include "rclcpp/duration.hpp"
#include "rclcpp/time.hpp"
#include "rclcpp/version.h"
#include "rclcpp_lifecycle/lifecycle_node.hpp"

namespace controller_interface {
using CallbackReturn = rclcpp_lifecycle::node_interfaces::LifecycleNodeInterface::CallbackReturn;

enum class return_type : std::uint8_t {
  OK = 0,
  ERROR = 1,
};

enum class interface_configuration_type : std::uint8_t {
  ALL = 0,
  INDIVIDUAL = 1,
  NONE = 2,
  INDIVIDUAL_BEST_EFFORT = 3,
  REGEX = 10
};

struct InterfaceConfiguration {
  interface_configuration_type type = interface_configuration_type::NONE;
  std::vector<std::string> names = {};
};

class ControllerInterfaceBase : public rclcpp_lifecycle::node_interfaces::LifecycleNodeInterface {
 public:
  ControllerInterfaceBase();
  virtual ~ControllerInterfaceBase();

  virtual InterfaceConfiguration command_interface_configuration() const = 0;
  virtual InterfaceConfiguration state_interface_configuration() const = 0;
  virtual void assign_interfaces(std::vector<hardware_interface::LoanedCommandInterface>&& command_interfaces,
                                 std::vector<hardware_interface::LoanedStateInterface>&& state_interfaces);
  virtual void release_interfaces();

  [[deprecated(
      "Use the init(const controller_interface::ControllerInterfaceParams & params) method instead. "
      "This method will be removed in the future ROS 2 releases.")]]
  return_type init(const std::string& controller_name, const std::string& urdf, unsigned int cm_update_rate,
                   const std::string& node_namespace, const rclcpp::NodeOptions& node_options);
  return_type init(const controller_interface::ControllerInterfaceParams& params);
  const rclcpp_lifecycle::State& configure();

  virtual CallbackReturn on_init() = 0;
  virtual return_type update(const rclcpp::Time& time, const rclcpp::Duration& period) = 0;

  std::shared_ptr<rclcpp_lifecycle::LifecycleNode> get_node();
  std::shared_ptr<const rclcpp_lifecycle::LifecycleNode> get_node() const;
  const rclcpp_lifecycle::State& get_lifecycle_state() const;
  uint8_t get_lifecycle_id() const;
  unsigned int get_update_rate() const;
  bool is_async() const;
  const std::string& get_robot_description() const;

  template <typename ParameterT>
  auto auto_declare(const std::string& name, const ParameterT& default_value) {
    if (!get_node()->has_parameter(name)) {
      return get_node()->declare_parameter<ParameterT>(name, default_value);
    } else {
      return get_node()->get_parameter(name).get_value<ParameterT>();
    }
  }

  virtual bool is_chainable() const = 0;
  virtual std::vector<hardware_interface::CommandInterface::SharedPtr> export_reference_interfaces() = 0;
  virtual std::vector<hardware_interface::StateInterface::ConstSharedPtr> export_state_interfaces() = 0;
  virtual bool set_chained_mode(bool chained_mode) = 0;
  virtual bool is_in_chained_mode() const = 0;

  std::string get_name() const;

 protected:
  std::vector<hardware_interface::LoanedCommandInterface> command_interfaces_;
  std::vector<hardware_interface::LoanedStateInterface> state_interfaces_;

 private:
  struct ControllerInterfaceBaseImpl;
  std::unique_ptr<ControllerInterfaceBaseImpl> impl_;
};

using ControllerInterfaceBaseSharedPtr = std::shared_ptr<ControllerInterfaceBase>;
}  // namespace controller_interface
