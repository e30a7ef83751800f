"""The plant's torque low-pass (``--fault torque-filter=HZ``): libfranka's ``lowpassFilter`` on the commanded torque.

The filter, ``y_k = a x_k + (1 - a) y_(k-1)`` with ``a = T / (T + 1 / (2 pi f_c))``, acts on each command
before the delay queue and the torque clip (where libfranka applies it: on the controller's side, before the
command travels and before the robot's limits). These tests check its step response, that the compiled and
the Python plants still agree bit for bit with it, that without it nothing changed, and the FR3 run the
libfranka glue is written for: the filter in the plant and the controller told the glue's ``delay_cycles``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from helpers import library_task
from test_plant import CUT_Q0, _drive, needs_native

from gac_cli.app.arms import on_arm
from gac_cli.controllers import make_controller
from gac_cli.errors import UnknownNameError
from gac_cli.export.glue import FRANKA_CUTOFF_HZ, FRANKA_MAX_CUTOFF_HZ, delay_cycles
from gac_cli.export.loop_model import filter_gain, spectral_radius
from gac_cli.robot import RobotModel
from gac_cli.robot.arm import task_robot
from gac_cli.robot.model import ARMS
from gac_cli.sim.faults import FaultSpecError, PlantFaults, lowpass_gain, parse_faults
from gac_cli.sim.plant import Plant
from gac_cli.sim.run import simulate

FILTER = PlantFaults(torque_filter_hz=FRANKA_CUTOFF_HZ)


@pytest.fixture(scope="module")
def fr3() -> RobotModel:
    return RobotModel.load("fr3")


@pytest.fixture(scope="module")
def cutting_on_fr3():
    return on_arm(library_task("cutting"), "fr3").task


# ------------------------------------------------------------------------------------------ the fault


def test_the_fault_is_spelled_like_the_others():
    f = parse_faults(["torque-filter=100"])
    assert f.plant.torque_filter_hz == 100.0 and f.plant.active and f.describe() == "--fault torque-filter=100"
    # 0 is no filter, the same value as the default
    assert parse_faults(["torque-filter=0"]).plant == PlantFaults() and not parse_faults(["torque-filter=0"]).active
    for bad in ("torque-filter=-5", "torque-filter=abc", "torque-filter=inf"):
        with pytest.raises(FaultSpecError):
            parse_faults([bad])
    with pytest.raises(UnknownNameError, match="torque-filter"):  # the list of valid faults names it
        parse_faults(["torque-filtre=100"])


def test_the_gain_is_libfrankas_and_the_loop_models():
    T = ARMS["fr3"].period_s
    assert FILTER.torque_filter_gain(T) == lowpass_gain(FRANKA_CUTOFF_HZ, T) == filter_gain(FRANKA_CUTOFF_HZ, T)
    assert lowpass_gain(100.0, 1e-3) == pytest.approx(0.3858695, abs=1e-7)
    # at libfranka's kMaxCutoffFrequency and above: no filter (gain 1), as its control loop skips it
    assert PlantFaults(torque_filter_hz=FRANKA_MAX_CUTOFF_HZ).torque_filter_gain(T) == 1.0
    assert PlantFaults().torque_filter_gain(T) == 1.0


# ------------------------------------------------------------------------------ (a) the step response


@pytest.mark.parametrize("native", [False, pytest.param(True, marks=needs_native)])
@pytest.mark.parametrize("delay", [0, 1])
def test_step_response_is_the_closed_form(fr3, native, delay):
    """A step of the command from the hold: the acting torque is ``hold + step (1 - (1 - a)^k)``, k = 1, 2, ...

    The filter's state starts at the hold of reset (the plant has been holding it), and ``delay`` cycles of
    actuation delay shift the response, nothing else.
    """
    plant = Plant(fr3, delay_cycles=delay, native=native, faults=FILTER)
    assert plant.backend == ("compiled" if native else "python")
    a = lowpass_gain(FRANKA_CUTOFF_HZ, plant.dt)
    q0 = np.radians([0.0, -30.0, 0.0, -120.0, 0.0, 90.0, 45.0])
    for _run in range(2):  # reset resets the filter: the second response is the first
        plant.reset(q0)
        hold = fr3.gravity(q0)
        step = np.array([2.0, -3.0, 1.5, 2.5, -1.0, 0.5, 0.25])
        acting = np.array([plant.step(hold + step).tau for _ in range(40)])
        k = np.arange(1, 41 - delay)
        want = hold + step * (1.0 - (1.0 - a) ** k)[:, None]
        assert np.allclose(acting[:delay], hold, rtol=0, atol=1e-12)
        assert np.allclose(acting[delay:], want, rtol=0, atol=1e-12)
        assert plant.saturated_steps == 0


def test_the_filter_acts_before_the_torque_limit(fr3):
    """libfranka filters before the robot's limits: a step beyond a limit saturates once the *filtered*
    torque reaches it (clipping first would give ``a (limit - hold)`` in the first cycle), and the filter's state is
    not clipped (the response keeps rising towards the command behind the clip)."""
    plant = Plant(fr3, delay_cycles=0, native=False, faults=FILTER)
    q0 = np.radians([0.0, -30.0, 0.0, -120.0, 0.0, 90.0, 45.0])
    plant.reset(q0)
    a = lowpass_gain(FRANKA_CUTOFF_HZ, plant.dt)
    hold = fr3.gravity(q0)
    lim = fr3.tau_limit[6]
    cmd = hold.copy()
    cmd[6] = hold[6] + 1.6 * (lim - hold[6])
    out = [plant.step(cmd).tau[6] for _ in range(6)]
    free = hold[6] + (cmd[6] - hold[6]) * (1.0 - (1.0 - a) ** np.arange(1, 7))
    assert np.allclose(out, np.minimum(free, lim), rtol=0, atol=1e-12)
    assert free[0] < lim < free[-1] and 0 < plant.saturated_steps < 6


# ---------------------------------------------------------------- (b) the compiled plant, bit for bit


@needs_native
@pytest.mark.parametrize(
    "faults",
    [FILTER, dataclasses.replace(FILTER, jitter_cycles=2, torque_noise_Nm=1.0, ripple_Nm=0.5, seed=4)],
    ids=["filter", "filter+jitter+noise+ripple"],
)
def test_compiled_and_python_plants_agree_bit_for_bit_with_the_filter(fr3, faults):
    """tests/test_plant.py's scripted drive (saturation, contact-free, a joint past its range) with the filter:
    every output, count and flag identical; twice on the same plant (reset resets the filter)."""
    q0 = np.radians([0.0, -30.0, 0.0, -120.0, 0.0, 90.0, 45.0])
    q0[3] = fr3.q_upper[3] - 0.01
    qdot0 = np.array([0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    fast, slow = (
        Plant(fr3, delay_cycles=1, native=True, faults=faults),
        Plant(fr3, delay_cycles=1, native=False, faults=faults),
    )
    assert (fast.backend, slow.backend) == ("compiled", "python")
    a = _drive(fast, fr3, q0, qdot0, 300, 0)
    b = _drive(slow, fr3, q0, qdot0, 300, 0)
    again = _drive(fast, fr3, q0, qdot0, 300, 0)
    assert a[-4][0] > 0  # the clip after the filter was exercised
    for rows in (b, again):
        assert len(a) == len(rows)
        for i, (x, y) in enumerate(zip(a, rows)):
            for u, v in zip(x, y) if isinstance(x, tuple) else [(x, y)]:
                assert np.array_equal(u, v), (i, u, v)
    # and the filter did something: the same drive without it differs
    unfiltered = Plant(fr3, delay_cycles=1, native=True, faults=dataclasses.replace(faults, torque_filter_hz=None))
    plain = _drive(unfiltered, fr3, q0, qdot0, 300, 0)
    assert not np.array_equal(plain[5][8], a[5][8])


# ---------------------------------------------------------------------------- (c) without the filter


def test_without_the_filter_a_run_is_unchanged(cutting_on_fr3):
    """No filter (the default, 0, or at libfranka's no-filter cutoff): the same log, array for array; with it,
    another. (That the default plant is the one before the filter existed was checked once against the previous
    plant files: the same log digest, docs/safety.md "Faults".)"""
    logs = [
        simulate(cutting_on_fr3, "gac", 0, duration=0.3, faults=parse_faults(specs)).log
        for specs in ([], ["torque-filter=0"], [f"torque-filter={FRANKA_MAX_CUTOFF_HZ:g}"], ["torque-filter=100"])
    ]
    fields = [f.name for f in dataclasses.fields(logs[0])]
    for other in logs[1:3]:
        for name in fields:
            assert np.array_equal(np.asarray(getattr(logs[0], name)), np.asarray(getattr(other, name))), name
    assert not np.array_equal(logs[0].q, logs[3].q)


def test_without_the_filter_the_plant_steps_as_before():
    """The default plant has no filter state at all (the step skips it), and its torques act as commanded."""
    robot = RobotModel.load("lwr4")
    for faults in (None, PlantFaults(torque_filter_hz=0.0), PlantFaults(torque_filter_hz=FRANKA_MAX_CUTOFF_HZ)):
        plant = Plant(robot, delay_cycles=0, faults=faults)
        assert plant._lowpass is None
        plant.reset(CUT_Q0)
        tau = robot.gravity(CUT_Q0) + 1.0
        assert np.array_equal(plant.step(tau).tau, tau)


# ------------------------------------------------------------- (d) the FR3 behind libfranka, simulated


def test_cutting_on_the_fr3_with_libfrankas_filter_and_the_glues_delay(cutting_on_fr3):
    """The run the libfranka glue is for: the FR3's one cycle of actuation delay and libfranka's 100 Hz low-pass in
    the plant, the controller told the glue's ``delay_cycles`` (3): inside the tube and passive; the loop model
    of that loop (export/loop_model.py) decays."""
    info = ARMS["fr3"]
    told = delay_cycles("libfranka", info.period_s, info.delay_cycles).cycles
    assert told > info.delay_cycles  # the glue tells more than the actuation delay: the filter's lag
    ctrl = make_controller("gac", task_robot(cutting_on_fr3), delay_cycles=told, dt=info.period_s)
    faults = parse_faults([f"torque-filter={FRANKA_CUTOFF_HZ:g}"])
    res = simulate(cutting_on_fr3, ctrl, 0, faults=faults)  # the plant's delay: the FR3's (interface_of)
    assert res.delay_cycles == info.delay_cycles == 1
    assert res.status == "completed" and res.metrics.max_psi < 1.0 and res.passive
    rho = spectral_radius(told, FRANKA_CUTOFF_HZ, actual=info.delay_cycles, period_s=info.period_s)
    assert rho < 1.0
    # the loop model's other verdict: told only the actuation delay, the same loop grows
    assert spectral_radius(info.delay_cycles, FRANKA_CUTOFF_HZ, actual=info.delay_cycles) > 1.0


def test_a_push_to_the_barrier_behind_libfrankas_filter(cutting_on_fr3):
    """A 50 N ramp along grad psi (gac stress's hand) drives the tool towards the barrier: told the glue's delay the
    loop holds it well inside and passive; told only the actuation delay (the loop model's rho 1.03) the same push
    overshoots about twice as far (psi* 0.975 against 0.454, measured, docs/safety.md "Faults") but does not
    diverge in the simulated plant. Records the measured consequence, not a promise of the told-1 loop."""
    from gac_cli.app import stress

    info = ARMS["fr3"]
    robot = task_robot(cutting_on_fr3)
    dirs = stress.worst_directions(cutting_on_fr3, robot, np.radians(cutting_on_fr3.spec.robot.q0_deg))
    faults = parse_faults([f"torque-filter={FRANKA_CUTOFF_HZ:g}"])
    glue, bare = delay_cycles("libfranka", info.period_s, info.delay_cycles).cycles, info.delay_cycles
    peak: dict[int, float] = {}
    for told in (glue, bare):
        hand: Any = stress.PushHand(cutting_on_fr3, stress.profile("ramp"), dirs, 50.0, 0.0, gradient=True)
        ctrl = make_controller("gac", robot, delay_cycles=told, dt=info.period_s)
        res = simulate(cutting_on_fr3, ctrl, operator=hand, duration=stress.DURATION_S, faults=faults)
        assert res.delay_cycles == info.delay_cycles and res.passive, told
        peak[told] = res.metrics.max_psi
    assert peak[glue] < 0.6 and peak[glue] * 1.5 < peak[bare] < 1.0, peak


def test_the_glues_loop_from_the_command_line(tmp_path):
    """``gac simulate --robot fr3 --delay D --fault delay=1-D --fault torque-filter=100``: the controller told the
    libfranka glue's delay D over a plant of one cycle and the filter; a plant delay below zero is refused."""
    import json

    from helpers import run_gac

    info = ARMS["fr3"]
    told = delay_cycles("libfranka", info.period_s, info.delay_cycles).cycles
    plant = info.delay_cycles  # the arm's own delay, without the filter's lag
    r = run_gac("simulate", "cutting", "--robot", "fr3", "--delay", str(told), "--fault", f"delay={plant - told}",
                "--fault", "torque-filter=100", "--out", str(tmp_path / "run"), "--json")  # fmt: skip
    assert r.code == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["metrics"]["max_psi"] < 1.0 and data["passive"] is True
    bad = run_gac("simulate", "cutting", "--delay", "0", "--fault", "delay=-1", "--out", str(tmp_path / "bad"))
    assert bad.code != 0 and "the plant's delay would be -1 cycles" in bad.stderr and "Traceback" not in bad.stderr
    assert parse_faults(["delay=-2"]).plant.extra_delay_cycles == -2
    with pytest.raises(FaultSpecError, match=r"expected an integer >= 0"):
        parse_faults(["jitter=-1"])
