"""The integration code of an exported library for a real arm's interface (``gac export --target``; docs/export.md).

:func:`glue_files` writes, for one :data:`TARGETS` entry, the main (or
plugin) that runs the exported ``NAME`` library on that interface: the frames
and signs of the interface converted to the library's (world axes, the
wrench on the robot about the tool point), the interface's filter and rate
settings set explicitly, the delay the library is told derived from the
interface's lag (:func:`delay_cycles`), the start from the first packet,
the interface's state checks, a clean stop and a log of every cycle.

The templates live in ``templates/glue/`` (package data) and use the
library prefix ``gacx``/``GACX`` like the library's own templates. The
``ros2-control`` target writes a controller plugin instead of a main, with
its pluginlib description, an example parameter file and the CMakeLists.txt
and package.xml of a package for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from typing import NamedTuple

import numpy as np

from gac_cli.errors import GacError
from gac_cli.quaternion import to_matrix
from gac_cli.robot.model import ARMS, RobotModel

#: libfranka's default low-pass cutoff on the commanded torque (``franka::kDefaultCutoffFrequency``), Hz
FRANKA_CUTOFF_HZ = 100.0
#: libfranka's largest cutoff (``franka::kMaxCutoffFrequency``): at it or above, no filter
FRANKA_MAX_CUTOFF_HZ = 1000.0


@dataclass(frozen=True)
class Target:
    """One interface the glue is written for."""

    name: str  #: the ``--target`` value
    arm: str | None  #: the arm of ARMS it drives (None: any)
    files: tuple[str, ...]  #: the templates it writes (besides glue_common.h)
    language: str  #: "c" or "c++"
    needs_kinematics: bool  #: the interface gives no J, M, g: the library must have its own chain
    what: str  #: one line for the summary


TARGETS: dict[str, Target] = {
    "fri-lwr": Target("fri-lwr", "lwr4", ("fri_lwr_main.c",), "c", False, "KUKA LWR4+ through the KRC's FRI 1.x"),
    "libfranka": Target(
        "libfranka", "fr3", ("franka_main.cpp",), "c++", False, "Franka FR3/Panda through libfranka's torque callback"
    ),
    "fri-iiwa": Target(
        "fri-iiwa", "iiwa14", ("fri_iiwa_main.cpp",), "c++", True, "KUKA LBR iiwa through Sunrise FRI (Client SDK)"
    ),
    "ros2-control": Target(
        "ros2-control",
        None,
        (
            "ros2_control_controller.cpp",
            "ros2_control_plugin.xml",
            "ros2_control_controllers.yaml",
            "ros2_control_CMakeLists.txt",
            "ros2_control_package.xml",
        ),
        "c++",
        True,
        "any arm through a ros2_control controller plugin (effort commands, an F/T sensor)",
    ),
}

#: the ros2_control controller's class and plugin names (``gacx`` is replaced by the library's prefix)
ROS2_CONTROL_CLASS = "gacx_ros2_control::GacController"


def filter_lag_cycles(cutoff_hz: float, period_s: float) -> float:
    """The low-frequency lag, in cycles, of libfranka's first-order low-pass on the commanded torque.

    libfranka's ``lowpassFilter`` is ``y_k = a x_k + (1 - a) y_{k-1}`` with
    ``a = T / (T + 1 / (2 pi f_c))``; its group delay at low frequency is
    ``(1 - a) / a = 1 / (2 pi f_c T)`` cycles: 1.59 at 100 Hz and 1 ms. At or
    above ``kMaxCutoffFrequency`` libfranka does not filter (0).
    """
    if cutoff_hz >= FRANKA_MAX_CUTOFF_HZ:
        return 0.0
    return 1.0 / (2.0 * math.pi * cutoff_hz * period_s)


class Delay(NamedTuple):
    """``params.delay_cycles`` for an interface and how it was derived."""

    cycles: int
    note: str


def ros2_control_delay(period_s: float, base_delay: int, blocking_read_write: bool = False) -> Delay:
    """The delay the library is told under ros2_control's controller_manager, and how it was derived.

    The controller_manager's loop (``controller_manager/src/ros2_control_node.cpp``) runs, every
    period T = 1 / ``update_rate``, ``read()`` -> ``update()`` -> ``write()`` of all hardware components and
    controllers: the controller's ``update()`` sees the states ``read()`` copied in the same cycle, and
    its effort command leaves in that cycle's ``write()``. The controller_manager therefore adds no cycle
    of its own; what it adds depends on how the hardware component meets the arm:

    * ``blocking_read_write`` (the controller_manager's
      ``hardware_synchronization.expect_blocking_read_write: true``, a hardware component whose
      ``read()`` blocks until the arm's packet of this cycle arrives and whose ``write()`` answers it):
      the loop is the arm's own, so the delay is the arm's interface delay ``base_delay`` (ARMS: a
      command computed from cycle k acts from k + 1);
    * otherwise (the default: the controller_manager sleeps on its own clock, the hardware component
      exchanges packets with the arm in a thread of its own, e.g. around libfranka's or FRI's callback):
      ``read()`` returns the newest state that thread received, up to one period old, and ``write()``
      leaves the command for that thread's next exchange, up to one period later; the two clocks
      drift, so the lag is anywhere in (0, 1] extra cycle: rounded up, ``base_delay + 1`` (the render
      bound holds for a delay up to the one it is told, docs/safety.md 3.3).

    A controller whose ``update_rate`` is below the controller_manager's, or run ``is_async``, would add
    more; the generated controller refuses both (``on_configure``).
    """
    extra = 0 if blocking_read_write else 1
    cycles = base_delay + extra
    if blocking_read_write:
        how = "the hardware's read() blocks on the arm's packet (expect_blocking_read_write): no extra cycle"
    else:
        how = "+ 1 cycle: read() returns the hardware thread's newest state and write() waits for its next exchange"
    note = (
        f"{base_delay} cycle of the arm's actuation delay; the controller_manager runs read() -> update() -> write() "
        f"in one period of {period_s * 1e3:g} ms (no cycle of its own); {how} = {cycles}"
    )
    return Delay(cycles, note)


def delay_cycles(target: str, period_s: float, base_delay: int) -> Delay:
    """The delay the library is told on ``target``: the interface's actuation delay plus its filter's lag, rounded up.

    ``base_delay``: the arm's interface delay (ARMS: a command computed from
    cycle k acts from cycle k + 1 on the FRI and on libfranka). libfranka
    adds its low-pass (:func:`filter_lag_cycles`): 1 + ceil(1.59) = 3 at the
    default 100 Hz; the render bound is stable for the longer delay it is
    told, not for a shorter one (docs/safety.md 3.3), so the lag is rounded up.
    ``ros2-control``: :func:`ros2_control_delay` (the controller_manager's loop
    and a hardware component that does not block on the arm's packet: 2).
    """
    if target == "ros2-control":
        return ros2_control_delay(period_s, base_delay)
    if target == "libfranka":
        lag = filter_lag_cycles(FRANKA_CUTOFF_HZ, period_s)
        cycles = base_delay + math.ceil(lag - 1e-9)
        note = (
            f"{base_delay} cycle of actuation delay + ceil({lag:.2f}) cycles of lag of libfranka's {FRANKA_CUTOFF_HZ:g} Hz "
            f"low-pass on the commanded torque (1 / (2 pi f_c T) at T = {period_s * 1e3:g} ms) = {cycles}"
        )
        return Delay(cycles, note)
    what = {
        "fri-lwr": "the KRC applies a reply in its next cycle",
        "fri-iiwa": "Sunrise applies a command in its next cycle",
    }
    return Delay(base_delay, f"{base_delay}: {what.get(target, 'the interface')} (no filter on the torque)")


def _array(values: object) -> str:
    vals = [repr(float(v)) for v in np.asarray(values, float).ravel()]
    return "{" + ", ".join(v if any(c in v for c in ".en") else v + ".0" for v in vals) + "}"


def check_target(name: str, robot: RobotModel, with_kinematics: bool) -> Target:
    """The target ``name``, checked against the export's arm and kinematics; GacError saying what to change."""
    if name not in TARGETS:
        raise GacError(f"unknown --target '{name}': valid targets are {', '.join(TARGETS)}")
    t = TARGETS[name]
    if t.arm is not None and robot.name != t.arm:
        raise GacError(
            f"--target {name} drives the {t.arm} ({t.what}), but the task's arm is '{robot.name}': "
            f"export it on that arm with --robot {t.arm}"
        )
    if t.needs_kinematics and not with_kinematics:
        raise GacError(
            f"--target {name}: the interface gives no Jacobian, mass matrix or gravity: add --with-kinematics"
        )
    return t


def _template(name: str) -> str:
    return resources.files("gac_cli.export").joinpath("templates", "glue", name).read_text(encoding="utf-8")


def glue_files(
    target: str, lib: str, task_name: str, robot: RobotModel, tool_p: object, tool_Q: object, version: str
) -> tuple[dict[str, str], Delay]:
    """The glue files of ``target`` for the library ``lib`` (file name -> text) and the delay they tell it."""
    t = TARGETS[target]
    info = ARMS.get(robot.name)
    period = info.period_s if info is not None else 1e-3
    base_delay = info.delay_cycles if info is not None else 1
    delay = delay_cycles(target, period, base_delay)
    base = robot.base
    blocking = ros2_control_delay(period, base_delay, blocking_read_write=True)
    joints = ", ".join('"' + n.replace('"', "") + '"' for n in robot.joint_names)
    subst = {
        "@DELAY_CYCLES_BLOCKING@": str(blocking.cycles),
        "@DELAY_NOTE_BLOCKING@": blocking.note,
        "@UPDATE_RATE_HZ@": str(round(1.0 / period)),
        "@JOINT_NAMES@": "{" + joints + "}",
        "@JOINT_NAMES_YAML@": "[" + ", ".join(n.replace('"', "") for n in robot.joint_names) + "]",
        "@NQ@": str(robot.nq),
        "@TARGET@": target,
        "@TASK@": task_name.replace("*/", "* /"),
        "@ARM@": robot.name,
        "@GAC_VERSION@": version,
        "@PERIOD_S@": repr(float(period)),
        "@DELAY_CYCLES@": str(delay.cycles),
        "@DELAY_NOTE@": delay.note,
        "@CUTOFF_HZ@": repr(FRANKA_CUTOFF_HZ),
        "@BASE_T@": _array(base.p),
        "@BASE_R@": _array(to_matrix(base.Q)),
        "@TOOL_T@": _array(tool_p),
        "@TOOL_R@": _array(to_matrix(np.asarray(tool_Q, float))),
    }

    def fill(text: str) -> str:
        for k, v in subst.items():
            text = text.replace(k, v)
        return text.replace("GACX", lib.upper()).replace("gacx", lib)

    files = {"glue_common.h": fill(_template("glue_common.h"))}
    for f in t.files:
        files[f] = fill(_template(f))
    return files, delay


__all__ = [
    "FRANKA_CUTOFF_HZ",
    "ROS2_CONTROL_CLASS",
    "TARGETS",
    "Delay",
    "Target",
    "check_target",
    "delay_cycles",
    "filter_lag_cycles",
    "glue_files",
    "ros2_control_delay",
]
