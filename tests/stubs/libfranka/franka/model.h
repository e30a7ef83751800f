// STUB of libfranka (https://github.com/frankarobotics/libfranka, formerly frankaemika/libfranka) for compile and
// replay tests only. Source: include/franka/model.h of libfranka 0.21.2, commit
// 9f9304ec0ac897eff3219a67f612b959948535e2 (tag 0.21.2, 2026-04-29), Apache-2.0. Only the declarations gac's
// generated franka_main.cpp uses (and their overloads, so overload resolution and default arguments are the real
// ones), signatures copied; no implementation.
#pragma once
#include <array>
#include <memory>
#include <string>

#include <franka/robot.h>
#include <franka/robot_state.h>

namespace franka {
enum class Frame { kJoint1, kJoint2, kJoint3, kJoint4, kJoint5, kJoint6, kJoint7, kFlange, kEndEffector, kStiffness };

class RobotModelBase;

class Model {
 public:
  explicit Model(const std::string& urdf_model);  // since 0.18.0 (was Model(Network&, const std::string&))
  explicit Model(std::unique_ptr<RobotModelBase> robot_model);
  Model(Model&& model) noexcept;
  Model& operator=(Model&& model) noexcept;
  ~Model() noexcept;
  std::array<double, 16> pose(Frame frame, const franka::RobotState& robot_state) const;
  std::array<double, 42> bodyJacobian(Frame frame, const franka::RobotState& robot_state) const;
  std::array<double, 42> zeroJacobian(Frame frame, const franka::RobotState& robot_state) const;
  std::array<double, 42> zeroJacobian(Frame frame,
                                      const std::array<double, 7>& q,
                                      const std::array<double, 16>& F_T_EE,
                                      const std::array<double, 16>& EE_T_K) const;
  std::array<double, 49> mass(const franka::RobotState& robot_state) const noexcept;
  std::array<double, 49> mass(const std::array<double, 7>& q,
                              const std::array<double, 9>& I_total,
                              double m_total,
                              const std::array<double, 3>& F_x_Ctotal) const noexcept;
  std::array<double, 7> coriolis(const franka::RobotState& robot_state) const noexcept;
  std::array<double, 7> gravity(const std::array<double, 7>& q,
                                double m_total,
                                const std::array<double, 3>& F_x_Ctotal,
                                const std::array<double, 3>& gravity_earth = {{0., 0., -9.81}}) const noexcept;
  std::array<double, 7> gravity(const franka::RobotState& robot_state,
                                const std::array<double, 3>& gravity_earth) const noexcept;
  std::array<double, 7> gravity(const franka::RobotState& robot_state) const noexcept;
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;

 private:
  std::unique_ptr<RobotModelBase> robot_model_;
};
}  // namespace franka
