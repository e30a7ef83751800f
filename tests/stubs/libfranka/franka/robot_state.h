// STUB of libfranka (https://github.com/frankarobotics/libfranka, formerly frankaemika/libfranka) for compile and
// replay tests only. Source: include/franka/robot_state.h of libfranka 0.21.2, commit
// 9f9304ec0ac897eff3219a67f612b959948535e2 (tag 0.21.2, 2026-04-29), Apache-2.0. Only the declarations gac's
// generated franka_main.cpp uses (and their overloads, so overload resolution and default arguments are the real
// ones), signatures copied; no implementation.
#pragma once
#include <array>
#include <ostream>

#include <franka/duration.h>
#include <franka/errors.h>

namespace franka {
enum class RobotMode { kOther, kIdle, kMove, kGuiding, kReflex, kUserStopped, kAutomaticErrorRecovery };

struct RobotState {
  std::array<double, 16> O_T_EE{};    // column-major, base frame O
  std::array<double, 16> O_T_EE_d{};
  std::array<double, 16> F_T_EE{};    // flange -> EE (= F_T_NE * NE_T_EE)
  std::array<double, 16> F_T_NE{};
  std::array<double, 16> NE_T_EE{};
  std::array<double, 16> EE_T_K{};    // EE -> stiffness frame K
  double m_ee{};
  std::array<double, 9> I_ee{};
  std::array<double, 3> F_x_Cee{};
  double m_load{};
  std::array<double, 9> I_load{};
  std::array<double, 3> F_x_Cload{};
  double m_total{};
  std::array<double, 9> I_total{};
  std::array<double, 3> F_x_Ctotal{};
  std::array<double, 2> elbow{};
  std::array<double, 2> elbow_d{};
  std::array<double, 2> elbow_c{};
  std::array<double, 2> delbow_c{};
  std::array<double, 2> ddelbow_c{};
  std::array<double, 7> tau_J{};
  std::array<double, 7> tau_J_d{};
  std::array<double, 7> dtau_J{};
  std::array<double, 7> q{};
  std::array<double, 7> q_d{};
  std::array<double, 7> dq{};
  std::array<double, 7> dq_d{};
  std::array<double, 7> ddq_d{};
  std::array<double, 7> joint_contact{};
  std::array<double, 6> cartesian_contact{};
  std::array<double, 7> joint_collision{};
  std::array<double, 6> cartesian_collision{};
  std::array<double, 7> tau_ext_hat_filtered{};
  // the external wrench on the stiffness frame K, in O: forces the robot applies to the environment positive,
  // forces the environment applies to the robot negative; [0,..] near or in a singularity
  std::array<double, 6> O_F_ext_hat_K{};
  std::array<double, 6> K_F_ext_hat_K{};
  std::array<double, 6> O_dP_EE_d{};
  std::array<double, 3> O_ddP_O{};
  std::array<double, 16> O_T_EE_c{};
  std::array<double, 6> O_dP_EE_c{};
  std::array<double, 6> O_ddP_EE_c{};
  std::array<double, 7> theta{};
  std::array<double, 7> dtheta{};
  std::array<std::array<float, 3>, 6> accelerometer_top{};  // since 0.18.0
  std::array<std::array<float, 3>, 6> accelerometer_bottom{};
  Errors current_errors{};
  Errors last_motion_errors{};
  double control_command_success_rate{};
  RobotMode robot_mode = RobotMode::kUserStopped;
  Duration time{};
};
std::ostream& operator<<(std::ostream& ostream, const franka::RobotState& robot_state);
std::ostream& operator<<(std::ostream& ostream, RobotMode robot_mode);
}  // namespace franka
