"""``gac export --target ros2-control``: the generated controller plugin, compiled against stub headers and replayed.

The plugin (``ros2_control_controller.cpp``) is compiled with ``-Wall -Wextra
-Werror`` against the stubs in ``tests/stubs/ros2-control/`` (the declarations
of ros2_control 6.8 and rclcpp 29 it uses, sources noted in each file, the
``[[nodiscard]]`` of ``LoanedCommandInterface::set_value`` kept), then linked
with a fake controller manager (``fake_controller_manager.cpp``: the plugin
created through ``PLUGINLIB_EXPORT_CLASS``'s registry, ``init`` / ``configure``
/ the interfaces claimed / ``on_activate`` / read -> ``update`` -> write every
period / ``on_deactivate`` / ``on_cleanup``) and the exported library, and run
through the recorded states of a ``simulate`` run of cutting on an arm that is
not the LWR4+ (FR3, and the 6-joint UR5e at 2 ms), its wrench turned into an F/T
sensor's reading: in a sensor frame rotated and offset on the flange, about its
origin, with a tool's weight and the sensor's zero offset on it. The effort
commands must be the run's torques to 1e-9 and the wrench the plugin hands the
library the run's; a flipped wrench sign and a missing tool-weight compensation
must be caught. Helpers are test_glue.py's.
"""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_glue import CC, CXX, SECONDS, STUBS, WARN, _Read, _read_log, _Reader, _rel, _sh, _task_on, needs_cxx

from gac_cli.app.export import export_task
from gac_cli.export import glue
from gac_cli.quaternion import to_matrix
from gac_cli.robot.arm import task_robot
from gac_cli.robot.model import ARMS
from gac_cli.sim.run import simulate

STUB = STUBS / "ros2-control"
FAKE = STUB / "fake_controller_manager.cpp"
SENSOR = "tool_ft"
FS_XYZ = np.array([0.004, -0.003, 0.035])  #: the sensor frame's origin on the flange (m)
FS_RPY = np.array([0.1, -0.2, 0.7])  #: its orientation on the flange (rad)
TOOL_MASS = 1.5  #: kg beyond the sensor
TOOL_COM = np.array([0.01, -0.005, 0.06])  #: m, in the sensor frame
OFFSET = np.array([0.8, -0.4, 1.2, 0.02, -0.03, 0.01])  #: the sensor's no-load reading
GRAVITY = 9.81


def _rpy(rpy: Any) -> Any:
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _sensor_reading(q: Any, w: Any, robot: Any, task: Any) -> Any:
    """What an F/T sensor between flange and tool reads when the wrench ``w`` (world axes, on the robot, about
    the tool point) acts and the tool's weight hangs on it: in the sensor frame, about its origin, plus its zero."""
    pose, _ = robot.kinematics(q)
    R_tool = to_matrix(pose.Q)
    R_flange = R_tool @ to_matrix(task.tool.Q).T
    p_flange = pose.p - R_flange @ task.tool.p
    R_S = R_flange @ _rpy(FS_RPY)
    p_S = p_flange + R_flange @ FS_XYZ
    f, m_tool = w[:3], w[3:]
    m_S = m_tool + np.cross(pose.p - p_S, f)  # the moment about the sensor's origin
    f_w = np.array([0.0, 0.0, -TOOL_MASS * GRAVITY])
    m_w = np.cross(R_S @ TOOL_COM, f_w)
    return np.concatenate((R_S.T @ (f + f_w), R_S.T @ (m_S + m_w))) + OFFSET


def _params(joints: list[str], log: str, extra: dict[str, str] | None = None) -> str:
    p = {
        "joints": "strings " + " ".join(joints),
        "ft_sensor.name": f"string {SENSOR}",
        "ft_sensor.frame.xyz": "doubles " + " ".join(repr(float(x)) for x in FS_XYZ),
        "ft_sensor.frame.rpy": "doubles " + " ".join(repr(float(x)) for x in FS_RPY),
        "ft_sensor.offset": "doubles " + " ".join(repr(float(x)) for x in OFFSET),
        "tool.mass": f"double {TOOL_MASS!r}",
        "tool.com": "doubles " + " ".join(repr(float(x)) for x in TOOL_COM),
        "log_path": f"string {log}",
    }
    p.update(extra or {})
    return "".join(f"{k} {v}\n" for k, v in p.items())


