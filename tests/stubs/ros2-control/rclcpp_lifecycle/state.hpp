// STUB of rclcpp_lifecycle (https://github.com/ros2/rclcpp) for gac's compile and replay tests only.
// Source: rclcpp_lifecycle/include/rclcpp_lifecycle/state.hpp of rclcpp 29.3.0, commit
// a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5 (2024-12-20), Apache-2.0. Signatures copied (the allocator
// arguments dropped); implemented inline here.
#pragma once
#include <cstdint>
#include <string>

namespace rclcpp_lifecycle {
class State {
 public:
  State() = default;
  State(uint8_t id, const std::string& label) : id_(id), label_(label) {}
  State(const State& rhs) = default;
  virtual ~State() = default;
  State& operator=(const State& rhs) = default;
  uint8_t id() const { return id_; }
  std::string label() const { return label_; }

 private:
  uint8_t id_ = 0;
  std::string label_ = "unknown";
};
}  // namespace rclcpp_lifecycle
