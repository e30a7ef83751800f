// STUB of libfranka (https://github.com/frankarobotics/libfranka, formerly frankaemika/libfranka) for compile and
// replay tests only. Source: include/franka/robot.h of libfranka 0.21.2, commit
// 9f9304ec0ac897eff3219a67f612b959948535e2 (tag 0.21.2, 2026-04-29), Apache-2.0. Only the declarations gac's
// generated franka_main.cpp uses (and their overloads, so overload resolution and default arguments are the real
// ones), signatures copied; no implementation.
#pragma once
#include <array>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include <franka/control_types.h>
#include <franka/duration.h>
#include <franka/lowpass_filter.h>
#include <franka/robot_state.h>

namespace franka {
class Model;
class RobotModelBase;

class Robot {
 public:
  using ServerVersion = uint16_t;
  explicit Robot(const std::string& franka_address,
                 RealtimeConfig realtime_config = RealtimeConfig::kEnforce,
                 size_t log_size = 50);
  Robot(Robot&& other) noexcept;
  Robot& operator=(Robot&& other) noexcept;
  virtual ~Robot() noexcept;
  // the torque-only loop, the one the glue uses (robot.h:179-181)
  void control(std::function<Torques(const RobotState&, franka::Duration)> control_callback,
               bool limit_rate = false,
               double cutoff_frequency = kDefaultCutoffFrequency);
  // the other eight overloads (robot.h:207-413), not used: only so that the glue's call resolves as with the real set
  void control(std::function<Torques(const RobotState&, franka::Duration)> control_callback,
               std::function<JointPositions(const RobotState&, franka::Duration)> motion_generator_callback,
               bool limit_rate = false,
               double cutoff_frequency = kDefaultCutoffFrequency);
  void control(std::function<Torques(const RobotState&, franka::Duration)> control_callback,
               std::function<JointVelocities(const RobotState&, franka::Duration)> motion_generator_callback,
               bool limit_rate = false,
               double cutoff_frequency = kDefaultCutoffFrequency);
  void control(std::function<Torques(const RobotState&, franka::Duration)> control_callback,
               std::function<CartesianPose(const RobotState&, franka::Duration)> motion_generator_callback,
               bool limit_rate = false,
               double cutoff_frequency = kDefaultCutoffFrequency);
  void control(std::function<Torques(const RobotState&, franka::Duration)> control_callback,
               std::function<CartesianVelocities(const RobotState&, franka::Duration)> motion_generator_callback,
               bool limit_rate = false,
               double cutoff_frequency = kDefaultCutoffFrequency);
  void control(std::function<JointPositions(const RobotState&, franka::Duration)> motion_generator_callback,
               ControllerMode controller_mode = ControllerMode::kJointImpedance,
               bool limit_rate = false,
               double cutoff_frequency = kDefaultCutoffFrequency);
  void control(std::function<JointVelocities(const RobotState&, franka::Duration)> motion_generator_callback,
               ControllerMode controller_mode = ControllerMode::kJointImpedance,
               bool limit_rate = false,
               double cutoff_frequency = kDefaultCutoffFrequency);
  void control(std::function<CartesianPose(const RobotState&, franka::Duration)> motion_generator_callback,
               ControllerMode controller_mode = ControllerMode::kJointImpedance,
               bool limit_rate = false,
               double cutoff_frequency = kDefaultCutoffFrequency);
  void control(std::function<CartesianVelocities(const RobotState&, franka::Duration)> motion_generator_callback,
               ControllerMode controller_mode = ControllerMode::kJointImpedance,
               bool limit_rate = false,
               double cutoff_frequency = kDefaultCutoffFrequency);
  virtual RobotState readOnce();
  void setCollisionBehavior(const std::array<double, 7>& lower_torque_thresholds_acceleration,
                            const std::array<double, 7>& upper_torque_thresholds_acceleration,
                            const std::array<double, 7>& lower_torque_thresholds_nominal,
                            const std::array<double, 7>& upper_torque_thresholds_nominal,
                            const std::array<double, 6>& lower_force_thresholds_acceleration,
                            const std::array<double, 6>& upper_force_thresholds_acceleration,
                            const std::array<double, 6>& lower_force_thresholds_nominal,
                            const std::array<double, 6>& upper_force_thresholds_nominal);
  void setCollisionBehavior(const std::array<double, 7>& lower_torque_thresholds,
                            const std::array<double, 7>& upper_torque_thresholds,
                            const std::array<double, 6>& lower_force_thresholds,
                            const std::array<double, 6>& upper_force_thresholds);
  void setJointImpedance(const std::array<double, 7>& K_theta);
  void setCartesianImpedance(const std::array<double, 6>& K_x);
  void setLoad(double load_mass,
               const std::array<double, 3>& F_x_Cload,
               const std::array<double, 9>& load_inertia);
  void setEE(const std::array<double, 16>& NE_T_EE);
  void setK(const std::array<double, 16>& EE_T_K);
  void automaticErrorRecovery();
  void stop();
  Model loadModel();  // since 0.21.0 throws InvalidOperationException on a mobile robot (src/robot.cpp:345-351)
  Model loadModel(std::unique_ptr<RobotModelBase> robot_model);
  ServerVersion serverVersion() const noexcept;
  Robot(const Robot&) = delete;
  Robot& operator=(const Robot&) = delete;
  class Impl;

 private:
  std::shared_ptr<Impl> impl_;
  std::mutex control_mutex_;
};
}  // namespace franka
