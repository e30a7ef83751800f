// STUB of ros2_control's hardware_interface (https://github.com/ros-controls/ros2_control) for gac's compile and
// replay tests only (tests/test_glue_ros2.py).
// Source: hardware_interface/include/hardware_interface/loaned_command_interface.hpp of ros2_control 6.8.0+ (master
// after the 6.8.0 tag, commit 53b9999d19908a00403739e59b894b6d95de2f36, 2026-08-07), Apache-2.0. Copied as it is, without the statistics' warnings in
// the destructor and the data-type queries. set_value is [[nodiscard]] (since ros2_control#1750, 2024-11-06): it
// returns false when the handle could not be locked within max_tries, and discarding that result is a warning
// (-Wunused-result), an error with -Werror.
#pragma once
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "hardware_interface/handle.hpp"
#include "rclcpp/logging.hpp"

namespace hardware_interface {
class LoanedCommandInterface {
 public:
  using Deleter = std::function<void(void)>;

  explicit LoanedCommandInterface(CommandInterface::SharedPtr command_interface)
      : LoanedCommandInterface(command_interface, nullptr) {}
  explicit LoanedCommandInterface(CommandInterface::SharedPtr command_interface, Deleter&& deleter)
      : command_interface_(*command_interface),
        interface_name_(command_interface->get_name()),
        deleter_(std::forward<Deleter>(deleter)) {}
  LoanedCommandInterface(const LoanedCommandInterface& other) = delete;
  LoanedCommandInterface(LoanedCommandInterface&& other) = default;
  virtual ~LoanedCommandInterface() {
    if (deleter_) deleter_();
  }

  const std::string& get_name() const { return command_interface_.get_name(); }
  const std::string& get_interface_name() const { return command_interface_.get_interface_name(); }
  const std::string& get_prefix_name() const { return command_interface_.get_prefix_name(); }

  template <typename T>
  [[nodiscard]] bool set_value(const T& value, unsigned int max_tries = 10) {
    unsigned int nr_tries = 0;
    ++set_value_statistics_.total_counter;
    while (!command_interface_.set_limited_value(value)) {
      ++set_value_statistics_.failed_counter;
      ++nr_tries;
      if (nr_tries == max_tries) {
        ++set_value_statistics_.timeout_counter;
        return false;
      }
      std::this_thread::yield();
    }
    return true;
  }

  template <typename T = double>
  [[nodiscard]] std::optional<T> get_optional(unsigned int max_tries = 10) const {
    unsigned int nr_tries = 0;
    do {
      ++get_value_statistics_.total_counter;
      const std::optional<T> data = command_interface_.get_optional<T>();
      if (data.has_value()) return data;
      ++get_value_statistics_.failed_counter;
      ++nr_tries;
      std::this_thread::yield();
    } while (nr_tries < max_tries);
    ++get_value_statistics_.timeout_counter;
    return std::nullopt;
  }

 protected:
  CommandInterface& command_interface_;
  std::string interface_name_;
  Deleter deleter_;

 private:
  struct HandleRTStatistics {
    unsigned int total_counter = 0;
    unsigned int failed_counter = 0;
    unsigned int timeout_counter = 0;
  };
  mutable HandleRTStatistics get_value_statistics_;
  HandleRTStatistics set_value_statistics_;
};
}  // namespace hardware_interface
