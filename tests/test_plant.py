"""The MuJoCo plant: rest under gravity compensation, wrench application, saturation, contact, energy, delay.

The physics tests run the plant without actuation delay (``delay_cycles=0``: the torque acts in the
period it is commanded, as the recorded reference sequences were made); the delay has tests of its own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gac_cli.errors import GacError, NumericalError
from gac_cli.pose import Pose
from gac_cli.quaternion import angle_between, from_axis_angle
from gac_cli.robot import RobotModel
from gac_cli.sim import native
from gac_cli.sim import plant as gac_plant
from gac_cli.sim.environment import EnvironmentObject, Plane, Sphere
from gac_cli.sim.native import native_plant
from gac_cli.sim.plant import Plant, PlantState

DEG = np.pi / 180
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
CUT_Q0 = np.array([90, -45, 0, 90, 0, -45, -35]) * DEG
CUT_TOOL = Pose(np.array([0.0, 0.0, 0.1265]), IDENTITY)
# a tool well off the flange axis and rotated, so that the moment shift matters
ODD_TOOL = Pose(np.array([0.2628, 0.0013, 0.0503]), from_axis_angle([1, 0, 1], 0.5))


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return RobotModel.load("lwr4", tool=CUT_TOOL)


@pytest.fixture(scope="module")
def odd_robot() -> RobotModel:
    return RobotModel.load("lwr4", tool=ODD_TOOL)


def test_reset_state_matches_model(odd_robot):
    plant = Plant(odd_robot, delay_cycles=0)
    s = plant.reset(CUT_Q0)
    assert isinstance(s, PlantState) and s.t == 0.0
    want = odd_robot.fk(CUT_Q0)
    assert np.allclose(s.tool.p, want.p, atol=1e-12)
    assert angle_between(s.tool.Q, want.Q) < 1e-9
    assert np.allclose(s.q, CUT_Q0) and np.allclose(s.qdot, 0)
    assert np.allclose(s.wrench_env, 0) and np.allclose(s.wrench_ext, 0)


def test_gravity_compensation_holds_still(robot):
    plant = Plant(robot, delay_cycles=0)
    s = plant.reset(CUT_Q0)
    for _ in range(2000):
        s = plant.step(robot.gravity(s.q), np.zeros(6))
    assert s.t == pytest.approx(2.0)
    assert plant.sim_time == pytest.approx(2.0)
    assert np.max(np.abs(s.q - CUT_Q0)) < 1e-6
    assert np.linalg.norm(s.tool.p - robot.fk(CUT_Q0).p) < 1e-6
    assert plant.saturated_steps == 0
    # without compensation it falls: the test can fail
    s = plant.reset(CUT_Q0)
    for _ in range(200):
        s = plant.step(np.zeros(7), np.zeros(6))
    assert np.max(np.abs(s.q - CUT_Q0)) > 1e-2


@pytest.mark.parametrize("wrench", [[10.0, 0, 0, 0, 0, 0], [0, -5.0, 8.0, 0, 0, 0], [3.0, 2.0, -4.0, 0.3, -0.2, 0.5]])
def test_wrench_acts_at_tool_point(odd_robot, wrench):
    """First-step velocity equals dt (M + dt D)^-1 J^T w (pinocchio; implicit damping): checks the CoM moment shift."""
    w = np.array(wrench)
    plant = Plant(odd_robot, delay_cycles=0)
    plant.reset(CUT_Q0)
    s = plant.step(odd_robot.gravity(CUT_Q0), w)
    J = odd_robot.jacobian(CUT_Q0)
    M = odd_robot.mass_matrix(CUT_Q0)
    # implicitfast treats the joint damping implicitly: (M + dt D) qdot1 = dt J^T w from rest
    want = plant.dt * np.linalg.solve(M + plant.dt * np.diag(odd_robot.joint_damping), J.T @ w)
    assert np.allclose(s.qdot, want, rtol=1e-6, atol=1e-9 * np.abs(want).max())
    assert np.allclose(s.wrench_ext, w)


def test_force_moves_tool_along_it(robot):
    """From rest the tool accelerates along J M^-1 J^T f (positive along f); check direction and sign."""
    plant = Plant(robot, delay_cycles=0)
    s = plant.reset(CUT_Q0)
    p0 = s.tool.p.copy()
    f = np.array([0.0, 1.0, -1.0]) / np.sqrt(2) * 10.0
    w = np.concatenate((f, np.zeros(3)))
    J = robot.jacobian(CUT_Q0)
    a_pred = (J @ np.linalg.solve(robot.mass_matrix(CUT_Q0), J.T @ w))[:3]
    for _ in range(20):
        s = plant.step(robot.gravity(s.q), w)
    d = s.tool.p - p0
    assert np.linalg.norm(d) > 1e-4
    assert d @ a_pred / (np.linalg.norm(d) * np.linalg.norm(a_pred)) > 0.99
    assert d @ f > 0.3 * np.linalg.norm(d) * np.linalg.norm(f)  # "roughly along" f
    # the reported velocity is the tool point's: compare with J qdot
    assert np.allclose(s.tool_velocity, robot.jacobian(s.q) @ s.qdot, atol=1e-9)
    # the opposite force moves it the opposite way
    s = plant.reset(CUT_Q0)
    for _ in range(20):
        s = plant.step(robot.gravity(s.q), -w)
    assert (s.tool.p - p0) @ d < 0


def test_torque_saturation_counted(robot):
    plant = Plant(robot, delay_cycles=0)
    s = plant.reset(CUT_Q0)
    assert plant.saturated_steps == 0
    tau = robot.gravity(CUT_Q0)
    tau[5] = 500.0  # A6 limit is 38 Nm
    for _ in range(3):
        s = plant.step(tau, np.zeros(6))
    assert s.saturated and plant.saturated_steps == 3
    assert s.tau[5] == pytest.approx(38.0)
    s = plant.step(robot.gravity(s.q), np.zeros(6))
    assert not s.saturated and plant.saturated_steps == 3
    with pytest.raises(NumericalError):
        plant.step(np.full(7, np.nan), np.zeros(6))


def test_sphere_pushes_out_only_inside():
    sph = Sphere([0, 0.5585, -0.0869], 0.2, 2000.0)
    c = sph.center
    u = np.array([0.0, 0.6, 0.8])
    inside = sph.wrench(Pose(c + 0.19 * u, IDENTITY), np.zeros(6))
    assert np.allclose(inside[:3], 2000.0 * 0.01 * u) and np.allclose(inside[3:], 0)
    assert np.allclose(sph.wrench(Pose(c + 0.21 * u, IDENTITY), np.zeros(6)), 0)
    assert np.allclose(sph.wrench(Pose(c + 0.2 * u, IDENTITY), np.zeros(6)), 0)


def test_plane_one_sided():
    pl = Plane([0, 0, 0.1], [0, 0, 1], stiffness=1000.0, damping=10.0)
    below = pl.wrench(Pose(np.array([0.3, 0.2, 0.09]), IDENTITY), np.zeros(6))
    assert np.allclose(below, [0, 0, 10.0, 0, 0, 0])
    assert np.allclose(pl.wrench(Pose(np.array([0, 0, 0.11]), IDENTITY), np.zeros(6)), 0)
    # leaving fast: damping would pull, but a wall never pulls
    assert np.allclose(pl.wrench(Pose(np.array([0, 0, 0.099]), IDENTITY), np.array([0, 0, 5.0, 0, 0, 0])), 0)
    # entering: damping adds
    entering = pl.wrench(Pose(np.array([0, 0, 0.099]), IDENTITY), np.array([0, 0, -0.1, 0, 0, 0]))
    assert entering[2] == pytest.approx(1.0 + 1.0)


def test_sphere_contact_in_simulation(robot):
    """Push the tool into a sphere: the environment wrench appears, points out, and the tool is held near the surface."""
    x0 = robot.fk(CUT_Q0).p
    normal = np.array([0.0, 0.0, 1.0])
    sph = Sphere(x0 - normal * 0.2 + normal * 0.002, 0.2, 2000.0)  # tool 2 mm inside at start
    plant = Plant(robot, [sph], delay_cycles=0)
    s = plant.reset(CUT_Q0)
    assert s.wrench_env[2] == pytest.approx(2000 * 0.002, rel=1e-6)
    for _ in range(1500):
        s = plant.step(robot.gravity(s.q), np.array([0, 0, -4.0, 0, 0, 0]))
    # equilibrium: 4 N push against KS = 2000 N/m -> 2 mm inside
    depth = sph.radius - np.linalg.norm(s.tool.p - sph.center)
    assert depth == pytest.approx(0.002, abs=3e-4)
    assert s.wrench_env[2] > 3.0
    assert np.allclose(s.wrench_ext, s.wrench_env + np.array([0, 0, -4.0, 0, 0, 0]))


def test_kinetic_energy_never_grows(robot):
    plant = Plant(robot, delay_cycles=0)
    qd0 = np.array([0.5, -0.4, 0.8, 0.6, -1.0, 1.2, 1.5])
    s = plant.reset(CUT_Q0, qd0)
    ke = [robot.kinetic_energy(s.q, s.qdot)]
    assert plant.kinetic_energy() == pytest.approx(ke[0], rel=1e-9)
    for _ in range(1000):
        s = plant.step(robot.gravity(s.q), np.zeros(6))
        ke.append(robot.kinetic_energy(s.q, s.qdot))
    ke = np.array(ke)
    assert np.all(np.diff(ke) <= 1e-9 * ke[0])
    assert ke[-1] < 0.5 * ke[0]  # the joint friction dissipates


def test_substeps_consistent(robot):
    w = np.array([5.0, -3.0, 2.0, 0, 0, 0])
    out = []
    for sub in (1, 4):
        plant = Plant(robot, dt=1e-3, substeps=sub, delay_cycles=0)
        s = plant.reset(CUT_Q0)
        for _ in range(200):
            s = plant.step(robot.gravity(s.q), w)
        out.append(s)
        assert s.t == pytest.approx(0.2)
    moved = np.linalg.norm(out[0].tool.p - robot.fk(CUT_Q0).p)
    assert moved > 0.05
    assert np.linalg.norm(out[0].tool.p - out[1].tool.p) < 0.01 * moved


# ------------------------------------------- regression against recorded outputs
#
# tests/data/plant_reference.npz holds the outputs of Plant.step as it was
# implemented before the step was optimised (commit 4269003, MuJoCo 4.0.1),
# for scripted torque/wrench sequences: a plane and a sphere in contact part
# of the time, saturated steps, None and list inputs, substeps=3, a start
# above the velocity limits. A rewrite of the plant must reproduce them to
# REL_TOL of each field's scale (floating-point reassociation is allowed,
# different physics is not). With another MuJoCo version the recorded
# numbers need not hold; the physics checks above still run.

REFERENCE = Path(__file__).parent / "data" / "plant_reference.npz"
REL_TOL = 1e-12
# name: (substeps, steps, qdot0)
SCENARIOS = {"a": (1, 200, None), "b": (3, 60, None), "c": (1, 20, (0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0))}
FIELDS = ("t", "q", "qdot", "p", "Q", "v", "w_env", "w_ext", "tau", "saturated", "kinetic", "n_sat", "n_vel")
WRENCH_NONE_EVERY, TAU_LIST_EVERY, WRENCH_LIST_EVERY = 17, 23, 29


def _scripted_inputs(robot: RobotModel, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Torques (n, 7) and operator wrenches (n, 6); used to record the reference (the file keeps them)."""
    g = robot.gravity(CUT_Q0)
    rng = np.random.default_rng(7)
    taus, ws = np.zeros((n, 7)), np.zeros((n, 6))
    for k in range(n):
        taus[k] = g + 0.5 * np.sin(0.02 * k + np.arange(7)) + 0.05 * rng.standard_normal(7)
        if 40 <= k < 46:
            taus[k, 5] = 500.0  # A6 saturates
        if 90 <= k < 93:
            taus[k, [0, 3]] = (-400.0, 150.0)
        f = (12.0 * np.sin(0.01 * k), 4.0, -25.0 if k < 150 else 5.0)  # into the table, then up
        ws[k] = np.concatenate((f, 0.5 * np.array([np.cos(0.03 * k), -0.4, 0.2])))
    return taus, ws


