// STUB of libfranka (https://github.com/frankarobotics/libfranka, formerly frankaemika/libfranka) for compile and
// replay tests only. Source: include/franka/errors.h of libfranka 0.21.2, commit
// 9f9304ec0ac897eff3219a67f612b959948535e2 (tag 0.21.2, 2026-04-29), Apache-2.0. Only the declarations gac's
// generated franka_main.cpp uses (and their overloads, so overload resolution and default arguments are the real
// ones), signatures copied; no implementation.
#pragma once
#include <array>
#include <ostream>
#include <string>

namespace franka {
struct Errors {
 private:
  std::array<bool, 41> errors_{};

 public:
  Errors();
  Errors(const Errors& other);
  Errors& operator=(Errors other);
  Errors(const std::array<bool, 41>& errors);  // NOLINT
  explicit operator bool() const noexcept;
  explicit operator std::string() const;
};
std::ostream& operator<<(std::ostream& ostream, const Errors& errors);
}  // namespace franka
