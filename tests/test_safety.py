"""The safety layer's pieces (controllers/safety.py), the never-raise control path, the plant's delay, the sensors.

Each piece is checked against an independent computation: scipy's exact
discretisation and optimiser for the render bound, finite differences for
the potential, brute force for the torque bounds, MuJoCo's own mass matrix
for the operational-space inertia, a delay-free plant fed the shifted
command sequence for the delay.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import scipy.linalg as sl
from scipy.optimize import brentq, minimize_scalar

from gac_cli.controllers import CONTROLLERS, make_controller
from gac_cli.controllers.base import FRIState
from gac_cli.controllers.safety import (
    BarrierShape,
    Flag,
    MeasurementGuard,
    knee_psi,
    limit_torque,
    operational_space,
    paper_potential,
    render_bound,
    slope_limit,
)
from gac_cli.robot.model import RobotModel
from gac_cli.sim.plant import Plant
from gac_cli.sim.sensors import SensorFaults, Spike

K = 0.5  # the library tasks' barrier gain


# --------------------------------------------------------------------------- render bound


def _radius_scipy(a: float, b: float, delay: int) -> float:
    """Independent: exact ZOH discretisation by the matrix exponential, the delay as a shift register."""
    Ac = np.array([[0.0, 1.0], [0.0, 0.0]])
    Bc = np.array([[0.0], [1.0]])
    E = sl.expm(np.block([[Ac, Bc], [np.zeros((1, 3))]]))
    Phi, Gam = E[:2, :2], E[:2, 2:]
    gain = np.array([[-a, -b]])
    if delay == 0:
        return float(max(abs(np.linalg.eigvals(Phi + Gam @ gain))))
    n = 2 + delay
    F = np.zeros((n, n))
    F[:2, :2], F[:2, 2:3] = Phi, Gam
    for j in range(delay - 1):
        F[2 + j, 3 + j] = 1.0
    F[n - 1, :2] = gain
    return float(max(abs(np.linalg.eigvals(F))))


@pytest.mark.parametrize("delay", [0, 1, 2, 3])
def test_render_bound_agrees_with_scipy(delay):
    kappa, beta = render_bound(delay)
    best = minimize_scalar(lambda b: _radius_scipy(kappa, b, delay), bounds=(0.0, 4.0), method="bounded")
    assert best.fun == pytest.approx(0.9, abs=2e-3)  # at kappa the best damping just reaches the asked decay
    assert best.x == pytest.approx(beta, abs=2e-2)
    above = minimize_scalar(lambda b: _radius_scipy(1.1 * kappa, b, delay), bounds=(0.0, 4.0), method="bounded")
    assert above.fun > 0.9  # above the bound no damping makes the loop decay that fast


def test_render_bound_values_and_a_sampled_mass():
    """The documented values, and a unit mass simulated with the hold and the delay decays at kappa."""
    assert [round(render_bound(d)[0], 3) for d in range(4)] == [3.61, 0.164, 0.043, 0.016]
    for d in (0, 1, 2):
        kappa, beta = render_bound(d)
        x, v, queue = 1.0, 0.0, [0.0] * d
        for _ in range(200):
            queue.append(-kappa * x - beta * v)
            u = queue.pop(0)
            x, v = x + v + 0.5 * u, v + u
        assert abs(x) + abs(v) < 1e-5
        x, v, queue = 1.0, 0.0, [0.0] * d
        for _ in range(200):  # no damping: the hold and the delay make the spring unstable (Colgate & Schenkel)
            queue.append(-0.5 * kappa * x)
            u = queue.pop(0)
            x, v = x + v + 0.5 * u, v + u
        assert abs(x) + abs(v) > 1.0


# --------------------------------------------------------------------------- the barrier


@pytest.mark.parametrize("psi", [0.01, 0.2, 0.5, 0.8, 0.95])
def test_paper_potential_derivatives(psi):
    """V_rho and V_rhorho of (14) against central differences in rho = sqrt(psi); V_rho gives (17)'s force."""
    rho, h = math.sqrt(psi), 1e-6
    V, S, Kr = paper_potential(psi, K)
    Vp, Sp, _ = paper_potential((rho + h) ** 2, K)
    Vm, Sm, _ = paper_potential((rho - h) ** 2, K)
    assert S == pytest.approx((Vp - Vm) / (2 * h), rel=1e-6)
    assert Kr == pytest.approx((Sp - Sm) / (2 * h), rel=1e-6)
    T = -math.log1p(-psi)
    assert V == pytest.approx(0.5 * K * T * T)
    assert S / (2 * rho) == pytest.approx(K * T / (1 - psi))  # -V_rho grad rho = -k T J_T M6 e*