def _environment(robot: RobotModel) -> list:
    x0 = robot.fk(CUT_Q0).p
    return [
        Plane(x0 + [0, 0, -0.004], [0.1, 0.0, 1.0], stiffness=8000.0, damping=30.0, name="table"),
        Sphere(x0 + [0.203, 0.02, -0.01], 0.2, 3000.0, name="ball"),
    ]


def _inputs(k: int, taus: np.ndarray, ws: np.ndarray):
    tau = taus[k].tolist() if k % TAU_LIST_EVERY == 0 else taus[k].copy()
    w = None if k % WRENCH_NONE_EVERY == 0 else (ws[k].tolist() if k % WRENCH_LIST_EVERY == 0 else ws[k].copy())
    return tau, w


def _replay(robot: RobotModel, substeps: int, qdot0, taus: np.ndarray, ws: np.ndarray) -> dict[str, np.ndarray]:
    """Run the plant on the inputs; all states are kept and read only at the end."""
    plant = Plant(robot, _environment(robot), substeps=substeps, delay_cycles=0)
    states = [plant.reset(CUT_Q0, qdot0)]
    extra = [(plant.kinetic, 0, 0)]
    for k in range(len(taus)):
        states.append(plant.step(*_inputs(k, taus, ws)))
        extra.append((plant.kinetic, plant.saturated_steps, plant.velocity_limit_steps))
    rows = [
        (s.t, s.q, s.qdot, s.tool.p, s.tool.Q, s.tool_velocity, s.wrench_env, s.wrench_ext, s.tau, s.saturated, *e)
        for s, e in zip(states, extra)
    ]
    return {f: np.array([r[i] for r in rows], float) for i, f in enumerate(FIELDS)}


