// STUB of libfranka (https://github.com/frankarobotics/libfranka, formerly frankaemika/libfranka) for compile and
// replay tests only. Source: include/franka/duration.h of libfranka 0.21.2, commit
// 9f9304ec0ac897eff3219a67f612b959948535e2 (tag 0.21.2, 2026-04-29), Apache-2.0. Only the declarations gac's
// generated franka_main.cpp uses (and their overloads, so overload resolution and default arguments are the real
// ones), signatures copied; no implementation.
#pragma once
#include <chrono>
#include <cstdint>
#include <ratio>

namespace franka {
class Duration {
 public:
  Duration() noexcept;
  explicit Duration(uint64_t milliseconds) noexcept;
  Duration(std::chrono::duration<uint64_t, std::milli> duration) noexcept;  // NOLINT
  Duration(const Duration&) = default;
  Duration& operator=(const Duration&) = default;
  operator std::chrono::duration<uint64_t, std::milli>() const noexcept;  // NOLINT
  double toSec() const noexcept;
  uint64_t toMSec() const noexcept;

 private:
  std::chrono::duration<uint64_t, std::milli> duration_;
};
}  // namespace franka