@pytest.mark.parametrize("K_max", [0.05, 0.3, 4.75, 200.0, 1e6])
def test_knee_by_newton_matches_brent(K_max):
    psi = knee_psi(K, K_max)
    if paper_potential(0.98, K)[2] <= K_max:
        assert psi == 0.98
    else:
        want = brentq(lambda p: paper_potential(p, K)[2] - K_max, 1e-12, 0.98, xtol=1e-15)
        assert psi == pytest.approx(want, rel=1e-9, abs=1e-14)
        assert paper_potential(psi, K)[2] == pytest.approx(K_max, rel=1e-9)


@pytest.mark.parametrize(("K_max", "S_max"), [(4.75, math.inf), (0.3, math.inf), (4.75, 1.5), (0.3, 0.2), (1e9, 3.0)])
def test_barrier_shape_is_a_potential(K_max, S_max):
    """V is the integral of its slope (finite differences everywhere, knee and outside the tube included),
    the stiffness stays within K_max beyond the knee, the slope within S_max, and below both bounds it is the paper's."""
    shape = BarrierShape(K, K_max, S_max)
    rho = np.linspace(0.0, 1.6, 3201)[1:]
    V = np.array([shape.evaluate(r)[0] for r in rho])
    S = np.array([shape.evaluate(r)[1] for r in rho])
    dV = np.gradient(V, rho)
    assert np.allclose(dV[2:-2], S[2:-2], rtol=2e-3, atol=1e-6)  # dV/drho = slope (continuous at the knees)
    assert np.all(np.diff(S) >= -1e-12) and np.all(S <= S_max + 1e-12) and np.isfinite(V).all()
    assert np.all(np.diff(S) / np.diff(rho) <= K_max * (1 + 1e-6) + 1e-9)
    rho_c = shape.knee[0]
    for r in rho[(rho < rho_c) & (rho < 0.99)]:
        V0, S0, K0 = paper_potential(r * r, K)
        if S0 <= S_max:
            assert shape.evaluate(r)[:2] == (V0, S0)
    assert shape.evaluate(1.3)[1] > 0  # outside the tube the force still points back to the task


def test_slope_limit_against_brute_force():
    rng = np.random.default_rng(3)
    lim = np.array([176, 176, 100, 100, 100, 38, 38.0])
    for _ in range(50):
        g = rng.uniform(-0.5, 0.5, 7) * lim
        a = rng.normal(size=7) * 20
        s = slope_limit(g, a, lim)
        assert np.all(np.abs(g - s * a) <= 0.95 * lim + 1e-9)
        assert np.any(np.abs(np.abs(g - s * a) - 0.95 * lim) < 1e-9)  # a joint is exactly at its margin
        grid = np.linspace(0, 2 * s, 2001)
        ok = [np.all(np.abs(g - x * a) <= 0.95 * lim + 1e-9) for x in grid]
        assert grid[np.flatnonzero(ok)].max() == pytest.approx(s, abs=2 * s / 2000)


def test_limit_torque_keeps_direction_and_uses_the_limit():
    rng = np.random.default_rng(4)
    lim = np.array([176, 176, 100, 100, 100, 38, 38.0])
    for _ in range(50):
        base = rng.uniform(-0.3, 0.3, 7) * lim
        task = rng.normal(size=7) * 200
        tau, limited = limit_torque(base, task, lim)
        assert np.all(np.abs(tau) <= lim + 1e-9)
        if limited:
            s = (tau - base) @ task / (task @ task)
            assert np.allclose(tau - base, s * task, atol=1e-9)  # the task torque only shrinks
            assert np.isclose(np.max(np.abs(tau) / lim), 1.0)
        else:
            assert np.array_equal(tau, base + task)