def _record(path: Path = REFERENCE) -> None:
    """Write the reference file from the current plant: only ever from a trusted implementation."""
    import mujoco

    robot = RobotModel.load("lwr4", tool=ODD_TOOL)
    out: dict[str, np.ndarray] = {"mujoco_version": np.array(mujoco.__version__)}
    for name, (substeps, n, qdot0) in SCENARIOS.items():
        taus, ws = _scripted_inputs(robot, n)
        out[f"{name}/tau_cmd"], out[f"{name}/w_op"] = taus, ws
        for f, arr in _replay(robot, substeps, qdot0, taus, ws).items():
            out[f"{name}/{f}"] = arr
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **out)


def _deviation(got: np.ndarray, want: np.ndarray) -> float:
    """Largest |got - want| relative to the field's scale (its largest magnitude)."""
    scale = float(np.max(np.abs(want))) or 1.0
    return float(np.max(np.abs(got - want))) / scale


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(REFERENCE) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scripted_sequence_matches_reference(odd_robot, reference, name):
    """Within REL_TOL of the outputs recorded from the original implementation (same MuJoCo version)."""
    import mujoco

    substeps, n, qdot0 = SCENARIOS[name]
    taus, ws = reference[f"{name}/tau_cmd"], reference[f"{name}/w_op"]
    got = _replay(odd_robot, substeps, qdot0, taus, ws)
    # the scenario exercises what it is meant to
    assert (np.abs(got["w_env"]).sum(axis=1) > 0).sum() > n // 2
    if name != "c":
        assert got["n_sat"][-1] > 0
    if name == "c":
        assert got["n_vel"][-1] > 0
    if str(reference["mujoco_version"]) != mujoco.__version__:
        pytest.skip(f"reference recorded with MuJoCo {reference['mujoco_version']}, running {mujoco.__version__}")
    for f in FIELDS:
        want = reference[f"{name}/{f}"]
        assert got[f].shape == want.shape, f
        if f in ("saturated", "n_sat", "n_vel"):  # counts and flags: exactly
            np.testing.assert_array_equal(got[f], want, err_msg=f)
        else:
            assert _deviation(got[f], want) <= REL_TOL, f"{name} {f}: {_deviation(got[f], want):.3g} of its scale"


