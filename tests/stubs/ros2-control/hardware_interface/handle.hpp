// STUB of ros2_control's hardware_interface (https://github.com/ros-controls/ros2_control) for gac's compile and
// replay tests only (tests/test_glue_ros2.py).
// Source: hardware_interface/include/hardware_interface/handle.hpp of ros2_control 6.8.0+ (master after the 6.8.0
// tag, commit 53b9999d19908a00403739e59b894b6d95de2f36, 2026-08-07), Apache-2.0. Handle, StateInterface and CommandInterface for double values only:
// the constructor from prefix and interface names, get_optional, the [[nodiscard]] set_value and
// set_limited_value, the try-lock on the handle's shared_mutex (a value another thread holds is not read or
// written: get_optional gives std::nullopt, set_value false) and CommandInterface's deleted copy, as in the real
// header; the InterfaceDescription constructors, other data types and introspection are left out.
#pragma once
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

namespace hardware_interface {

/// A handle used to get and set a value on a given interface.
class Handle {
 public:
  explicit Handle(const std::string& prefix_name, const std::string& interface_name,
                  const std::string& data_type = "double", const std::string& initial_value = "")
      : prefix_name_(prefix_name), interface_name_(interface_name), handle_name_(prefix_name_ + "/" + interface_name_) {
    if (data_type != "double") throw std::runtime_error("the stub handles double interfaces only");
    value_ = initial_value.empty() ? std::numeric_limits<double>::quiet_NaN() : std::stod(initial_value);
  }
  Handle(const Handle& other) noexcept
      : prefix_name_(other.prefix_name_), interface_name_(other.interface_name_), handle_name_(other.handle_name_),
        value_(other.value_) {}
  Handle(Handle&& other) noexcept : Handle(static_cast<const Handle&>(other)) {}
  virtual ~Handle() = default;

  const std::string& get_name() const { return handle_name_; }
  const std::string& get_interface_name() const { return interface_name_; }
  const std::string& get_prefix_name() const { return prefix_name_; }

  template <typename T = double>
  [[nodiscard]] std::optional<T> get_optional() const {
    std::shared_lock<std::shared_mutex> lock(handle_mutex_, std::try_to_lock);
    return get_optional<T>(lock);
  }
  template <typename T = double>
  [[nodiscard]] std::optional<T> get_optional(std::shared_lock<std::shared_mutex>& lock) const {
    static_assert(std::is_same_v<T, double>, "the stub handles double interfaces only");
    if (!lock.owns_lock()) return std::nullopt;
    return value_;
  }
  template <typename T>
  [[nodiscard]] bool set_value(const T& value) {
    std::unique_lock<std::shared_mutex> lock(handle_mutex_, std::try_to_lock);
    return set_value(lock, value);
  }
  template <typename T>
  [[nodiscard]] bool set_value(std::unique_lock<std::shared_mutex>& lock, const T& value) {
    static_assert(std::is_same_v<T, double>, "the stub handles double interfaces only");
    if (!lock.owns_lock()) return false;
    value_ = value;
    return true;
  }
  std::shared_mutex& get_mutex() const { return handle_mutex_; }

 protected:
  std::string prefix_name_;
  std::string interface_name_;
  std::string handle_name_;
  double value_;
  mutable std::shared_mutex handle_mutex_;
};

class StateInterface : public Handle {
 public:
  StateInterface(const StateInterface& other) = default;
  StateInterface(StateInterface&& other) = default;
  using Handle::Handle;
  using SharedPtr = std::shared_ptr<StateInterface>;
  using ConstSharedPtr = std::shared_ptr<const StateInterface>;
};

class CommandInterface : public Handle {
 public:
  /// CommandInterface copy constructor is actively deleted.
  CommandInterface(const CommandInterface& other) = delete;
  CommandInterface(CommandInterface&& other) = default;
  void set_on_set_command_limiter(std::function<double(double, bool&)> on_set_command_limiter) {
    on_set_command_limiter_ = on_set_command_limiter;
  }
  template <typename T>
  [[nodiscard]] bool set_limited_value(const T& value) {
    if constexpr (std::is_same_v<T, double>) {
      return set_value(on_set_command_limiter_(value, is_command_limited_));
    } else {
      return set_value(value);
    }
  }
  const bool& is_limited() const { return is_command_limited_; }
  using Handle::Handle;
  using SharedPtr = std::shared_ptr<CommandInterface>;

 private:
  bool is_command_limited_ = false;
  std::function<double(double, bool&)> on_set_command_limiter_ = [](double value, bool& is_limited) {
    is_limited = false;
    return value;
  };
};

}  // namespace hardware_interface
