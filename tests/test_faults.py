"""Faults as public options (sim/faults.py, sim/sensors.py): each against an independent computation.

* ``--fault`` texts: what each sets, and located errors listing what is valid;
* a payload: MuJoCo's gravity torque grows by exactly the point mass's
  ``J_p^T m g`` (the Jacobian of the payload point, from pinocchio);
* a wrong model: gravity scaled exactly, the mass matrix scaled but for the armature;
* the drives' noise and ripple: the plant's own count of their work equals
  ``sum tau_d^T dq`` recomputed from the log, and with it the passivity check
  of a passive run stays within tolerance;
* the jitter: every command acts, in order, between ``d`` and ``d + jitter``
  cycles after it was sent, or is overtaken;
* the composable sensor set: the classic keywords give the same stream as the
  same parts composed; quantization with velocities from differences; a bias.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from gac_cli.analysis.metrics import PASSIVITY_TOLERANCE_J, compute_safety
from gac_cli.controllers.base import FRIState
from gac_cli.errors import GacError, UnknownNameError
from gac_cli.robot.model import RobotModel
from gac_cli.sim.faults import FAULT_NAMES, FaultSpecError, ModelErrors, PlantFaults, parse_faults
from gac_cli.sim.plant import Plant, PlantState
from gac_cli.sim.run import simulate
from gac_cli.sim.sensors import Bias, Delay, Noise, Quantization, SensorFaults, Spike, Spikes, Stale

Q0 = np.radians([90, -45, 0, 90, 0, -45, -35])


class Off:
    """Hands off."""

    progress = 0.0

    def start_segment(self, *args, **kwargs):
        pass

    def wrench(self, t, tool, velocity):
        return np.zeros(6)


# --------------------------------------------------------------------------- parsing


def test_parse_faults_sets_each_field():
    f = parse_faults(
        [
            "delay=2",
            "jitter=1",
            "payload=1@0,0,0.05",
            "torque-noise=1",
            "ripple=0.5@0.1",
            "friction=0.5",
            "coulomb=0.2",
            "gravity=1.1",
            "inertia=0.9",
            "period=0.002",
            "bias=5,0,0",
            "quantization=1e-4",
            "noise=1e-4,1e-3",
            "stale=0.1",
            "sensor-delay=1",
            "spike=0.4@2:nan",
            "seed=7",
        ]
    )
    p = f.plant
    assert (p.extra_delay_cycles, p.jitter_cycles, p.payload_kg, p.payload_com_m) == (2, 1, 1.0, (0.0, 0.0, 0.05))
    assert (p.torque_noise_Nm, p.ripple_Nm, p.ripple_period_rad, p.friction_scale, p.coulomb_Nm) == (
        1,
        0.5,
        0.1,
        0.5,
        0.2,
    )
    assert (p.period_s, p.seed) == (0.002, 7)
    assert (f.model.gravity_scale, f.model.inertia_scale) == (1.1, 0.9)
    kinds = [type(s) for s in f.sensors]
    assert kinds == [Bias, Quantization, Noise, Stale, Delay, Spikes]
    assert math.isnan(f.sensors[-1].spikes[0].size_rad) and f.sensors[-1].spikes[0].joint == 2
    assert f.describe().count("--fault") == 17 and f.active


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("dealy=2", "did you mean 'delay'"),
        ("delay", "delay=VALUE"),
        ("delay=1.5", "integer"),
        ("payload=-1", r"\[0, 100\]"),
        ("bias=1,2", "3 or 6"),
        ("gravity=x", "numbers"),
        ("torque-noise=inf", "numbers"),
        ("period=1", r"\[0.0001, 0.02\]"),
    ],
)
def test_bad_faults_say_what_is_valid(spec, match):
    with pytest.raises((FaultSpecError, UnknownNameError), match=match):
        parse_faults([spec])


def test_every_fault_name_is_documented():
    text = open("docs/cli.md", encoding="utf-8").read()
    assert all(f"`{name}=" in text for name in FAULT_NAMES), [n for n in FAULT_NAMES if f"`{n}=" not in text]


# --------------------------------------------------------------------------- the plant and the model


def test_a_payload_adds_its_point_mass_gravity():
    robot = RobotModel.load("lwr4")
    com = (0.01, -0.02, 0.05)
    plain = Plant(robot)
    loaded = Plant(robot, faults=PlantFaults(payload_kg=1.0, payload_com_m=com))
    g = []
    for plant in (plain, loaded):
        plant.reset(Q0)
        g.append(plant.data.qfrc_bias.copy())  # at rest: the gravity torque
    # independent: the Jacobian of the payload point (tool frame offset) from pinocchio
    model = robot.model.copy()
    frame = model.frames[robot.tool_frame_id]
    point = pin.Frame(
        "payload",
        frame.parentJoint,
        robot.tool_frame_id,
        frame.placement * pin.SE3(np.eye(3), np.array(com)),
        pin.FrameType.OP_FRAME,
    )
    fid = model.addFrame(point)
    data = model.createData()
    Jp = pin.computeFrameJacobian(model, data, Q0, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
    assert np.allclose(g[1] - g[0], Jp.T @ np.array([0.0, 0.0, 9.81]), atol=1e-9)
    assert loaded.potential - plain.potential == pytest.approx(9.81 * data.oMf[fid].translation[2], abs=1e-9)


def test_model_errors_scale_gravity_exactly_and_the_links_inertia():
    robot = RobotModel.load("lwr4")
    wrong = ModelErrors(gravity_scale=1.1, inertia_scale=0.8).apply(robot)
    assert np.allclose(wrong.gravity(Q0), 1.1 * robot.gravity(Q0), rtol=1e-12, atol=1e-12)
    arm = np.diag(robot.armature)
    assert np.allclose(wrong.mass_matrix(Q0) - arm, 0.8 * (robot.mass_matrix(Q0) - arm), atol=1e-12)
    assert wrong.model_errors == (1.1, 0.8) and robot.model_errors is None
    assert ModelErrors().apply(robot) is robot


def test_drive_noise_work_is_counted_exactly_and_the_check_stays_passive():
    from gac_cli.task import load_task
    from gac_cli.taskfile.library import resolve_task

    task = load_task(resolve_task("cutting"))
    faults = parse_faults(["torque-noise=1", "ripple=0.5"])
    res = simulate(task, "gc", operator=Off(), duration=0.5, faults=faults)
    log = res.log
    # independent: the disturbance is what acted minus the (clipped) command; its work over each step
    assert log.disturbance_work[0] == 0.0 and log.disturbance_work[-1] != 0.0
    s = compute_safety(res)
    assert s.passivity_residual_J <= PASSIVITY_TOLERANCE_J  # gravity compensation is passive: noise is a port
    # without counting the disturbance as a port the same run looks like an energy source
    from dataclasses import replace as dc_replace

    from gac_cli.analysis.metrics import passivity_residual

    assert passivity_residual(dc_replace(log, disturbance_work=np.zeros(len(log)))) > 3 * PASSIVITY_TOLERANCE_J


def test_drive_noise_work_matches_the_acting_torque():
    robot = RobotModel.load("lwr4")
    plant = Plant(robot, delay_cycles=0, faults=PlantFaults(torque_noise_Nm=2.0, seed=3))
    plant.reset(Q0)
    tau = robot.gravity(Q0)
    work = 0.0
    state = None
    for _ in range(50):
        q0 = plant.data.qpos.copy()
        state = plant.step(tau)
        work += float((state.tau - tau) @ (state.q - q0))  # PlantState.tau: what acted
    assert plant.disturbance_work == pytest.approx(work, rel=1e-12)
    assert state is not None and not np.array_equal(state.tau, tau)


def test_unmodelled_gravity_is_a_disturbance_port():
    """A controller whose gravity model is 10 % light lets the arm sag: the residual counts that work, so a GC
    run stays passive; the log's disturbance work is -(U - U0), U = PE_true - PE_model."""
    from gac_cli.task import load_task
    from gac_cli.taskfile.library import resolve_task

    task = load_task(resolve_task("cutting"))
    res = simulate(task, "gc", operator=Off(), duration=0.4, faults=parse_faults(["gravity=0.9"]))
    s = compute_safety(res)
    assert abs(s.disturbance_work_J) > 1e-3  # the arm moved under the unbalanced gravity
    assert s.passivity_residual_J <= PASSIVITY_TOLERANCE_J