def test_reference_comparison_can_fail(odd_robot, reference):
    """A change of 1e-6 Nm in one torque of one step is seen by the comparison above (in q, qdot, p, v)."""
    taus, ws = reference["a/tau_cmd"].copy(), reference["a/w_op"]
    taus[5, 2] += 1e-6
    got = _replay(odd_robot, 1, None, taus, ws)
    for f in ("q", "qdot", "p", "v"):
        assert _deviation(got[f], reference[f"a/{f}"]) > 10 * REL_TOL, f


# ------------------------------------------------------------ environment


def test_environment_forces_are_minus_the_gradient_of_their_energy():
    """Elastic part of Sphere/Plane: f = -grad U, U = 1/2 k depth^2, by central differences; damping along n."""
    rng = np.random.default_rng(3)
    c, r, ks = np.array([0.1, 0.5, 0.2]), 0.2, 2000.0
    sph = Sphere(c, r, ks)
    n_raw = np.array([0.2, -0.1, 1.0])
    pl0 = Plane([0, 0, 0.1], n_raw, stiffness=1000.0)  # no damping: purely elastic
    pl = Plane([0, 0, 0.1], n_raw, stiffness=1000.0, damping=10.0)
    n = n_raw / np.linalg.norm(n_raw)

    def u_sphere(p):
        return 0.5 * ks * max(0.0, r - np.linalg.norm(p - c)) ** 2

    def u_plane(p):
        return 0.5 * 1000.0 * max(0.0, (np.array([0, 0, 0.1]) - p) @ n) ** 2

    h = 1e-7
    hits = 0
    for _ in range(500):
        p = c + rng.uniform(-0.25, 0.25, 3)
        v = rng.standard_normal(6)
        pose = Pose(p, IDENTITY)
        for obj, u in ((sph, u_sphere), (pl0, u_plane)):
            w = obj.wrench(pose, v)
            assert isinstance(w, np.ndarray) and w.shape == (6,) and not w[3:].any()
            grad = np.array([(u(p + h * e) - u(p - h * e)) / (2 * h) for e in np.eye(3)])
            assert np.allclose(w[:3], -grad, rtol=1e-5, atol=1e-5)
            hits += bool(w.any())
        # the damper adds -c vn along n while the wall pushes; a wall never pulls
        fn = pl0.wrench(pose, v)[:3] @ n - 10.0 * (v[:3] @ n)
        assert np.allclose(pl.wrench(pose, v)[:3], max(0.0, fn) * n if pl0.wrench(pose, v).any() else 0.0)
    assert hits > 200  # both in and out of contact were checked


