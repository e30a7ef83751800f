// STUB of rclcpp (https://github.com/ros2/rclcpp) for gac's compile and replay tests only (tests/test_glue_ros2.py).
// Source: rclcpp/include/rclcpp/logger.hpp of rclcpp 29.3.0, commit a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5
// (2024-12-20), Apache-2.0. Only the declarations used, signatures copied; implemented inline here.
#pragma once
#include <memory>
#include <string>

namespace rclcpp {
class Logger {
 public:
  const char* get_name() const { return name_ ? name_->c_str() : nullptr; }

 private:
  friend Logger get_logger(const std::string& name);
  std::shared_ptr<const std::string> name_;
};

inline Logger get_logger(const std::string& name) {
  Logger l;
  l.name_ = std::make_shared<const std::string>(name);
  return l;
}
}  // namespace rclcpp
