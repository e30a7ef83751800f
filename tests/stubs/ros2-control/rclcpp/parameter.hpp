// STUB of rclcpp (https://github.com/ros2/rclcpp) for gac's compile and replay tests only (tests/test_glue_ros2.py).
// Source: rclcpp/include/rclcpp/parameter.hpp of rclcpp 29.3.0, commit a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5
// (2024-12-20), Apache-2.0. Only the declarations used, signatures copied; implemented inline here.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "rclcpp/parameter_value.hpp"

namespace rclcpp {
class Parameter {
 public:
  Parameter() = default;
  explicit Parameter(const std::string& name) : name_(name) {}
  Parameter(const std::string& name, const ParameterValue& value) : name_(name), value_(value) {}
  template <typename ValueTypeT>
  Parameter(const std::string& name, ValueTypeT value) : Parameter(name, ParameterValue(value)) {}

  ParameterType get_type() const { return value_.get_type(); }
  const std::string& get_name() const { return name_; }
  const rclcpp::ParameterValue& get_parameter_value() const { return value_; }
  template <typename T>
  decltype(auto) get_value() const {
    return value_.get<T>();
  }
  bool as_bool() const { return value_.get<ParameterType::PARAMETER_BOOL>(); }
  int64_t as_int() const { return value_.get<ParameterType::PARAMETER_INTEGER>(); }
  double as_double() const { return value_.get<ParameterType::PARAMETER_DOUBLE>(); }
  const std::string& as_string() const { return value_.get<ParameterType::PARAMETER_STRING>(); }
  const std::vector<double>& as_double_array() const { return value_.get<ParameterType::PARAMETER_DOUBLE_ARRAY>(); }
  const std::vector<std::string>& as_string_array() const {
    return value_.get<ParameterType::PARAMETER_STRING_ARRAY>();
  }
  template <ParameterType ParamT>
  decltype(auto) get_value() const {
    return value_.get<ParamT>();
  }

 private:
  std::string name_;
  ParameterValue value_;
};
}  // namespace rclcpp