#: every parameter the plugin documents (ros2_control_controllers.yaml); on_init must declare each
PARAMETERS = [
    "joints",
    "ft_sensor.name",
    "ft_sensor.frame.xyz",
    "ft_sensor.frame.rpy",
    "ft_sensor.wrench_sign",
    "ft_sensor.offset",
    "tool.mass",
    "tool.com",
    "command_gravity",
    "hardware_blocking_read_write",
    "tau_limit_scale",
    "collision.force_N",
    "collision.torque_Nm",
    "dry_run",
    "stop_after_s",
    "log_path",
]


def _export(tmp: Path, arm: str) -> Path:
    out = tmp / arm
    export_task(_task_on(arm), out, with_kinematics=True, target="ros2-control")
    _sh([CC or "cc", "-std=c99", "-O2", *WARN, "-c", "cutting.c", "-o", "cutting.o"], out)
    return out


@pytest.fixture(scope="module")
def exports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    if CC is None or CXX is None:
        pytest.skip("no C/C++ compiler on this machine")
    tmp = tmp_path_factory.mktemp("ros2")
    return {arm: _export(tmp, arm) for arm in ("fr3", "ur5e")}


def _build(d: Path, flags: list[str], exe: str) -> None:
    _sh(
        [
            CXX or "c++",
            "-std=c++17",
            "-O2",
            *WARN,
            "-I.",
            f"-I{STUB}",
            *flags,
            "ros2_control_controller.cpp",
            str(FAKE),
            "cutting.o",
            "-lm",
            "-pthread",
            "-o",
            exe,
        ],
        d,
    )


def _run(task: Any, delay: int, period: float) -> tuple[_Read, Any, Any]:
    """test_glue's ``_run`` at the arm's period: what the safe GAC told ``delay`` cycles read, the arm, its torques
    without gravity."""
    robot = task_robot(task)
    reader = _Reader(robot, delay_cycles=delay, dt=period)
    simulate(task, reader, duration=SECONDS, delay_cycles=delay)
    st = [r[0] for r in reader.rows]
    q = np.array([s.q for s in st])
    tau = np.array([r[1] - robot.gravity(s.q) for s, r in zip(st, reader.rows, strict=True)])
    return _Read(q, np.array([s.qdot for s in st]), np.array([s.wrench_ext for s in st]), tau), robot, tau


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[Any, Any, Any, Any]]:
    out = {}
    for arm in ("fr3", "ur5e"):
        task = _task_on(arm)
        delay = glue.delay_cycles("ros2-control", ARMS[arm].period_s, ARMS[arm].delay_cycles).cycles
        out[arm] = (*_run(task, delay, ARMS[arm].period_s), task)
    return out


def _replay(
    d: Path, run: Any, tag: str, flags: list[str] | None = None, params: dict[str, str] | None = None, **env: str
) -> tuple[dict[str, Any] | None, Any, str, int]:
    states, robot, _, task = run
    rows = [
        [*states.q[k], *states.qdot[k], *_sensor_reading(states.q[k], states.wrench_ext[k], robot, task)]
        for k in range(len(states))
    ]
    (d / "states.bin").write_bytes(np.asarray(rows, float).tobytes())
    exe = f"cm_{tag}"
    _build(d, flags or [], exe)
    (d / f"{tag}.params").write_text(_params(robot.joint_names, f"{tag}.csv", params))
    period = ARMS[robot.name].period_s
    full_env = {
        "GAC_FAKE_STATES": "states.bin",
        "GAC_FAKE_NQ": str(robot.nq),
        "GAC_FAKE_JOINTS": ",".join(robot.joint_names),
        "GAC_FAKE_SENSOR": SENSOR,
        "GAC_FAKE_RATE": str(round(1.0 / period)),
        "GAC_FAKE_PARAMS": f"{tag}.params",
        "GAC_FAKE_TORQUES": f"{tag}.bin",
        "GAC_FAKE_CALLS": f"{tag}.calls",
        **env,
    }
    res = subprocess.run(
        [f"./{exe}"], cwd=d, capture_output=True, text=True, env=dict(os.environ, **full_env), timeout=600
    )
    log = _read_log(d / f"{tag}.csv", robot.nq) if (d / f"{tag}.csv").is_file() else None
    sent = np.fromfile(d / f"{tag}.bin", dtype=float).reshape(-1, robot.nq) if (d / f"{tag}.bin").is_file() else None
    calls = (d / f"{tag}.calls").read_text() if (d / f"{tag}.calls").is_file() else ""
    return log, sent, calls + res.stderr, res.returncode


# --------------------------------------------------------------------------- the target and its delay


