// STUB of rclcpp (https://github.com/ros2/rclcpp) for gac's compile and replay tests only (tests/test_glue_ros2.py).
// Source: rclcpp/include/rclcpp/parameter_value.hpp of rclcpp 29.3.0, commit a0a2a067d84fd6a38ab4f71b691d51ca5aa97ba5
// (2024-12-20), Apache-2.0. The types gac's controller declares (bool, integer, double, string, double and
// string arrays): the same constructors and the same typed get<T>() overloads (a wrong type throws
// ParameterTypeException, as the real one does); implemented inline here.
#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace rclcpp {
enum ParameterType : uint8_t {
  PARAMETER_NOT_SET = 0,
  PARAMETER_BOOL = 1,
  PARAMETER_INTEGER = 2,
  PARAMETER_DOUBLE = 3,
  PARAMETER_STRING = 4,
  PARAMETER_BYTE_ARRAY = 5,
  PARAMETER_BOOL_ARRAY = 6,
  PARAMETER_INTEGER_ARRAY = 7,
  PARAMETER_DOUBLE_ARRAY = 8,
  PARAMETER_STRING_ARRAY = 9,
};

class ParameterTypeException : public std::runtime_error {
 public:
  ParameterTypeException(ParameterType expected, ParameterType actual)
      : std::runtime_error("expected [" + std::to_string(expected) + "] got [" + std::to_string(actual) + "]") {}
};

class ParameterValue {
 public:
  ParameterValue() = default;
  explicit ParameterValue(const bool bool_value) : type_(PARAMETER_BOOL), b_(bool_value) {}
  explicit ParameterValue(const int int_value) : type_(PARAMETER_INTEGER), i_(int_value) {}
  explicit ParameterValue(const int64_t int_value) : type_(PARAMETER_INTEGER), i_(int_value) {}
  explicit ParameterValue(const float double_value) : type_(PARAMETER_DOUBLE), d_(double_value) {}
  explicit ParameterValue(const double double_value) : type_(PARAMETER_DOUBLE), d_(double_value) {}
  explicit ParameterValue(const std::string& string_value) : type_(PARAMETER_STRING), s_(string_value) {}
  explicit ParameterValue(const char* string_value) : type_(PARAMETER_STRING), s_(string_value) {}
  explicit ParameterValue(const std::vector<int64_t>& int_array_value)
      : type_(PARAMETER_INTEGER_ARRAY), ia_(int_array_value) {}
  explicit ParameterValue(const std::vector<double>& double_array_value)
      : type_(PARAMETER_DOUBLE_ARRAY), da_(double_array_value) {}
  explicit ParameterValue(const std::vector<std::string>& string_array_value)
      : type_(PARAMETER_STRING_ARRAY), sa_(string_array_value) {}

  ParameterType get_type() const { return type_; }

  template <ParameterType type>
  constexpr typename std::enable_if<type == ParameterType::PARAMETER_BOOL, const bool&>::type get() const {
    check(PARAMETER_BOOL);
    return b_;
  }
  template <ParameterType type>
  constexpr typename std::enable_if<type == ParameterType::PARAMETER_INTEGER, const int64_t&>::type get() const {
    check(PARAMETER_INTEGER);
    return i_;
  }
  template <ParameterType type>
  constexpr typename std::enable_if<type == ParameterType::PARAMETER_DOUBLE, const double&>::type get() const {
    check(PARAMETER_DOUBLE);
    return d_;
  }
  template <ParameterType type>
  constexpr typename std::enable_if<type == ParameterType::PARAMETER_STRING, const std::string&>::type get() const {
    check(PARAMETER_STRING);
    return s_;
  }
  template <ParameterType type>
  constexpr typename std::enable_if<type == ParameterType::PARAMETER_INTEGER_ARRAY, const std::vector<int64_t>&>::type
  get() const {
    check(PARAMETER_INTEGER_ARRAY);
    return ia_;
  }
  template <ParameterType type>
  constexpr typename std::enable_if<type == ParameterType::PARAMETER_DOUBLE_ARRAY, const std::vector<double>&>::type
  get() const {
    check(PARAMETER_DOUBLE_ARRAY);
    return da_;
  }
  template <ParameterType type>
  constexpr typename std::enable_if<type == ParameterType::PARAMETER_STRING_ARRAY, const std::vector<std::string>&>::type
  get() const {
    check(PARAMETER_STRING_ARRAY);
    return sa_;
  }

  template <typename type>
  constexpr typename std::enable_if<std::is_same<type, bool>::value, const bool&>::type get() const {
    return get<ParameterType::PARAMETER_BOOL>();
  }
  template <typename type>
  constexpr typename std::enable_if<std::is_integral<type>::value && !std::is_same<type, bool>::value, const int64_t&>::type
  get() const {
    return get<ParameterType::PARAMETER_INTEGER>();
  }
  template <typename type>
  constexpr typename std::enable_if<std::is_floating_point<type>::value, const double&>::type get() const {
    return get<ParameterType::PARAMETER_DOUBLE>();
  }
  template <typename type>
  constexpr typename std::enable_if<std::is_convertible<type, std::string>::value, const std::string&>::type get() const {
    return get<ParameterType::PARAMETER_STRING>();
  }
  template <typename type>
  constexpr typename std::enable_if<std::is_convertible<type, const std::vector<int64_t>&>::value,
                                    const std::vector<int64_t>&>::type
  get() const {
    return get<ParameterType::PARAMETER_INTEGER_ARRAY>();
  }
  template <typename type>
  constexpr typename std::enable_if<std::is_convertible<type, const std::vector<double>&>::value,
                                    const std::vector<double>&>::type
  get() const {
    return get<ParameterType::PARAMETER_DOUBLE_ARRAY>();
  }
  template <typename type>
  constexpr typename std::enable_if<std::is_convertible<type, const std::vector<std::string>&>::value,
                                    const std::vector<std::string>&>::type
  get() const {
    return get<ParameterType::PARAMETER_STRING_ARRAY>();
  }

 private:
  void check(ParameterType t) const {
    if (type_ != t) throw ParameterTypeException(t, type_);
  }
  ParameterType type_ = PARAMETER_NOT_SET;
  bool b_ = false;
  int64_t i_ = 0;
  double d_ = 0.0;
  std::string s_;
  std::vector<int64_t> ia_;
  std::vector<double> da_;
  std::vector<std::string> sa_;
};
}  // namespace rclcpp
