// STUB of ros2_control's hardware_interface (https://github.com/ros-controls/ros2_control) for gac's compile and
// replay tests only (tests/test_glue_ros2.py).
// Source: hardware_interface/include/hardware_interface/loaned_state_interface.hpp of ros2_control 6.8.0+ (master
// after the 6.8.0 tag, commit 53b9999d19908a00403739e59b894b6d95de2f36, 2026-08-07), Apache-2.0. Copied as it is, without the statistics' warning in
// the destructor and the data-type queries. Since 6.0.0 (ros2_control#2589) there is no get_value(): a value is
// read with the [[nodiscard]] get_optional() (since 4.27.0), std::nullopt when another thread holds the handle.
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
class LoanedStateInterface {
 public:
  using Deleter = std::function<void(void)>;

  explicit LoanedStateInterface(StateInterface::ConstSharedPtr state_interface)
      : LoanedStateInterface(state_interface, nullptr) {}
  explicit LoanedStateInterface(StateInterface::ConstSharedPtr state_interface, Deleter&& deleter)
      : state_interface_(*state_interface),
        interface_name_(state_interface->get_name()),
        deleter_(std::forward<Deleter>(deleter)) {}
  LoanedStateInterface(const LoanedStateInterface& other) = delete;
  LoanedStateInterface(LoanedStateInterface&& other) = default;
  virtual ~LoanedStateInterface() {
    if (deleter_) deleter_();
  }

  const std::string& get_name() const { return state_interface_.get_name(); }
  const std::string& get_interface_name() const { return state_interface_.get_interface_name(); }
  const std::string& get_prefix_name() const { return state_interface_.get_prefix_name(); }

  template <typename T = double>
  [[nodiscard]] std::optional<T> get_optional(unsigned int max_tries = 10) const {
    unsigned int nr_tries = 0;
    do {
      ++get_value_statistics_.total_counter;
      const std::optional<T> data = state_interface_.get_optional<T>();
      if (data.has_value()) return data;
      ++get_value_statistics_.failed_counter;
      ++nr_tries;
      std::this_thread::yield();
    } while (nr_tries < max_tries);
    ++get_value_statistics_.timeout_counter;
    return std::nullopt;
  }

 protected:
  const StateInterface& state_interface_;
  std::string interface_name_;
  Deleter deleter_;

 private:
  struct HandleRTStatistics {
    unsigned int total_counter = 0;
    unsigned int failed_counter = 0;
    unsigned int timeout_counter = 0;
  };
  mutable HandleRTStatistics get_value_statistics_;
};
}  // namespace hardware_interface