def test_the_target_is_registered_for_any_arm_with_kinematics(tmp_path: Path) -> None:
    from gac_cli.errors import GacError

    t = glue.TARGETS["ros2-control"]
    assert t.arm is None and t.needs_kinematics and t.language == "c++"
    with pytest.raises(GacError, match="--with-kinematics"):
        export_task(_task_on("fr3"), tmp_path, target="ros2-control")


def test_delay_cycles_derived_from_the_controller_managers_loop() -> None:
    """read() -> update() -> write() in one period: the arm's own delay when the hardware's read() blocks on
    its packet, one more cycle when the hardware exchanges packets in a thread of its own (the default)."""
    assert glue.delay_cycles("ros2-control", 1e-3, 1).cycles == 2
    assert glue.ros2_control_delay(1e-3, 1).cycles == 2
    assert glue.ros2_control_delay(1e-3, 1, blocking_read_write=True).cycles == 1
    assert "read() -> update() -> write()" in glue.ros2_control_delay(2e-3, 1).note


def test_cli_exports_the_plugin(tmp_path: Path) -> None:
    import json

    from helpers import run_gac

    r = run_gac(
        "export",
        "cutting",
        "--robot",
        "ur5e",
        "--with-kinematics",
        "--target",
        "ros2-control",
        "--out",
        str(tmp_path),
        "--json",
    )
    assert r.code == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["arm"] == "ur5e" and data["target"] == "ros2-control" and data["delay_cycles"] == 2
    for f in glue.TARGETS["ros2-control"].files:
        assert (tmp_path / f).is_file(), f
    src = (tmp_path / "ros2_control_controller.cpp").read_text()
    assert (
        "PLUGINLIB_EXPORT_CLASS(cutting_ros2_control::GacController, controller_interface::ControllerInterface)" in src
    )
    assert '"shoulder_pan_joint"' in src  # the UR5e's joints, not the LWR4+'s
    assert "#define GLUE_PERIOD_S 0.002" in (tmp_path / "glue_common.h").read_text()
    assert "update_rate: 500" in (tmp_path / "ros2_control_controllers.yaml").read_text()
    assert 'type="cutting_ros2_control::GacController"' in (tmp_path / "ros2_control_plugin.xml").read_text()


# --------------------------------------------------------------------------- compile checks


@needs_cxx
@pytest.mark.parametrize("arm", ["fr3", "ur5e"])
def test_plugin_compiles_strictly(exports: dict[str, Path], arm: str) -> None:
    _sh(
        [
            CXX or "c++",
            "-std=c++17",
            "-O2",
            *WARN,
            "-I.",
            f"-I{STUB}",
            "-c",
            "ros2_control_controller.cpp",
            "-o",
            "c.o",
        ],
        exports[arm],
    )


def _snippet_fails(tmp: Path, body: str, expect: str) -> None:
    """A controller with one of the old sketch's faults does not compile against the stubs."""
    (tmp / "bad.cpp").write_text(
        '#include "controller_interface/controller_interface.hpp"\n#include "pluginlib/class_list_macros.hpp"\n' + body
    )
    res = subprocess.run(
        [CXX or "c++", "-std=c++17", *WARN, f"-I{STUB}", "-c", "bad.cpp", "-o", "bad.o"],
        cwd=tmp,
        capture_output=True,
        text=True,
    )
    assert res.returncode != 0 and expect in res.stderr, res.stderr


GOOD_METHODS = """
  controller_interface::InterfaceConfiguration command_interface_configuration() const override { return {}; }
  controller_interface::InterfaceConfiguration state_interface_configuration() const override { return {}; }
  controller_interface::return_type update(const rclcpp::Time&, const rclcpp::Duration&) override {
    UPDATE
    return controller_interface::return_type::OK;
  }
"""


@needs_cxx
def test_the_old_sketchs_faults_fail_to_compile(tmp_path: Path) -> None:
    on_init = "  controller_interface::CallbackReturn on_init() override { return controller_interface::CallbackReturn::SUCCESS; }\n"
    # set_value's [[nodiscard]] result discarded: -Werror fails
    body = "struct C : controller_interface::ControllerInterface {\n" + on_init
    body += GOOD_METHODS.replace("UPDATE", "command_interfaces_[0].set_value(1.0);") + "};\n"
    body += "PLUGINLIB_EXPORT_CLASS(C, controller_interface::ControllerInterface)\n"
    _snippet_fails(tmp_path, body, "nodiscard")
    # no on_init(): the class is abstract, the plugin's factory cannot create it
    body = "struct C : controller_interface::ControllerInterface {\n"
    body += GOOD_METHODS.replace("UPDATE", "") + "};\n"
    body += "PLUGINLIB_EXPORT_CLASS(C, controller_interface::ControllerInterface)\n"
    _snippet_fails(tmp_path, body, "abstract")