def test_objects_from_spec_build_the_task_files_objects():
    from gac_cli.errors import UnknownNameError
    from gac_cli.sim.environment import objects_from_spec
    from gac_cli.task.model import load_task
    from gac_cli.taskfile.library import resolve_task

    cut = load_task(resolve_task("cutting")).spec.environment
    objs = objects_from_spec(cut)
    spheres = [item.sphere for item in cut if hasattr(item, "sphere")]
    assert spheres and [type(o) for o in objs] == [Sphere] * len(spheres)
    for o, s in zip(objs, spheres):
        assert o.name == s.name and o.radius == s.radius and o.stiffness == s.stiffness
        assert np.array_equal(o.center, s.center)
    fold = load_task(resolve_task("folding")).spec.environment
    planes = [item.plane for item in fold if hasattr(item, "plane")]
    objs = [o for o in objects_from_spec(fold) if isinstance(o, Plane)]
    assert planes and len(objs) == len(planes)
    for o, p in zip(objs, planes):
        assert o.name == p.name and o.stiffness == p.stiffness and o.damping == p.damping
        assert np.allclose(o.normal, np.asarray(p.normal) / np.linalg.norm(p.normal))
    with pytest.raises(UnknownNameError, match="sphere, plane"):
        objects_from_spec([{"cube": {}}])


# ----------------------------------------------------------------- limits


def test_lower_torque_limit_is_what_acts(robot):
    """A limit below the file's: MuJoCo applies exactly the clipped torque PlantState reports."""
    plant = Plant(robot, delay_cycles=0)
    plant.reset(CUT_Q0)
    lim = robot.tau_limit * 0.5
    plant.tau_limit = lim
    tau = robot.gravity(CUT_Q0)
    tau[5] = 30.0  # within the file's 38 Nm, above 19 Nm
    s = plant.step(tau)
    assert s.saturated and plant.saturated_steps == 1
    assert s.tau[5] == lim[5]
    np.testing.assert_array_equal(plant.data.qfrc_actuator, s.tau)


