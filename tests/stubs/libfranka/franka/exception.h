// STUB of libfranka (https://github.com/frankarobotics/libfranka, formerly frankaemika/libfranka) for compile and
// replay tests only. Source: include/franka/exception.h of libfranka 0.21.2, commit
// 9f9304ec0ac897eff3219a67f612b959948535e2 (tag 0.21.2, 2026-04-29), Apache-2.0. Only the declarations gac's
// generated franka_main.cpp uses (and their overloads, so overload resolution and default arguments are the real
// ones), signatures copied; no implementation.
#pragma once
#include <stdexcept>
#include <string>

#include <franka/logging/robot_state_log.hpp>

namespace franka {
struct Exception : public std::runtime_error {
  using std::runtime_error::runtime_error;
};
struct ModelException : public Exception {
  using Exception::Exception;
};
struct NetworkException : public Exception {
  using Exception::Exception;
};
struct ProtocolException : public Exception {
  using Exception::Exception;
};
struct IncompatibleVersionException : public Exception {
  IncompatibleVersionException(uint16_t server_version, uint16_t library_version) noexcept;
  const uint16_t server_version;
  const uint16_t library_version;
};
struct ControlException : public Exception {
  explicit ControlException(const std::string& what, std::vector<franka::Record> log = {}) noexcept;
  const std::vector<franka::Record> log;
};
struct CommandException : public Exception {
  using Exception::Exception;
};
struct RealtimeException : public Exception {
  using Exception::Exception;
};
struct InvalidOperationException : public Exception {
  using Exception::Exception;
};
}  // namespace franka