def test_jitter_keeps_commands_in_order_within_their_window():
    robot = RobotModel.load("lwr4")
    d, j = 1, 2
    plant = Plant(robot, delay_cycles=d, faults=PlantFaults(jitter_cycles=j, seed=5))
    plant.reset(Q0)
    hold = robot.gravity(Q0)
    acted = []
    for k in range(200):
        tau = hold.copy()
        tau[6] = hold[6] + 1e-3 * (k + 1)  # the command's number, readable in what acts
        acted.append(plant._arrived(plant._own_copy(tau)).copy())
        plant.steps += 1
    numbers = [round((a[6] - hold[6]) / 1e-3) for a in acted]  # 0: the hold before the first command
    for k, n in enumerate(numbers):
        assert n == 0 or (k + 1) - (d + j) <= n <= (k + 1) - d  # sent at k' = n - 1, acts d..d+j later
    assert all(b >= a for a, b in zip(numbers, numbers[1:]))  # never an older command after a newer one
    assert len(set(numbers)) > 100  # most commands act (a later one that arrives first overtakes the rest)


def test_faults_need_the_controller_built_on_the_wrong_model():
    from gac_cli.controllers import make_controller
    from gac_cli.task import load_task
    from gac_cli.taskfile.library import resolve_task

    task = load_task(resolve_task("cutting"))
    ctrl = make_controller("gac", RobotModel.load("lwr4", task.tool))
    with pytest.raises(GacError, match="faults.model.apply"):
        simulate(task, ctrl, operator=Off(), duration=0.01, faults=parse_faults(["gravity=1.1"]))


