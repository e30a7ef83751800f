// STUB of libfranka (https://github.com/frankarobotics/libfranka, formerly frankaemika/libfranka) for compile and
// replay tests only. Source: include/franka/lowpass_filter.h of libfranka 0.21.2, commit
// 9f9304ec0ac897eff3219a67f612b959948535e2 (tag 0.21.2, 2026-04-29), Apache-2.0. Only the declarations gac's
// generated franka_main.cpp uses (and their overloads, so overload resolution and default arguments are the real
// ones), signatures copied; no implementation.
#pragma once
#include <array>
#include <cmath>

namespace franka {
constexpr double kMaxCutoffFrequency = 1000.0;
constexpr double kDefaultCutoffFrequency = 100.0;
double lowpassFilter(double sample_time,
                     double current_signal_value,
                     double last_signal_value,
                     double cutoff_frequency);
}  // namespace franka