def test_operational_space_matches_mujoco(cutting):
    """Lambda^-1 = J M^-1 J^T with pinocchio's M against MuJoCo's own mass matrix of the same file."""
    robot = RobotModel.load("lwr4", cutting.tool)
    plant = Plant(robot, delay_cycles=0)
    q = np.radians(cutting.spec.robot.q0_deg) + 0.1
    plant.reset(q)
    Mm = np.zeros((7, 7))
    mujoco.mj_fullM(plant.model, plant.data, Mm)
    J = robot.jacobian(q)
    m_hat = np.array([2e4] * 3 + [100.0] * 3)
    A, beta = operational_space(J, robot.mass_matrix(q), m_hat)
    assert np.allclose(A, J @ np.linalg.solve(Mm, J.T), rtol=1e-8, atol=1e-10)
    S = np.sqrt(m_hat)[:, None] * A * np.sqrt(m_hat)[None, :]
    assert beta == pytest.approx(max(np.linalg.eigvals(np.diag(m_hat) @ A).real), rel=1e-9)
    assert beta == pytest.approx(np.linalg.eigvalsh(S)[-1])


# --------------------------------------------------------------------------- passivity observer


# --------------------------------------------------------------------------- measurements


def _guard():
    return MeasurementGuard(np.radians([110, 110, 128, 128, 204, 184, 184]), 1e-3)


def test_guard_rejects_a_spike_and_keeps_real_fast_motion():
    g = _guard()
    q, v = np.zeros(7), np.zeros(7)
    assert g.check(q, v)[2]
    spiked = q.copy()
    spiked[1] += 0.01
    q_use, _, fresh = g.check(spiked, v)
    assert not fresh and np.array_equal(q_use, q) and g.rejected == 1
    assert g.check(q, v)[2]  # the next honest sample is accepted (two cycles later)
    # a violent but real motion: 4 rad/s gained in one cycle on every joint, integrated by MuJoCo's semi-implicit step
    g = _guard()
    v1 = np.full(7, 4.0)
    assert g.check(q, v)[2] and g.check(q + 1e-3 * v1, v1)[2]
    nan = np.full(7, np.nan)
    assert not g.check(nan, v)[2]


def test_guard_latches_a_safe_stop_and_recovers():
    g = _guard()
    q, v = np.zeros(7), np.zeros(7)
    g.check(q, v)
    for _ in range(g.bad_run):
        g.check(np.full(7, np.nan), v)
    assert g.stopped
    moved = q + 0.2  # the arm moved while the measurement was gone: accepted once two samples agree
    assert not g.check(moved, v)[2]
    assert g.check(moved, v)[2]
    for _ in range(g.good_run - 2):
        g.check(moved, v)
    assert g.stopped
    g.check(moved, v)
    assert not g.stopped


# --------------------------------------------------------------------------- never raise


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_controllers_never_raise(cutting, name):
    """Any input gives a finite torque within the joint limits, and the flags say what happened."""
    robot = RobotModel.load("lwr4", cutting.tool)
    ctrl = make_controller(name, robot)
    q0 = np.radians(cutting.spec.robot.q0_deg)
    x0 = robot.fk(q0)
    ctrl.start_phase(cutting.phases[0], np.concatenate((x0.p, x0.Q)))
    rng = np.random.default_rng(5)
    inputs = [
        (q0, np.zeros(7)),
        (np.full(7, np.nan), np.zeros(7)),
        (q0, np.full(7, np.inf)),
        (q0 + rng.normal(0, 1.0, 7), rng.normal(0, 50, 7)),
        (np.full(7, 1e300), np.full(7, -1e300)),
        (q0 + 0.3, np.zeros(7)),  # far outside the tube
    ]
    for i, (q, qd) in enumerate(inputs):
        tau = ctrl.command(FRIState(i * 1e-3, q, qd, rng.normal(0, 10, 6)))
        assert tau.shape == (7,) and np.isfinite(tau).all() and np.all(np.abs(tau) <= robot.tau_limit)
        assert ctrl.info is not None
    assert ctrl.errors == 0


def test_exceptions_in_a_law_become_a_flagged_safe_stop(cutting, monkeypatch):
    robot = RobotModel.load("lwr4", cutting.tool)
    ctrl = make_controller("gac", robot)
    q0 = np.radians(cutting.spec.robot.q0_deg)
    x0 = robot.fk(q0)
    ctrl.start_phase(cutting.phases[0], np.concatenate((x0.p, x0.Q)))

    def boom(*args, **kwargs):
        raise ZeroDivisionError("injected")

    monkeypatch.setattr(ctrl, "_safe", boom)
    tau = ctrl.command(FRIState(0.0, q0, np.zeros(7), np.zeros(6)))
    assert np.allclose(tau, robot.gravity(q0)) and ctrl.errors == 1 and "injected" in ctrl.last_error
    assert ctrl.info.flags & Flag.ERROR and ctrl.info.flags & Flag.SAFE_STOP


