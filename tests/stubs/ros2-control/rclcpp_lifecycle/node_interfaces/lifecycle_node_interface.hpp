// STUB of rclcpp_lifecycle (https://github.com/ros2/rclcpp) for gac's compile and replay tests only.
// Source: rclcpp_lifecycle/include/rclcpp_lifecycle/node_interfaces/lifecycle_node_interface.hpp of rclcpp 29.3.0,
// commit a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5 (2024-12-20), Apache-2.0. Declarations copied; the callbacks'
// default bodies (each returns SUCCESS, rclcpp_lifecycle/src/node_interfaces/lifecycle_node_interface.cpp) inline.
#pragma once
#include <cstdint>

#include "rclcpp_lifecycle/state.hpp"

namespace rclcpp_lifecycle {
namespace node_interfaces {
class LifecycleNodeInterface {
 protected:
  LifecycleNodeInterface() {}

 public:
  enum class CallbackReturn : uint8_t {
    SUCCESS = 97,  // lifecycle_msgs::msg::Transition::TRANSITION_CALLBACK_SUCCESS
    FAILURE = 98,  // TRANSITION_CALLBACK_FAILURE
    ERROR = 99     // TRANSITION_CALLBACK_ERROR
  };
  virtual CallbackReturn on_configure(const State& previous_state) {
    (void)previous_state;
    return CallbackReturn::SUCCESS;
  }
  virtual CallbackReturn on_cleanup(const State& previous_state) {
    (void)previous_state;
    return CallbackReturn::SUCCESS;
  }
  virtual CallbackReturn on_shutdown(const State& previous_state) {
    (void)previous_state;
    return CallbackReturn::SUCCESS;
  }
  virtual CallbackReturn on_activate(const State& previous_state) {
    (void)previous_state;
    return CallbackReturn::SUCCESS;
  }
  virtual CallbackReturn on_deactivate(const State& previous_state) {
    (void)previous_state;
    return CallbackReturn::SUCCESS;
  }
  virtual CallbackReturn on_error(const State& previous_state) {
    (void)previous_state;
    return CallbackReturn::SUCCESS;
  }
  virtual ~LifecycleNodeInterface() {}
};
}  // namespace node_interfaces
}  // namespace rclcpp_lifecycle
