// STUB of rclcpp (https://github.com/ros2/rclcpp) for gac's compile and replay tests only (tests/test_glue_ros2.py).
// Source: rclcpp/include/rclcpp/exceptions/exceptions.hpp (included by rclcpp/exceptions.hpp) of rclcpp 29.3.0,
// commit a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5 (2024-12-20), Apache-2.0. The parameter exceptions: a parameter
// read before it is declared throws ParameterNotDeclaredException, one declared twice
// ParameterAlreadyDeclaredException, an override of another type InvalidParameterTypeException.
#pragma once
#include <stdexcept>
#include <string>

namespace rclcpp {
namespace exceptions {
class InvalidParameterTypeException : public std::runtime_error {
 public:
  InvalidParameterTypeException(const std::string& name, const std::string message)
      : std::runtime_error("parameter '" + name + "' has invalid type: " + message) {}
};
class ParameterAlreadyDeclaredException : public std::runtime_error {
  using std::runtime_error::runtime_error;
};
class ParameterNotDeclaredException : public std::runtime_error {
  using std::runtime_error::runtime_error;
};
}  // namespace exceptions
}  // namespace rclcpp