def test_safety_off_in_a_phase_runs_the_paper_law(cutting):
    """gains.safety: false selects (17) exactly; gac-paper forces it whatever the task says."""
    from gac_cli.task.model import build_task

    spec = cutting.spec.model_copy(deep=True)
    spec.phases[0].gains.safety = False
    off = build_task(spec, cutting.source)
    robot = RobotModel.load("lwr4", cutting.tool)
    q0 = np.radians(cutting.spec.robot.q0_deg)
    x0 = robot.fk(q0)
    anchor = np.concatenate((x0.p, x0.Q))
    a = make_controller("gac", robot)
    a.start_phase(off.phases[0], anchor)
    b = make_controller("gac-paper", robot)
    b.start_phase(cutting.phases[0], anchor)
    c = make_controller("gac", robot)
    c.start_phase(cutting.phases[0], anchor)
    assert not a.safety and not b.safety and c.safety


# --------------------------------------------------------------------------- the plant


@pytest.mark.parametrize("delay", [1, 3])
def test_plant_delay_is_a_shifted_command_sequence(cutting, delay):
    """A plant with d cycles of delay behaves exactly as a delay-free plant fed the commands d cycles late,
    gravity compensation of the start pose before the first ones."""
    robot = RobotModel.load("lwr4", cutting.tool)
    q0 = np.radians(cutting.spec.robot.q0_deg)
    rng = np.random.default_rng(6)
    taus = [robot.gravity(q0) + rng.normal(0, 5, 7) for _ in range(60)]
    late = Plant(robot, delay_cycles=delay)
    now = Plant(robot, delay_cycles=0)
    late.reset(q0)
    now.reset(q0)
    shifted = [robot.gravity(q0)] * delay + taus
    for k in range(60):
        a = late.step(taus[k])
        b = now.step(shifted[k])
        assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)


def test_position_limits_are_counted(cutting):
    robot = RobotModel.load("lwr4", cutting.tool)
    plant = Plant(robot, delay_cycles=0)
    q0 = np.radians(cutting.spec.robot.q0_deg)
    q0[3] = robot.q_upper[3] - 0.01
    plant.reset(q0)
    excess = []
    for _ in range(300):
        tau = robot.gravity(plant.data.qpos.copy())
        tau[3] += 60.0  # drive A4 into its upper limit
        s = plant.step(tau)
        excess.append(max(0.0, float(np.max(np.maximum(robot.q_lower - s.q, s.q - robot.q_upper)))))
    assert plant.position_limit_steps == sum(e > 0 for e in excess) > 0
    assert plant.max_position_excess_rad == pytest.approx(max(excess))


# --------------------------------------------------------------------------- sensors


def test_sensor_faults(cutting):
    from gac_cli.pose import Pose
    from gac_cli.sim.plant import PlantState

    def state(k):
        q = np.full(7, 0.001 * k)
        return PlantState(
            k * 1e-3,
            q,
            q * 10,
            Pose(np.zeros(3), np.array([1.0, 0, 0, 0])),
            np.zeros(6),
            np.zeros(6),
            False,
            np.full(6, k),
        )

    s = SensorFaults(delay_cycles=2)
    got = [s.measure(k * 1e-3, state(k)) for k in range(6)]
    assert [g.q[0] for g in got] == pytest.approx([0.0, 0.0, 0.0, 0.001, 0.002, 0.003])
    s = SensorFaults(spikes=(Spike(0.003, 1, 0.01), Spike(0.004, 0, math.nan)))
    got = [s.measure(k * 1e-3, state(k)) for k in range(6)]
    assert got[3].q[1] == pytest.approx(0.013) and got[3].q[0] == pytest.approx(0.003)
    assert np.isnan(got[4].q).all() and got[5].q[1] == pytest.approx(0.005)
    s = SensorFaults(noise_q_rad=1e-4, seed=1)
    d = np.array([s.measure(k * 1e-3, state(0)).q for k in range(4000)])
    assert d.std() == pytest.approx(1e-4, rel=0.05) and abs(d.mean()) < 1e-5
    s = SensorFaults(stale_probability=1.0)
    got = [s.measure(k * 1e-3, state(k)) for k in range(4)]
    assert all(g.q[0] == 0.0 for g in got) and s.faulty and not SensorFaults().faulty
