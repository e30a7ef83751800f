// STUB of libfranka (https://github.com/frankarobotics/libfranka, formerly frankaemika/libfranka) for compile and
// replay tests only. Source: include/franka/logging/robot_state_log.hpp of libfranka 0.21.2, commit
// 9f9304ec0ac897eff3219a67f612b959948535e2 (tag 0.21.2, 2026-04-29), Apache-2.0. Only what
// franka::ControlException's declaration (exception.h) needs: Record and RobotCommand; no implementation.
#pragma once
#include <string>
#include <vector>

#include <franka/control_types.h>
#include <franka/robot_state.h>

namespace franka {
struct RobotCommand {
  JointPositions joint_positions{0, 0, 0, 0, 0, 0, 0};
  JointVelocities joint_velocities{0, 0, 0, 0, 0, 0, 0};
  CartesianPose cartesian_pose{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  CartesianVelocities cartesian_velocities{0, 0, 0, 0, 0, 0};
  Torques torques{0, 0, 0, 0, 0, 0, 0};
};

struct Record {
  RobotState state;
  RobotCommand command;
};

std::string logToCSV(const std::vector<Record>& log);
}  // namespace franka