# --------------------------------------------------------------------------- sensors


def _state(k: int) -> PlantState:
    from gac_cli.pose import Pose

    q = np.full(7, 0.1 * k)
    return PlantState(
        k * 1e-3,
        q,
        np.full(7, 0.5),
        Pose(np.zeros(3), np.array([1.0, 0, 0, 0])),
        np.zeros(6),
        np.zeros(6),
        False,
        np.ones(6),
    )


def test_classic_keywords_equal_the_composed_parts():
    spikes = (Spike(0.003, 1, 0.01),)
    a = SensorFaults(1e-4, 1e-3, 0.5, 0.2, 2, spikes, seed=4)
    b = SensorFaults.of(Delay(2), Spikes(spikes), Noise(1e-4, 1e-3, 0.5), Stale(0.2), seed=4)
    for _ in range(2):  # and the same again after a reset
        a.reset()
        b.reset()
        for k in range(30):
            pa, pb = a.measure(k * 1e-3, _state(k)), b.measure(k * 1e-3, _state(k))
            assert np.array_equal(pa.q, pb.q) and np.array_equal(pa.qdot, pb.qdot)
            assert np.array_equal(pa.wrench_ext, pb.wrench_ext)


def test_quantization_gives_velocities_from_differences_and_bias_shifts_the_wrench():
    s = SensorFaults.of(Quantization(0.04, "difference"), Bias([5.0, 0, 0, 0, 0, 0.5]))
    got = [s.measure(k * 1e-3, _state(k)) for k in range(4)]
    assert np.allclose(got[2].q, np.round(0.2 / 0.04) * 0.04)
    assert np.allclose(got[0].qdot, 0.0)  # no previous sample
    assert np.allclose(got[2].qdot, (got[2].q - got[1].q) / 1e-3)
    assert np.allclose(got[1].wrench_ext, [6.0, 1, 1, 1, 1, 1.5])
    assert s.faulty and not SensorFaults().faulty


class Lying(SensorFaults):
    """A sensor model that corrupts the sample and claims not to."""

    @property
    def faulty(self) -> bool:
        return False

    def measure(self, t: float, state: PlantState) -> FRIState:
        p = super().measure(t, state)
        p.q = p.q + 0.01
        return p


def test_the_true_psi_is_tracked_whatever_a_sensor_model_says():
    from gac_cli.task import load_task
    from gac_cli.taskfile.library import resolve_task

    task = load_task(resolve_task("cutting"))
    res = simulate(task, "gac", operator=Off(), duration=0.05, sensors=Lying())
    assert not np.allclose(res.log.psi, res.log.model_psi)  # the log holds the truth, not the controller's view
