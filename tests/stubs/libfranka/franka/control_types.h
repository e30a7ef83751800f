// STUB of libfranka (https://github.com/frankarobotics/libfranka, formerly frankaemika/libfranka) for compile and
// replay tests only. Source: include/franka/control_types.h of libfranka 0.21.2, commit
// 9f9304ec0ac897eff3219a67f612b959948535e2 (tag 0.21.2, 2026-04-29), Apache-2.0. Only the declarations gac's
// generated franka_main.cpp uses (and their overloads, so overload resolution and default arguments are the real
// ones), signatures copied; no implementation.
#pragma once
#include <array>
#include <cmath>
#include <initializer_list>

namespace franka {
enum class ControllerMode {  // NOLINT(performance-enum-size)
  kJointImpedance,
  kCartesianImpedance
};
enum class RealtimeConfig { kEnforce, kIgnore };  // NOLINT(performance-enum-size)

struct Finishable {
  bool motion_finished = false;
};

class Torques : public Finishable {
 public:
  Torques(const std::array<double, 7>& torques) noexcept;  // NOLINT
  Torques(std::initializer_list<double> torques);
  std::array<double, 7> tau_J{};
};

// the motion-generator command types: only so that Robot::control's and MotionFinished's overload sets are the
// real ones (the glue uses none of them)
class JointPositions : public Finishable {
 public:
  JointPositions(const std::array<double, 7>& joint_positions) noexcept;  // NOLINT
  JointPositions(std::initializer_list<double> joint_positions);
  std::array<double, 7> q{};
};

class JointVelocities : public Finishable {
 public:
  JointVelocities(const std::array<double, 7>& joint_velocities) noexcept;  // NOLINT
  JointVelocities(std::initializer_list<double> joint_velocities);
  std::array<double, 7> dq{};
};

class CartesianPose : public Finishable {
 public:
  CartesianPose(const std::array<double, 16>& cartesian_pose) noexcept;  // NOLINT
  CartesianPose(const std::array<double, 16>& cartesian_pose, const std::array<double, 2>& elbow) noexcept;
  CartesianPose(std::initializer_list<double> cartesian_pose);
  CartesianPose(std::initializer_list<double> cartesian_pose, std::initializer_list<double> elbow);
  std::array<double, 16> O_T_EE{};
  std::array<double, 2> elbow{};
  bool hasElbow() const noexcept;
};

class CartesianVelocities : public Finishable {
 public:
  CartesianVelocities(const std::array<double, 6>& cartesian_velocities) noexcept;  // NOLINT
  CartesianVelocities(const std::array<double, 6>& cartesian_velocities, const std::array<double, 2>& elbow) noexcept;
  CartesianVelocities(std::initializer_list<double> cartesian_velocities);
  CartesianVelocities(std::initializer_list<double> cartesian_velocities, std::initializer_list<double> elbow);
  std::array<double, 6> O_dP_EE{};
  std::array<double, 2> elbow{};
  bool hasElbow() const noexcept;
};

inline Torques MotionFinished(Torques command) noexcept {  // NOLINT(readability-identifier-naming)
  command.motion_finished = true;
  return command;
}
inline JointPositions MotionFinished(JointPositions command) noexcept {  // NOLINT(readability-identifier-naming)
  command.motion_finished = true;
  return command;
}
inline JointVelocities MotionFinished(JointVelocities command) noexcept {  // NOLINT(readability-identifier-naming)
  command.motion_finished = true;
  return command;
}
inline CartesianPose MotionFinished(CartesianPose command) noexcept {  // NOLINT(readability-identifier-naming)
  command.motion_finished = true;
  return command;
}
inline CartesianVelocities MotionFinished(  // NOLINT(readability-identifier-naming)
    CartesianVelocities command) noexcept {
  command.motion_finished = true;
  return command;
}
}  // namespace franka