# --------------------------------------------------------------------------- replay through the fake controller manager


@needs_cxx
@pytest.mark.parametrize("arm", ["fr3", "ur5e"])
def test_replay(exports: dict[str, Path], runs: dict[str, Any], arm: str) -> None:
    states, robot, tau_ref, _ = runs[arm]
    assert float(np.max(np.linalg.norm(states.wrench_ext[:, :3], axis=1))) < 60.0  # below the collision threshold
    log, sent, calls, rc = _replay(
        exports[arm], runs[arm], "run", GAC_FAKE_READ_PARAMS=",".join([*PARAMETERS, "no_such"])
    )
    assert rc == 0, calls
    assert log is not None and sent is not None
    assert len(sent) == len(states) == len(log["tau"])
    err = _rel(sent, tau_ref)
    assert err < 1e-9, err  # the effort commands are the run's torques
    assert np.all(log["status"] == 0)
    werr = _rel(log["wrench"], states.wrench_ext)
    assert werr < 1e-9, werr  # sensor frame -> world, about the tool point, the weight and offset taken off
    for p in PARAMETERS:  # declared in on_init (the old sketch read one it never declared: that throws)
        assert f"declared {p}\n" in calls, p
    assert "undeclared no_such\n" in calls  # the fake's node throws for an undeclared one, as rclcpp does
    claimed = [ln.split()[1] for ln in calls.splitlines() if ln.startswith(("command ", "state "))]
    assert claimed == [f"{j}/effort" for j in robot.joint_names] + [f"{j}/position" for j in robot.joint_names] + [
        f"{j}/velocity" for j in robot.joint_names
    ] + [f"{SENSOR}/{a}" for a in ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")]
    assert "configure inactive\n" in calls and "activate SUCCESS\n" in calls and "deactivate SUCCESS\n" in calls
    after = [float(x) for x in calls.split("after deactivate")[1].split("\n")[0].split()]
    assert after == [0.0] * robot.nq  # the clean stop: every effort 0
    print(f"{arm}: torque {err:.1e}, wrench {werr:.1e} (relative to the run's largest)")


@needs_cxx
def test_replay_catches_a_flipped_wrench_sign_and_a_missing_weight_compensation(
    exports: dict[str, Path], runs: dict[str, Any]
) -> None:
    states, robot, tau_ref, _ = runs["fr3"]
    d = exports["fr3"]
    flipped, sent, calls, rc = _replay(d, runs["fr3"], "flip", ["-DGLUE_FT_WRENCH_SIGN=-1.0"])
    assert rc == 0, calls
    assert flipped is not None and sent is not None
    flip_err = _rel(flipped["wrench"], states.wrench_ext)
    assert flip_err > 1.0
    assert _rel(sent, tau_ref) < 1e-9  # no law reads the wrench: the comparison is of the wrench itself
    heavy, _, calls, rc = _replay(d, runs["fr3"], "noweight", params={"tool.mass": "double 0.0"})
    assert rc == 0, calls
    assert heavy is not None
    weight = TOOL_MASS * GRAVITY / float(np.max(np.abs(states.wrench_ext)))
    heavy_err = _rel(heavy["wrench"], states.wrench_ext)
    assert heavy_err > 0.5 * weight > 0.05  # the tool's weight shows as a wrench
    print(f"flipped sign: wrench {flip_err:.2f}; no weight compensation: wrench {heavy_err:.2f} (weight {weight:.2f})")
    np.testing.assert_allclose(
        heavy["wrench"][:, 2] - states.wrench_ext[:, 2], -TOOL_MASS * GRAVITY, atol=1e-9
    )  # exactly its weight, along -z of the world


# --------------------------------------------------------------------------- state checks, failures, stops


@needs_cxx
def test_a_failed_set_value_is_a_safe_stop(exports: dict[str, Path], runs: dict[str, Any]) -> None:
    """The hardware holds the first effort handle during update() of cycle 100: set_value returns false, the
    plugin commands 0 where it can, returns ERROR, and the fake controller manager deactivates it."""
    _, sent, calls, rc = _replay(exports["fr3"], runs["fr3"], "locked", GAC_FAKE_LOCK_COMMAND_AT="100")
    assert rc == 0, calls
    assert sent is not None
    assert "update ERROR at 100\n" in calls and "deactivate SUCCESS\n" in calls
    assert len(sent) == 101 and np.all(sent[100, 1:] == 0.0)
    after = [float(x) for x in calls.split("after deactivate")[1].split("\n")[0].split()]
    assert after == [0.0] * 7


@needs_cxx
def test_configure_refuses_a_wrong_rate_and_an_unset_tool_mass(exports: dict[str, Path], runs: dict[str, Any]) -> None:
    _, _, calls, rc = _replay(exports["fr3"], runs["fr3"], "rate", GAC_FAKE_RATE="100")
    assert rc == 6 and "update rate is 100 Hz" in calls, calls
    _, _, calls, rc = _replay(exports["fr3"], runs["fr3"], "mass", params={"tool.mass": "double -1.0"})
    assert rc == 6 and "tool.mass" in calls, calls
    _, _, calls, rc = _replay(exports["fr3"], runs["fr3"], "type", params={"tool.mass": "int 2"})
    assert rc == 5, calls  # an integer where a double is declared: rclcpp throws in on_init, init fails


@needs_cxx
def test_collision_threshold_starts_the_clean_stop(exports: dict[str, Path], runs: dict[str, Any]) -> None:
    states, robot, tau_ref, _ = runs["fr3"]
    force = np.linalg.norm(states.wrench_ext[:, :3], axis=1)
    limit = 0.5 * float(np.max(force))
    log, sent, calls, rc = _replay(
        exports["fr3"], runs["fr3"], "collide", params={"collision.force_N": f"double {limit!r}"}
    )
    assert rc == 0, calls
    assert log is not None and sent is not None
    above = np.flatnonzero(force > limit)
    trip = int(above[0]) + 2  # three cycles in a row above it (the first run of three)
    for k in above:
        if np.all(force[k : k + 3] > limit):
            trip = int(k) + 2
            break
    tol = 1e-9 * float(np.max(np.abs(tau_ref)))
    np.testing.assert_allclose(sent[:trip], tau_ref[:trip], rtol=0, atol=tol)  # the law's torque until the trip
    ramp = sent[trip : trip + 200]  # then the ramp: the trip's cycle at 199/200 of it, down to 0
    scale = 1.0 - np.arange(1, 201)[: len(ramp)] / 200.0
    np.testing.assert_allclose(ramp, scale[:, None] * tau_ref[trip : trip + len(ramp)], rtol=0, atol=tol)
    assert len(sent) > trip + 200 and np.all(sent[trip + 200 :] == 0.0)  # then 0 until deactivated


@needs_cxx
def test_missing_and_non_finite_states_go_to_the_librarys_guard(exports: dict[str, Path], runs: dict[str, Any]) -> None:
    """A NaN velocity in cycle 300's state and, in cycle 600, the first position handle held by the hardware
    (get_optional gives nullopt): both cycles reach the library as unusable samples (BAD_INPUT), are counted,
    and every command stays finite."""
    states, robot, tau_ref, task = runs["fr3"]
    qdot = np.array(states.qdot, float)
    qdot[300, 2] = math.nan
    bad = (_Read(states.q, qdot, states.wrench_ext, states.tau), robot, tau_ref, task)
    log, sent, calls, rc = _replay(exports["fr3"], bad, "badstate", GAC_FAKE_LOCK_STATE_AT="600")
    assert rc == 0, calls
    assert log is not None and sent is not None
    assert log["status"][300] == 2 and log["status"][600] == 2  # NAME_BAD_INPUT
    assert np.all(np.isfinite(sent)) and len(sent) == len(states)
    assert "1 values missing, 1 not finite" in calls
    assert _rel(sent[:300], tau_ref[:300]) < 1e-9


@needs_cxx
def test_command_gravity_and_dry_run(exports: dict[str, Path], runs: dict[str, Any]) -> None:
    states, robot, tau_ref, _ = runs["fr3"]
    _, sent, calls, rc = _replay(exports["fr3"], runs["fr3"], "grav", params={"command_gravity": "bool true"})
    assert rc == 0, calls
    g = np.array([robot.gravity(q) for q in states.q])
    assert _rel(sent - g, tau_ref) < 1e-9  # out.tau plus the library's g(q), for a hardware without its own
    log, sent, calls, rc = _replay(exports["fr3"], runs["fr3"], "dry", params={"dry_run": "bool true"})
    assert rc == 0, calls
    assert log is not None and sent is not None
    assert np.all(sent == 0.0)  # nothing applied
    assert _rel(log["tau"], tau_ref) < 1e-9  # the law ran and was logged