def test_higher_torque_limit_is_not_clipped_by_mujoco(robot):
    """A limit above the file's: 60 Nm on A6 (file: 38 Nm) acts in full, shown by the first step's velocity.

    From rest, (M + dt D) qdot1 = dt (tau - g) (implicit joint damping), with
    M, D, g from pinocchio; MuJoCo's clamp at 38 Nm would give a third less on A6.
    """
    plant = Plant(robot, delay_cycles=0)
    plant.reset(CUT_Q0)
    plant.tau_limit = 2.0 * robot.tau_limit
    g = robot.gravity(CUT_Q0)
    tau = g.copy()
    tau[5] = g[5] + 60.0
    s = plant.step(tau)
    assert not s.saturated and plant.saturated_steps == 0
    np.testing.assert_array_equal(s.tau, tau)
    np.testing.assert_array_equal(plant.data.qfrc_actuator, tau)
    M = robot.mass_matrix(CUT_Q0)
    want = plant.dt * np.linalg.solve(M + plant.dt * np.diag(robot.joint_damping), tau - g)
    assert np.allclose(s.qdot, want, rtol=1e-6, atol=1e-9 * np.abs(want).max())


def test_bad_limits_rejected(robot):
    from gac_cli.errors import GacError

    plant = Plant(robot, delay_cycles=0)
    for bad in (np.full(7, -1.0), np.full(7, np.nan), np.full(7, np.inf), np.ones(6)):
        with pytest.raises(GacError, match="tau_limit"):
            plant.tau_limit = bad
        with pytest.raises(GacError, match="qdot_limit"):
            plant.qdot_limit = bad
    assert np.array_equal(plant.tau_limit, robot.tau_limit)


def test_actuators_must_be_joint_torque_motors(tmp_path):
    """A gear of 2 would make ctrl half the joint torque: the plant refuses the file."""
    from gac_cli.errors import GacError

    src = (Path(gac_plant.__file__).parents[1] / "robot" / "lwr4.xml").read_text()
    path = tmp_path / "geared.xml"
    path.write_text(src.replace('<motor name="tau_A3" joint="A3"', '<motor name="tau_A3" joint="A3" gear="2"'))
    robot = RobotModel("lwr4", path, CUT_TOOL)
    with pytest.raises(GacError, match="tau_A3"):
        Plant(robot, delay_cycles=0)


# ------------------------------------------------------------------ misc


def test_returned_arrays_are_fresh(robot):
    """Nothing a PlantState holds is a buffer the plant writes to later, nor shared with another field or state."""
    x0 = robot.fk(CUT_Q0).p
    plant = Plant(robot, [Sphere(x0 - [0, 0, 0.198], 0.2, 2000.0)], delay_cycles=0)
    states = [plant.reset(CUT_Q0)]
    w = np.array([1.0, 0.0, -3.0, 0.0, 0.1, 0.0])
    tau = robot.gravity(CUT_Q0)
    for _ in range(3):
        states.append(plant.step(tau, w))
    states.append(plant.step(tau.tolist(), None))
    arrays = [
        a for s in states for a in (s.q, s.qdot, s.tool.p, s.tool.Q, s.tool_velocity, s.wrench_env, s.wrench_ext, s.tau)
    ]
    for i, a in enumerate(arrays):
        assert a is not tau and a is not w
        assert not np.shares_memory(a, tau) and not np.shares_memory(a, w)
        for b in arrays[i + 1 :]:
            assert not np.shares_memory(a, b)
    d = plant.data
    for buf in (d.qpos, d.qvel, d.ctrl, d.site_xpos, d.site_xmat, d.xfrc_applied, d.xipos):
        assert not any(np.shares_memory(a, buf) for a in arrays)


def test_non_finite_torque_raises(robot):
    plant = Plant(robot, delay_cycles=0)
    plant.reset(CUT_Q0)
    for bad in (np.inf, -np.inf, np.nan):
        tau = robot.gravity(CUT_Q0)
        tau[2] = bad
        with pytest.raises(NumericalError):
            plant.step(tau)
        with pytest.raises(NumericalError):
            plant.step(tau.tolist(), np.zeros(6))
    assert plant.steps == 0 and plant.saturated_steps == 0


