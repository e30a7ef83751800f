// STUB of lifecycle_msgs (https://github.com/ros2/rcl_interfaces, lifecycle_msgs/msg/State.msg) for gac's
// compile and replay tests only. Source: lifecycle_msgs/msg/State.msg of rcl_interfaces 2.x (the constants of the
// generated lifecycle_msgs::msg::State), Apache-2.0.
#pragma once
#include <cstdint>

namespace lifecycle_msgs {
namespace msg {
struct State {
  static constexpr uint8_t PRIMARY_STATE_UNKNOWN = 0;
  static constexpr uint8_t PRIMARY_STATE_UNCONFIGURED = 1;
  static constexpr uint8_t PRIMARY_STATE_INACTIVE = 2;
  static constexpr uint8_t PRIMARY_STATE_ACTIVE = 3;
  static constexpr uint8_t PRIMARY_STATE_FINALIZED = 4;
  static constexpr uint8_t TRANSITION_STATE_CONFIGURING = 10;
  static constexpr uint8_t TRANSITION_STATE_CLEANINGUP = 11;
  static constexpr uint8_t TRANSITION_STATE_SHUTTINGDOWN = 12;
  static constexpr uint8_t TRANSITION_STATE_ACTIVATING = 13;
  static constexpr uint8_t TRANSITION_STATE_DEACTIVATING = 14;
  static constexpr uint8_t TRANSITION_STATE_ERRORPROCESSING = 15;
};
}  // namespace msg
}  // namespace lifecycle_msgs
