// STUB of ros2_control's controller_interface (https://github.com/ros-controls/ros2_control) for gac's compile and
// replay tests only (tests/test_glue_ros2.py).
// Source: controller_interface/include/controller_interface/controller_interface.hpp of ros2_control 6.8.0+
// (master after the 6.8.0 tag, commit 53b9999d19908a00403739e59b894b6d95de2f36, 2026-08-07), Apache-2.0. Copied; the members are defined by the fake
// (as the real controller_interface.cpp does: not chainable, nothing exported).
#pragma once
#include <memory>
#include <vector>

#include "controller_interface/controller_interface_base.hpp"
#include "hardware_interface/handle.hpp"

namespace controller_interface {
class ControllerInterface : public controller_interface::ControllerInterfaceBase {
 public:
  ControllerInterface();
  virtual ~ControllerInterface() = default;
  bool is_chainable() const final;
  std::vector<hardware_interface::StateInterface::ConstSharedPtr> export_state_interfaces() final;
  std::vector<hardware_interface::CommandInterface::SharedPtr> export_reference_interfaces() final;
  bool set_chained_mode(bool chained_mode) final;
  bool is_in_chained_mode() const final;
};

using ControllerInterfaceSharedPtr = std::shared_ptr<ControllerInterface>;
}  // namespace controller_interface