def test_custom_environment_objects_use_their_wrench(robot):
    """Objects that only define ``wrench()`` (also a subclass of Sphere overriding it) act through it."""

    class Spring(EnvironmentObject):  # pulls the tool toward a point; returns a list
        def __init__(self, anchor):
            self.anchor = np.asarray(anchor, float)

        def wrench(self, pose, velocity):
            return (20.0 * (self.anchor - pose.p)).tolist() + [0.0, 0.0, 0.01]

    class DoubleSphere(Sphere):
        def wrench(self, pose, velocity):
            return 2.0 * super().wrench(pose, velocity)

    x0 = robot.fk(CUT_Q0).p
    objs = [Spring(x0 + [0.05, 0.0, 0.0]), DoubleSphere(x0 - [0, 0, 0.199], 0.2, 1000.0)]
    plant = Plant(robot, objs, delay_cycles=0)
    s = plant.reset(CUT_Q0)
    assert s.wrench_env[2] == pytest.approx(2 * 1000.0 * 0.001, rel=1e-6)
    for _ in range(50):
        s = plant.step(robot.gravity(s.q), np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0]))
        want = np.zeros(6)
        for o in objs:
            want += o.wrench(s.tool, s.tool_velocity)
        assert np.array_equal(s.wrench_env, want)
        assert np.array_equal(s.wrench_ext, want + [0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    # replacing the list is seen too
    plant.environment = []
    s = plant.step(robot.gravity(s.q))
    assert not s.wrench_env.any()


def test_limits_read_only_and_replaceable(robot):
    plant = Plant(robot, delay_cycles=0)
    plant.reset(CUT_Q0)
    assert np.array_equal(plant.tau_limit, robot.tau_limit) and np.array_equal(plant.qdot_limit, robot.qdot_limit)
    with pytest.raises(ValueError):
        plant.tau_limit[0] = 1.0  # silently ignored otherwise: assign a new array instead
    tau = robot.gravity(CUT_Q0)
    assert not plant.step(tau).saturated
    plant.tau_limit = np.full(7, 1.0)
    s = plant.step(tau)
    assert s.saturated and np.max(np.abs(s.tau)) == 1.0 and plant.saturated_steps == 1
    plant.qdot_limit = np.zeros(7)
    plant.step(tau)
    assert plant.velocity_limit_steps == 1


# ------------------------------------------------- the compiled step (plant_step.c)

needs_native = pytest.mark.skipif(bool(native_plant()), reason=f"compiled plant step unavailable: {native_plant()}")


def _drive(plant: Plant, robot: RobotModel, q0, qdot0, n: int, seed: int) -> list[tuple]:
    """Every output of ``n`` steps of scripted torques and wrenches: saturation, contact, a joint past its range."""
    rng = np.random.default_rng(seed)
    rows = [plant.reset(q0, qdot0)]
    for k in range(n):
        tau = robot.gravity(plant.data.qpos.copy()) + rng.normal(0.0, 3.0, 7)
        tau[3] += 60.0  # A4 into its upper limit
        if k % 11 == 0:
            tau[5] = -400.0  # A6 saturates
        w = None if k % 13 == 0 else np.concatenate((rng.normal(0, 8, 3), rng.normal(0, 0.3, 3)))
        rows.append(plant.step(tau, w))
    counts = (plant.saturated_steps, plant.velocity_limit_steps, plant.position_limit_steps)
    return [(s.t, s.q, s.qdot, s.tool.p, s.tool.Q, s.tool_velocity, s.wrench_env, s.wrench_ext, s.tau, s.saturated)
            for s in rows] + [counts, plant.max_position_excess_rad, plant.kinetic, plant.steps]  # fmt: skip


@needs_native
@pytest.mark.parametrize("seed", [0, 1])
def test_compiled_step_is_the_python_step_bit_for_bit(odd_robot, seed):
    """plant_step.c does the Python step's operations: every output, count and flag is identical, not close."""
    x0 = odd_robot.fk(CUT_Q0).p
    q0 = CUT_Q0.copy()
    q0[3] = odd_robot.q_upper[3] - 0.01
    qdot0 = np.array([0.0, 0.0, 0.0, 2.5, 0.0, 0.0, 0.0])  # above A4's speed limit at the start

    def plant(native: bool) -> Plant:
        objs = [
            Plane(x0 + [0, 0, -0.004], [0.1, 0.0, 1.0], 8000.0, 30.0),
            Sphere(x0 + [0.203, 0.02, -0.01], 0.2, 3000.0),
        ]
        return Plant(odd_robot, objs, delay_cycles=1, native=native)

    fast, slow = plant(True), plant(False)
    assert (fast.backend, slow.backend) == ("compiled", "python")
    a, b = _drive(fast, odd_robot, q0, qdot0, 300, seed), _drive(slow, odd_robot, q0, qdot0, 300, seed)
    counts = a[-4]
    assert counts[0] > 0 and counts[1] > 0 and counts[2] > 0 and a[-3] > 0  # saturation, speed and position counted
    assert len(a) == len(b)
    for i, (x, y) in enumerate(zip(a, b)):
        for u, v in zip(x, y) if isinstance(x, tuple) else [(x, y)]:
            assert np.array_equal(u, v), (i, u, v)


@needs_native
def test_compiled_step_errors_like_the_python_step(robot):
    """A non-finite torque raises before anything acts (MuJoCo's ctrl untouched); counts unchanged."""
    plant = Plant(robot, delay_cycles=0, native=True)
    plant.reset(CUT_Q0)
    tau = robot.gravity(CUT_Q0)
    plant.step(tau)
    ctrl = plant.data.ctrl.copy()
    tau[4] = np.nan
    with pytest.raises(NumericalError, match="non-finite commanded torque"):
        plant.step(tau)
    assert np.array_equal(plant.data.ctrl, ctrl) and plant.steps == 1 and plant.saturated_steps == 0


@needs_native
def test_compiled_step_sees_new_limits(robot):
    plant = Plant(robot, delay_cycles=0, native=True)
    plant.reset(CUT_Q0)
    tau = robot.gravity(CUT_Q0)
    plant.tau_limit = np.full(7, 1.0)
    s = plant.step(tau)
    assert s.saturated and np.max(np.abs(s.tau)) == 1.0 and np.max(np.abs(plant.data.ctrl)) == 1.0
    plant.qdot_limit = np.zeros(7)
    plant.step(tau)
    assert plant.velocity_limit_steps == 1


@pytest.fixture
def fresh_library():
    """The plant library looked up anew in the test (and again after it, without the test's environment)."""
    native._library.cache_clear()
    yield
    native._library.cache_clear()


def test_python_step_when_asked_or_unavailable(robot, monkeypatch, fresh_library):
    """native=False, substeps > 1 and GAC_PLANT_BACKEND=python run the Python step; native=True then says why."""
    assert Plant(robot, native=False).backend == "python"
    sub = Plant(robot, substeps=2)
    assert sub.backend == "python" and "substeps" in sub.native_reason
    monkeypatch.setenv("GAC_PLANT_BACKEND", "python")
    p = Plant(robot)
    assert p.backend == "python" and p.native_reason == "GAC_PLANT_BACKEND=python"
    with pytest.raises(GacError, match="GAC_PLANT_BACKEND=python"):
        Plant(robot, native=True)


def test_no_compiler_means_the_python_step(robot, monkeypatch, tmp_path, caplog, fresh_library):
    """Without a compiler the Python step runs, and a warning says so (once)."""
    monkeypatch.setenv("GAC_CACHE_DIR", str(tmp_path))  # nothing cached there
    monkeypatch.delenv("GAC_PLANT_BACKEND", raising=False)
    monkeypatch.setattr("gac_cli.codegen.compiler", lambda: None)
    with caplog.at_level("WARNING", logger="gac.plant"):
        p = Plant(robot)
        Plant(robot)
    assert p.backend == "python" and "no C compiler" in p.native_reason
    assert [r.getMessage() for r in caplog.records].count(
        "the plant's step runs in Python (slower, the same results): " + p.native_reason
    ) == 1
    s = p.reset(CUT_Q0)
    assert np.allclose(p.step(robot.gravity(s.q)).q, CUT_Q0, atol=1e-9)
