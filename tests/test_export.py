"""``gac export``: the C library of a task against the Python controllers it was exported from (docs/export.md).

The reference is the Python controller itself (gac_cli.controllers), driven
with the same recorded states: a run of ``simulate`` records what the
controller read each cycle (:class:`~gac_cli.export.record.StateRecorder`),
then a fresh Python controller and the C library are stepped in lockstep
through those states, phase switches included (the library switches by
itself; the Python controller is switched where the run switched). Torques,
flags, psi*, sigma*, the stored energy and the phase must agree to 1e-9
relative. Long cases (every library task, closed-loop metrics, the CMake
build) are marked slow; each library is compiled once (cached on disk).
"""

from __future__ import annotations

import ctypes
import math
import re
import shutil
import subprocess
from typing import Any, NamedTuple

import numpy as np
import pytest
from helpers import TASK_FILES, library_task, run_gac

from gac_cli.controllers import DCController, FRIState, GACController, make_controller
from gac_cli.controllers.dissipative import DC_VARIANTS, DCParameters
from gac_cli.export import binding
from gac_cli.export.controller import make_c_controller
from gac_cli.export.generate import default_library_name, generate, max_evaluations
from gac_cli.export.record import RecordedStates, StateRecorder
from gac_cli.robot.model import RobotModel
from gac_cli.sim.run import simulate

_LIBS: dict[tuple[str, bool], binding.ExportedLibrary] = {}
_RUNS: dict[tuple[str, str, float], RecordedStates] = {}
ALL_TASKS = [p.stem for p in TASK_FILES]
CONTROLLERS = ["gac", "gac-paper", "gc", "dc"]
#: long enough to include every phase switch of the library tasks (folding switches at ~5.9 s)
DURATION = {"folding": 6.5}


def exported(task: str, with_kinematics: bool = True) -> binding.ExportedLibrary:
    """The task's library, generated and compiled once per session (the compiled file is cached on disk)."""
    key = (task, with_kinematics)
    if key not in _LIBS:
        _LIBS[key] = binding.load(generate(library_task(task), with_kinematics=with_kinematics))
    return _LIBS[key]


def recorded(task: str, controller: str, duration: float) -> RecordedStates:
    """A Python run's controller inputs and outputs, once per session."""
    key = (task, controller, duration)
    if key not in _RUNS:
        rec = StateRecorder()
        simulate(library_task(task), controller, duration=duration, hooks=[rec])
        _RUNS[key] = rec.states()
    return _RUNS[key]


class Agreement(NamedTuple):
    """How far the C library is from the Python controller over a replay (relative to each signal's scale)."""

    tau: float  #: max |tau_C - tau_Py| / max |tau_Py|
    psi: float  #: max |psi_C - psi_Py| / (1 + |psi_Py|)
    sigma: float
    energy: float  #: stored energy, relative to max(1e-3 J, its scale)
    flags_differ: int  #: cycles whose flags differ
    phases_differ: int  #: cycles in another phase
    run_tau: float  #: the fresh Python controller against the recorded run (must be 0: the replay is faithful)
    cycles: int
    max_iterations: int
    #: cycles whose safe-GAC state differs: the delay level (GACController.level), the delay estimator's lag or
    #: plausible delays (0 for the other controllers)
    levels_differ: int = 0
    observer: float = 0.0  #: the port observer's worst account (PortObserver.energy), relative to 1 mJ
    level_changes: int = 0  #: cycles in which Python's level changed
    level_downs: int = 0  #: ... of them, the steps down
    stale: int = 0  #: cycles the library saw as stale packets (the same q and qdot again)
    damping_scale: float = 0.0  #: max |C - Python| of the share of D and Dq the loop renders (law_damping_scale)
    least_scale: float = 1.0  #: the smallest such share Python used
    error_cycles: int = 0  #: cycles the library flagged ERROR (a safe stop where the Python law raised)


def replay(
    task_name: str,
    controller: str,
    states: RecordedStates,
    *,
    kinematics_in_c: bool = True,
    switch_in_c: bool = True,
    dc_variant: str = "reconstruction",
    **options: Any,
) -> Agreement:
    """Step a fresh Python controller and the C library through ``states`` in lockstep (see the module docstring).

    ``switch_in_c``: the library switches phases by itself (from ``states.wrench_contact``); False: it is told
    where the run switched (``NAME_start_phase``), as the Python controller is. ``options``: the controller's
    (``delay_cycles``, ``delay_margin``), for both. ``dc_variant``: DC's law, for both.
    """
    task = library_task(task_name)
    robot = RobotModel.load(task.spec.robot.model, task.tool)
    if dc_variant != "reconstruction":
        py: Any = DCController(robot, None, DCParameters(variant=dc_variant), **options)
    else:
        py = make_controller(controller, robot, **options)
    lib = exported(task_name, with_kinematics=True)
    ctx = lib.context(lib.params(controller, dc_variant=dc_variant, **options))
    assert ctx.start_phase(0, states.anchors[0]) == 0
    py.start_phase(task.phases[0], states.anchors[0])
    rng = np.random.default_rng(7)
    d_tau = d_psi = d_sig = d_en = run_tau = d_obs = d_scale = 0.0
    least_scale = 1.0
    tau_scale = max(1.0, float(np.max(np.abs(states.tau))))
    flags_differ = phases_differ = levels_differ = level_changes = level_downs = stale = error_cycles = 0
    max_it = 0
    phase = 0
    level = 0
    for k in range(len(states)):
        if states.phase[k] != phase:  # the run switched at the end of the previous cycle
            phase = int(states.phase[k])
            py.start_phase(task.phases[phase], states.anchors[phase])
            if not switch_in_c:
                assert ctx.start_phase(phase, states.anchors[phase]) == 0
        st = FRIState(float(states.t[k]), states.q[k], states.qdot[k], states.wrench_ext[k])
        tau_py = py.command(st)
        ctx.input.t = st.t
        ctx.q[:], ctx.qdot[:] = st.q, st.qdot
        ctx.wrench_ext[:], ctx.wrench_contact[:] = st.wrench_ext, states.wrench_contact[k]
        if kinematics_in_c:
            ctx.step_q()
        else:  # the robot's state from the Python model (pinocchio), as an arm's interface would give it
            pose, J = robot.kinematics(st.q)
            ctx.p[:], ctx.Q[:], ctx.J[:] = pose.p, pose.Q, J
            ctx.M[:], ctx.g[:] = robot.mass_matrix(st.q), robot.gravity(st.q)
            ctx.step()
        out, info = ctx.output, py.info
        assert info is not None
        phases_differ += int(out.phase != phase)
        flags_differ += int(out.flags != info.flags)
        error_cycles += int(bool(out.flags & 512))
        if isinstance(py, GACController):
            est = py.delay_estimator
            plausible = sum(1 << j for j in est.plausible)
            levels_differ += int((out.level, out.delay_lag, out.delay_plausible) != (py.level, est.lag, plausible))
            d_obs = max(d_obs, abs(out.observer_energy - py.observer.energy) / 1e-3)
            level_changes += int(py.level != level)
            level_downs += int(py.level < level)
            level = py.level
            stale += int(out.stale)
            if py.safety:
                d_scale = max(d_scale, abs(out.law_damping_scale - py.law_damping_scale))
                least_scale = min(least_scale, py.law_damping_scale)
        max_it = max(max_it, int(out.iterations))
        d_tau = max(d_tau, float(np.max(np.abs(ctx.tau_total - tau_py))) / tau_scale)
        run_tau = max(run_tau, float(np.max(np.abs(tau_py - states.tau[k]))))
        assert bool(out.have_nearest) == math.isfinite(info.psi)
        if out.have_nearest:
            d_psi = max(d_psi, abs(out.psi - info.psi) / (1.0 + abs(info.psi)))
            d_sig = max(d_sig, float(np.max(np.abs(ctx.sigma[: len(info.sigma)] - info.sigma))))
        e_py = py.potential_energy()
        e_c = out.stored_energy if out.have_energy else math.nan
        assert math.isfinite(e_py) == math.isfinite(e_c)
        if math.isfinite(e_py):
            d_en = max(d_en, abs(e_c - e_py) / max(1e-3, abs(e_py)))
        if k % 50 == 0:  # the potential at another psi (the passivity check's true psi*)
            psi = float(rng.uniform(0.0, 1.5))
            a, b = ctx.stored_energy(psi), py.potential_energy(psi)
            assert math.isfinite(a) == math.isfinite(b)
            if math.isfinite(b):
                d_en = max(d_en, abs(a - b) / max(1e-3, abs(b)))
    return Agreement(
        d_tau, d_psi, d_sig, d_en, flags_differ, phases_differ, run_tau, len(states), max_it, levels_differ, d_obs,
        level_changes, level_downs, stale, d_scale, least_scale, error_cycles,
    )  # fmt: skip


def assert_agrees(a: Agreement, tol: float = 1e-9) -> None:
    assert a.run_tau == 0.0  # the fresh Python controller reproduces the recorded run bit for bit
    assert a.phases_differ == 0 and a.flags_differ == 0 and a.levels_differ == 0, a
    assert a.tau <= tol and a.psi <= tol and a.sigma <= tol and a.energy <= tol and a.observer <= tol, a
    assert a.damping_scale <= tol, a
    assert a.max_iterations <= 30


# --------------------------------------------------------------------------- agreement


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_cutting_replay_agrees_with_python(controller):
    a = replay("cutting", controller, recorded("cutting", controller, 1.5))
    assert_agrees(a)
    assert a.cycles == 1500


@pytest.mark.parametrize("variant", ["free-along-path", "dissipative"])
def test_dc_variants_replay_agrees_with_python(variant):
    """Each DC variant (docs/dc_baseline.md) is exported: the library with ``params.dc.variant`` agrees cycle by cycle
    with the Python law of that variant, on a run of that variant (which the reconstruction does not reproduce)."""
    task = library_task("cutting")
    robot = RobotModel.load(task.spec.robot.model, task.tool)
    rec = StateRecorder()
    simulate(task, DCController(robot, None, DCParameters(variant=variant)), duration=1.5, hooks=[rec])
    states = rec.states()
    assert_agrees(replay("cutting", "dc", states, dc_variant=variant))
    assert replay("cutting", "dc", states).run_tau > 1e-6  # the variant changed the run: the agreement says something


def test_dc_variant_codes_of_the_header_and_the_binding():
    lib = exported("cutting")
    header = lib.sources.files[f"{lib.name}.h"]
    codes = {m[1]: int(m[2]) for m in re.finditer(rf"#define {lib.name.upper()}_DC_(\w+) (\d+)", header)}
    assert codes == {"RECONSTRUCTION": 0, "FREE_ALONG_PATH": 1, "DISSIPATIVE": 2}
    assert binding.DC_VARIANT_CODES == {v: codes[v.upper().replace("-", "_")] for v in DC_VARIANTS}
    assert lib.default_params().dc.variant == 0
    assert lib.params("dc", dc_variant="dissipative").dc.variant == 2
    with pytest.raises(ValueError, match="free-along-path"):
        lib.params("dc", dc_variant="free")
    p = lib.params("dc")
    p.dc.variant = 3
    with pytest.raises(Exception, match="refused"):
        lib.context(p)


@pytest.mark.parametrize("controller", ["gc", "gac"])
def test_folding_replay_agrees_through_the_contact_switch(controller):
    """Folding: the closed-form phase, the contact switch (inside the library) and the anchored fold phase."""
    states = recorded("folding", controller, DURATION["folding"])
    assert set(states.phase.tolist()) == {0, 1}  # the run switched
    assert_agrees(replay("folding", controller, states))


def test_replay_with_the_arms_kinematics_as_input():
    """``NAME_step`` from pose, J, M, g given by the arm's interface (here pinocchio) instead of its own chain."""
    assert_agrees(replay("cutting", "gac", recorded("cutting", "gac", 1.5), kinematics_in_c=False))


class _Reader(GACController):
    """A safe GAC that records what it read and did (a run's :class:`RecordedStates`, stale packets included).

    With ``stale`` it sees, that often, the previous packet again instead of the new one (a lost update, as
    the FRI delivers it: the same q, qdot and wrench with a new time).
    """

    def __init__(self, robot: RobotModel, phases: list[Any], stale: float = 0.0, **options: Any):
        super().__init__(robot, **options)
        self.phases, self.stale, self.rng = phases, stale, np.random.default_rng(3)
        self.rows: list[tuple[FRIState, int, np.ndarray]] = []
        self.anchors: list[np.ndarray] = []

    def start_phase(self, phase: Any, anchor: Any, sigma0: Any = None) -> None:
        self.anchors.append(np.array(anchor, float))
        super().start_phase(phase, anchor, sigma0)

    def command(self, state: FRIState) -> np.ndarray:
        if self.rows and self.rng.uniform() < self.stale:
            last = self.rows[-1][0]
            state = FRIState(state.t, last.q.copy(), last.qdot.copy(), last.wrench_ext.copy())
        else:
            state = FRIState(state.t, np.array(state.q, float), np.array(state.qdot, float), np.array(state.wrench_ext))
        tau = super().command(state)
        self.rows.append((state, next(i for i, p in enumerate(self.phases) if p is self.phase), tau.copy()))
        return tau

    def states(self) -> RecordedStates:
        n, nan = len(self.rows), np.full(len(self.rows), np.nan)
        st = [r[0] for r in self.rows]
        return RecordedStates(
            np.array([s.t for s in st]), np.array([r[1] for r in self.rows]), np.array([s.q for s in st]),
            np.array([s.qdot for s in st]), np.array([s.wrench_ext for s in st]), np.zeros((n, 6)),
            np.array([r[2] for r in self.rows]), nan, np.full((n, 1), np.nan), np.zeros(n, int), nan, self.anchors,
        )  # fmt: skip


def read_run(task_name: str, duration: float, plant_delay: int, stale: float = 0.0, **options: Any) -> RecordedStates:
    """What a safe GAC told ``options`` (``delay_cycles``, ``delay_margin``) read in a run whose plant delays by
    ``plant_delay`` cycles, with a share ``stale`` of stale packets."""
    task = library_task(task_name)
    robot = RobotModel.load(task.spec.robot.model, task.tool)
    reader = _Reader(robot, list(task.phases), stale, **options)
    simulate(task, reader, duration=duration, delay_cycles=plant_delay)
    return reader.states()


def test_safe_gac_delay_levels_agree_with_python():
    """A plant five cycles slower than the library was told, 2 % stale packets, folding through its switch: the
    port observer raises the delay level (to 1 at 3.6 s, 2 at 5.9 s) and, once the arm's response rules the
    longest delay out and the quiet time has passed, steps it down (9.9 s); the library does the same in the same
    cycles (levels, the delay estimator's lag and plausible delays, the observer's account, flags, torques)."""
    states = read_run("folding", 10.5, plant_delay=6, stale=0.02)
    assert set(states.phase.tolist()) == {0, 1}
    a = replay("folding", "gac", states, switch_in_c=False)
    assert_agrees(a)
    # what the run must exercise (if the Python law changes so that it no longer does, pick a harsher run)
    assert a.level_changes - a.level_downs >= 1 and a.level_downs >= 1 and a.stale > 0, a


@pytest.mark.parametrize(
    ("task", "duration", "told", "margin", "plant"),
    [("folding", 3.5, 0, 2, 3), ("folding", 3.0, 1, 3, 6), ("folding", 3.0, 2, 1, 4), ("cutting", 2.0, 3, 3, 7),
     ("cutting", 1.0, 4, 0, 4)],
)  # fmt: skip
def test_safe_gac_other_delays_and_margins_agree_with_python(task, duration, told, margin, plant):
    """Other told delays and margins: their own render tables, observer accounts and delay estimator."""
    options = {"delay_cycles": told, "delay_margin": margin}
    states = read_run(task, duration, plant_delay=plant, **options)
    assert_agrees(replay(task, "gac", states, switch_in_c=False, **options))


def _damped_cutting(tmp_path: Any) -> str:
    """cutting with a joint damping Dq of 8 Nms/rad: at the wrist its rate per period is beyond the render
    tables' last (safety.EXTRA_GRID)."""
    from helpers import ROOT

    text = (ROOT / "task_library" / "cutting.yaml").read_text()
    assert "Dq: 0.0," in text
    path = tmp_path / "cutting_damped.yaml"
    path.write_text(text.replace("name: cutting", "name: cutting_damped", 1).replace("Dq: 0.0,", "Dq: 8.0,"))
    return str(path)


def test_safe_gac_scales_a_damping_the_loop_cannot_render(tmp_path):
    """A joint damping beyond what the loop renders: the safe GAC scales D and Dq down (law_damping_scale), the
    library by the same share."""
    path = _damped_cutting(tmp_path)
    a = replay(path, "gac", recorded(path, "gac", 1.0))
    assert_agrees(a)
    assert a.least_scale < 0.5, a


def test_safe_gac_render_bound_of_zero_agrees_without_errors(tmp_path):
    """Told 3 cycles of delay, the damped cutting: the law's own damping (scaled to the tables' last rate) is beyond
    what a 3-cycle loop renders and the robust bound is 0: the barrier holds nothing there (no stiffness is stable),
    neither side raises or stops (no ERROR cycle), and the library agrees with Python cycle by cycle."""
    path = _damped_cutting(tmp_path)
    options = {"delay_cycles": 3, "delay_margin": 2}
    a = replay(path, "gac", read_run(path, 1.0, plant_delay=3, **options), switch_in_c=False, **options)
    assert_agrees(a)
    assert a.error_cycles == 0, a


def test_delay_margin_is_checked():
    lib = exported("cutting")
    for margin in (-1, lib.max_margin + 1):
        p = lib.params("gac", delay_margin=margin)
        with pytest.raises(Exception, match="refused"):
            lib.context(p)
    assert lib.default_params().delay_margin == 2  # gac.py DELAY_MARGIN


@pytest.mark.slow
@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("task", ALL_TASKS)
def test_every_library_task_replay_agrees(task, controller):
    states = recorded(task, controller, DURATION.get(task, 3.0))
    assert_agrees(replay(task, controller, states))  # DC too: round-off sensitive in a run, the same law per cycle


def test_closed_loop_run_with_the_c_backend_equals_python():
    """A whole cutting run (to completion) with the library in the loop: every metric to 1e-9 relative."""
    from gac_cli.analysis.metrics import compute_metrics

    task = library_task("cutting")
    c = make_c_controller(task, "gac")
    rc, rp = simulate(task, c), simulate(task, "gac")
    assert rc.status == rp.status == "completed" and c.switch_mismatches == 0 and rc.controller_errors == 0
    assert len(rc.log) == len(rp.log)
    _metrics_equal(compute_metrics(rc).as_dict(), compute_metrics(rp).as_dict(), 1e-9)


def _metrics_equal(a: dict[str, Any], b: dict[str, Any], tol: float, floor: float = 1e-12) -> None:
    """Every metric to ``tol`` relative; ``floor`` absolute for metrics that are zero up to round-off.

    (On tasks whose tube leaves the position free the position error is ~1e-17 m:
    round-off, whose relative difference means nothing.)
    """
    for k, v in b.items():
        if isinstance(v, (int, float)) and math.isfinite(v):
            assert abs(a[k] - v) <= tol * abs(v) + floor, (k, a[k], v)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["gac", "gac-paper", "gc"])
@pytest.mark.parametrize("task", ALL_TASKS)
def test_every_library_task_closed_loop_metrics_equal(task, controller):
    from gac_cli.analysis.metrics import compute_metrics

    model = library_task(task)
    c = make_c_controller(model, controller)
    rc, rp = simulate(model, c), simulate(model, controller)
    assert rc.status == rp.status and rc.switch_times == rp.switch_times
    assert c.switch_mismatches == 0 and rc.controller_errors == rp.controller_errors
    _metrics_equal(compute_metrics(rc).as_dict(), compute_metrics(rp).as_dict(), 1e-9)


# --------------------------------------------------------------------------- the C API on bad input


def _finite_output(lib: binding.ExportedLibrary, out: Any) -> bool:
    for name, ctype in lib.Output._fields_:
        v = getattr(out, name)
        vals = list(v) if hasattr(ctype, "_length_") else [v]
        if not all(math.isfinite(float(x)) for x in vals):
            return False
    return True


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_fuzz_never_nan_always_a_status(controller):
    """NaN, inf, huge and non-unit inputs in every field, mixed with plausible samples: finite output, a status, limits kept."""
    task = library_task("folding")
    lib = exported("folding")
    robot = RobotModel.load(task.spec.robot.model, task.tool)
    rng = np.random.default_rng({"gac": 1, "gac-paper": 2, "gc": 3, "dc": 4}[controller])
    q0 = np.radians(task.spec.robot.q0_deg)
    x0 = robot.fk(q0)
    bad = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e30, 0.0]
    statuses = set()
    for trial in range(6):
        ctx = lib.context(lib.params(controller, safety=[None, True, False][trial % 3]))
        assert ctx.start_phase(0, np.concatenate((x0.p, x0.Q))) == 0
        q, qdot = q0.copy(), np.zeros(7)
        for k in range(600):
            q = q + 1e-3 * qdot
            qdot = np.clip(qdot + rng.normal(0, 0.5, 7), -1, 1)
            ctx.input.t = k * 1e-3
            ctx.q[:], ctx.qdot[:] = q, qdot
            ctx.wrench_ext[:] = rng.normal(0, 20, 6)
            ctx.wrench_contact[:] = rng.normal(0, 2, 6)
            pose, J = robot.kinematics(q)
            ctx.p[:], ctx.Q[:], ctx.J[:], ctx.M[:], ctx.g[:] = pose.p, pose.Q, J, robot.mass_matrix(q), robot.gravity(q)
            if rng.random() < 0.3:  # corrupt one field
                field = rng.choice(["q", "qdot", "wrench_ext", "wrench_contact", "p", "Q", "J", "M", "g", "t"])
                if field == "t":
                    ctx.input.t = float(rng.choice(bad))
                else:
                    arr = getattr(ctx, field).reshape(-1)
                    arr[rng.integers(arr.size)] = rng.choice(bad)
                    if rng.random() < 0.2:
                        arr[:] = rng.choice(bad)
            if rng.random() < 0.05 and np.all(np.abs(ctx.Q) < 2.0):  # a non-unit quaternion, or a pose far off
                ctx.Q[:] = ctx.Q * rng.choice([0.5, 2.0])
            if rng.random() < 0.05 and np.all(np.abs(ctx.p) < 10.0):
                ctx.p[:] = ctx.p + rng.normal(0, 0.2, 3)
            status = ctx.step_q() if rng.random() < 0.5 else ctx.step()
            out = ctx.output
            statuses.add(status)
            assert status == out.status and 0 <= status <= 2
            assert _finite_output(lib, out), (k, status)
            assert np.all(np.abs(ctx.tau_total) <= robot.tau_limit * (1 + 1e-12))
            assert np.all(np.isfinite(ctx.tau))
    assert {0, 2} <= statuses  # the clean samples ran the law, the corrupted ones were reported


def test_bad_calls_return_a_status():
    lib = exported("cutting")
    task = library_task("cutting")
    # NULL pointers
    out = lib.Output()
    assert lib.step(None, None, ctypes.addressof(out)) == 4 and out.status == 4
    assert lib.step(None, None, None) == 4
    # bad parameters
    p = lib.params("gac")
    p.delay_cycles = 99
    with pytest.raises(Exception, match="refused"):
        lib.context(p)
    p = lib.params("dc")
    p.dc.sigma0_t = -1.0
    with pytest.raises(Exception, match="refused"):
        lib.context(p)
    # not started: zero torque
    ctx = lib.context(lib.params("gac"))
    q0 = np.radians(task.spec.robot.q0_deg)
    ctx.q[:] = q0
    assert ctx.step_q() == 3 and np.all(ctx.tau == 0.0) and np.all(ctx.tau_total == 0.0)
    # bad phase index, non-finite anchor
    x = RobotModel.load("lwr4", task.tool).fk(q0)
    anchor = np.concatenate((x.p, x.Q))
    assert ctx.start_phase(1, anchor) == 4 and ctx.start_phase(-1, anchor) == 4
    assert ctx.start_phase(0, np.full(7, np.nan)) == 4
    assert ctx.start_phase(0, anchor) == 0
    assert lib.start_phase(None, 0, None) == 4


def test_outside_the_tube_paper_law_stops_safe_gac_recovers():
    """psi* >= 1: the paper's law (17) is undefined (a safe stop, flag UNDEFINED); the safe GAC's recovery law acts."""
    task = library_task("cutting")
    robot = RobotModel.load("lwr4", task.tool)
    q0 = np.radians(task.spec.robot.q0_deg)
    x0 = robot.fk(q0)
    q = q0 + np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0])  # 5 cm and more off the cut: far outside the 5 mm tube
    lib = exported("cutting")
    for name, flag, status in (("gac-paper", 256, 1), ("gac", 1, 0)):
        ctx = lib.context(lib.params(name))
        ctx.start_phase(0, np.concatenate((x0.p, x0.Q)))
        ctx.q[:], ctx.qdot[:] = q, np.zeros(7)
        assert ctx.step_q() == status
        out = ctx.output
        assert out.have_nearest and out.psi > 1.0 and out.flags & flag
        assert np.all(np.isfinite(ctx.tau_total)) and np.all(np.abs(ctx.tau_total) <= robot.tau_limit)
        if name == "gac":  # the recovery force pulls back toward the task (against e* = p - pd)
            e = np.array(out.e)
            assert float(np.array(out.u[:3]) @ e[:3]) < 0.0


def test_non_unit_quaternion_is_bad_input_and_the_last_good_sample_is_used():
    task = library_task("cutting")
    robot = RobotModel.load("lwr4", task.tool)
    q0 = np.radians(task.spec.robot.q0_deg)
    x0 = robot.fk(q0)
    lib = exported("cutting", with_kinematics=True)
    ctx = lib.context(lib.params("gac"))
    ctx.start_phase(0, np.concatenate((x0.p, x0.Q)))
    pose, J = robot.kinematics(q0)
    ctx.q[:], ctx.qdot[:] = q0, np.zeros(7)
    ctx.p[:], ctx.Q[:], ctx.J[:], ctx.M[:], ctx.g[:] = pose.p, pose.Q, J, robot.mass_matrix(q0), robot.gravity(q0)
    assert ctx.step() == 0
    good = ctx.tau_total.copy()
    ctx.Q[:] = pose.Q * 1.01
    assert ctx.step() == 2 and ctx.output.flags & 16  # REJECTED: the last good sample
    np.testing.assert_allclose(ctx.tau_total, good, rtol=0, atol=1e-9)


def test_measured_view_is_the_four_input_fields():
    """``ctx.measured`` (one write per cycle) is the same memory as q, qdot, wrench_ext, wrench_contact."""
    task = library_task("cutting")
    robot = RobotModel.load("lwr4", task.tool)
    q0 = np.radians(task.spec.robot.q0_deg)
    x0 = robot.fk(q0)
    lib = exported("cutting", with_kinematics=True)
    a, b = lib.context(lib.params("gac")), lib.context(lib.params("gac"))
    row = np.concatenate((q0, np.full(7, 0.01), np.arange(6.0), np.zeros(6)))
    a.measured[:] = row
    b.q[:], b.qdot[:], b.wrench_ext[:], b.wrench_contact[:] = row[:7], row[7:14], row[14:20], row[20:]
    for view, part in ((a.q, row[:7]), (a.qdot, row[7:14]), (a.wrench_ext, row[14:20]), (a.wrench_contact, row[20:])):
        np.testing.assert_array_equal(view, part)
    for ctx in (a, b):
        ctx.start_phase(0, np.concatenate((x0.p, x0.Q)))
        assert ctx.step_q() == 0
    np.testing.assert_array_equal(a.tau_total, b.tau_total)


# --------------------------------------------------------------------------- the files


def test_generated_code_promises(tmp_path):
    """The strict flags, no writable globals of the library's own, nothing beyond libm and libc's mem*, the bound."""
    src = generate(library_task("folding"), with_kinematics=True)
    lib = exported("folding")
    assert f"#define FOLDING_MAX_EVALUATIONS {max_evaluations(30)} " in src.files["folding.h"]
    assert src.max_evaluations == 2 + 30 * (4 * 40 + 1)
    assert binding.CFLAGS == ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2")
    if shutil.which("objdump") is None or shutil.which("nm") is None:
        pytest.skip("objdump/nm not installed")
    table = subprocess.run(["objdump", "-t", str(lib.path)], capture_output=True, text=True, check=True).stdout
    writable = [ln for ln in table.splitlines() if re.search(r"\s\.(data|bss)\s", ln) and "folding" in ln]
    assert writable == []  # only .rodata / .data.rel.ro (read-only after relocation)
    undefined = subprocess.run(["nm", "-D", "--undefined-only", str(lib.path)], capture_output=True, text=True).stdout
    names = {ln.split()[-1].split("@")[0] for ln in undefined.splitlines() if ln.strip()}
    allowed = {"sqrt", "sin", "cos", "sincos", "tan", "asin", "atan2", "log1p", "pow", "fmod", "fmax", "fmin", "ceil",
               "exp", "log", "fabs", "floor", "acos", "atan", "hypot", "copysign"}  # fmt: skip
    libc = {"memcpy", "memmove", "memset", "__stack_chk_fail", "__cxa_finalize", "_ITM_deregisterTMCloneTable",
            "_ITM_registerTMCloneTable", "__gmon_start__"}  # fmt: skip
    assert names - allowed - libc == set()
    assert not names & {"malloc", "calloc", "realloc", "free"}


def test_export_command_writes_the_folder(tmp_path):
    r = run_gac("export", "cutting", "--out", str(tmp_path / "lib"), "--json")
    assert r.code == 0, r.stderr
    import json

    data = json.loads(r.stdout)
    assert data["name"] == "cutting" and not data["with_kinematics"]
    for f in ("cutting.h", "cutting.c", "example.c", "CMakeLists.txt", "Makefile", "README.md"):
        assert (tmp_path / "lib" / f).is_file()
    assert "#define CUTTING_WITH_KINEMATICS 0" in (tmp_path / "lib" / "cutting.h").read_text()
    bad = run_gac("export", "cutting", "--out", str(tmp_path / "x"), "--name", "9lives")
    assert bad.code == 2 and "cannot prefix C identifiers" in bad.stderr
    assert default_library_name(library_task("peg_in_hole")) == "peg_in_hole"


def test_simulate_backend_c(tmp_path):
    r = run_gac("simulate", "cutting", "--backend", "c", "--duration", "0.5", "--out", str(tmp_path), "--json")
    assert r.code == 0, r.stderr
    import json

    data = json.loads(r.stdout)
    assert data["backend"] == "c" and data["status"] == "time limit"
    assert run_gac("simulate", "cutting", "--backend", "fortran").code == 2


@pytest.mark.slow
def test_cmake_build_and_example_on_a_states_csv(tmp_path):
    """The folder builds with CMake; ``example`` replays a ``gac simulate --states-csv`` run to round-off.

    Both flavours: folding with kinematics, built with CMake (example steps NAME_step_q from q
    alone, through the phase switch), and cutting without, built with make (NAME_step from the
    CSV's pose, J, M and g).
    """
    if shutil.which("cmake") is None or shutil.which("make") is None:
        pytest.skip("cmake/make not installed")
    for task, kin, dur, builder in (("folding", True, "6.5", "cmake"), ("cutting", False, "2", "make")):
        sim = tmp_path / f"sim_{task}"
        r = run_gac("simulate", task, "--duration", dur, "--out", str(sim), "--states-csv", "--json")
        assert r.code == 0, r.stderr
        folder = tmp_path / f"lib_{task}"
        args = ["export", task, "--out", str(folder)] + (["--with-kinematics"] if kin else [])
        assert run_gac(*args).code == 0
        if builder == "cmake":
            subprocess.run(["cmake", "-S", str(folder), "-B", str(folder / "build")], check=True, capture_output=True)
            subprocess.run(["cmake", "--build", str(folder / "build")], check=True, capture_output=True)
            exe = folder / "build" / "example"
        else:
            subprocess.run(["make", "-C", str(folder)], check=True, capture_output=True)
            exe = folder / "example"
        run = subprocess.run([str(exe), str(sim / "states.csv"), str(tmp_path / f"{task}.csv")],
                             capture_output=True, text=True, check=True)  # fmt: skip
        m = re.search(r"max \|tau - tau\(csv\)\| = (\S+) Nm \(largest \|tau\(csv\)\| (\S+) Nm\)", run.stderr)
        assert m, run.stderr
        assert float(m.group(1)) <= 1e-9 * max(1.0, float(m.group(2))), run.stderr
        if task == "folding":
            assert "1 phase switches" in run.stderr
        rows = (tmp_path / f"{task}.csv").read_text().splitlines()
        assert len(rows) == int(float(dur) * 1000) + 1


def test_recorder_contact_column_is_the_watched_objects():
    """The contact wrench a row carries is the switch object's, for the phase before the row (zeros after the switch)."""
    states = recorded("folding", "gc", DURATION["folding"])
    k = int(np.argmax(states.phase == 1))
    assert np.linalg.norm(states.wrench_contact[k, :3]) >= 1.0  # the row the library switches at
    assert np.all(states.wrench_contact[k + 1 :] == 0.0)  # the fold phase watches nothing
    assert np.all(np.linalg.norm(states.wrench_contact[1:k, :3], axis=1) < 1.0)


def test_compare_and_sweep_with_the_c_backend_equal_python(tmp_path):
    """``gac compare``/``gac sweep --backend c``: the same rows as the Python backend (a model error cell included)."""
    from gac_cli.app.compare import run_comparison
    from gac_cli.app.study import study_from_text
    from gac_cli.app.sweep import run_sweep
    from gac_cli.taskfile.library import resolve_task

    path = resolve_task("cutting")
    a, b = (run_comparison(path, "cutting", ["gac", "gc"], 2, 0, 1, 0.3, backend=bk) for bk in ("c", "python"))
    for ra, rb in zip(a.records, b.records, strict=True):
        assert (ra.subject, ra.controller, ra.status) == (rb.subject, rb.controller, rb.status)
        _metrics_equal(ra.metrics, rb.metrics, 1e-9)
    study = """\
name: tiny_c
task: cutting
controllers: [gac, gc]
subjects: 2
duration_s: 0.3
axes:
  - {name: shift_x_m, kind: model_translation, direction: [1, 0, 0], values: [0.004]}
"""
    st = study_from_text(study, str(tmp_path / "s.yaml"))
    rc = run_sweep(st, tmp_path / "c", jobs=1, figures=False, backend="c")
    rp = run_sweep(st, tmp_path / "py", jobs=1, figures=False, backend="python")
    assert rc.failed == rp.failed == 0 and len(rc.rows) == len(rp.rows) == 8
    for x, y in zip(rc.rows, rp.rows, strict=True):
        assert x["backend"] == "c" and y["backend"] == "python" and x["run_id"] == y["run_id"]
        _metrics_equal(
            {k: v for k, v in x.items() if k != "wall_time_s"}, {k: v for k, v in y.items() if k != "wall_time_s"}, 1e-9
        )


def test_sigma_switch_inside_the_library(tmp_path):
    """A sigma switch (no library task has one): cutting split in two phases at s = 0.03, the library switches itself."""
    from helpers import ROOT

    text = (ROOT / "task_library" / "cutting.yaml").read_text()
    head, rest = text.split("phases:\n")
    body, sim = rest.split("simulation:\n")
    sim = sim.split("viewing:")[0]  # seen directly: the switch is the point here, not the screen (docs/viewing.md)
    first = body.replace("  - name: cut", "  - name: first").replace(
        "    operator: {goal: [0.125]}", "    operator: {goal: [0.06]}\n    switch: {when: sigma, name: s, above: 0.03}"
    )
    second = body.replace("  - name: cut", "  - name: second").replace("initial: [0.0]", "initial: [0.03]")
    path = tmp_path / "two_cuts.yaml"
    path.write_text(
        head.replace("name: cutting", "name: two_cuts") + "phases:\n" + first + second + "simulation:\n" + sim
    )
    states = recorded(str(path), "gac", 2.0)
    k = int(np.argmax(states.phase == 1))
    assert k > 0 and states.sigma[k - 1, 0] >= 0.03 > states.sigma[k - 2, 0]  # the run switched on sigma*
    assert_agrees(replay(str(path), "gac", states))


def test_free_orientation_closed_form(tmp_path):
    """The closed form of a free orientation (ZYX angles; no library task has one): peg_in_hole with a free peg."""
    from helpers import ROOT

    text = (ROOT / "task_library" / "peg_in_hole.yaml").read_text().replace("name: peg_in_hole", "name: peg_free", 1)
    text = text.replace("names: [s1, s2, s3, s4]", "names: [s1, s2, s3, s4, s5, s6]")
    text = text.replace(
        "lower: [-0.10, -0.10, -0.15, 0.0]", f"lower: [-0.10, -0.10, -0.15, {-math.pi}, -1.5, {-math.pi}]"
    )
    text = re.sub(r"upper: \[0.10, 0.10, 0.03, 1.0\].*", f"upper: [0.10, 0.10, 0.03, {math.pi}, 1.5, {math.pi}]", text)
    text = text.replace(
        "initial: [-0.04, 0.03, -0.08, 0.25]", f"initial: [-0.04, 0.03, -0.08, {-math.pi / 2}, 0.0, 0.0]"
    )
    text = re.sub(r"    orientation:\n      great_circle:\n.*\n.*\n.*\n",
                  "    orientation:\n      free: {angles: [s4, s5, s6], base: [0.0, 1.0, 0.0, 0.0]}\n", text)  # fmt: skip
    text = text.replace("alpha: [0.02, 0.02, 0.02, 0.05]", "alpha: [0.02, 0.02, 0.02, 0.1, 0.1, 0.1]")
    text = re.sub(r"operator: \{goal: .*", "operator: {goal: [0.0, 0.0, 0.03, -1.885, 0.0, 0.0]}", text)
    path = tmp_path / "peg_free.yaml"
    path.write_text(text)
    src = generate(library_task(str(path)))
    assert src.phases[0].solver == "closed" and "{3, 4, 5}" in src.files["peg_free.c"]  # the free angles' indices
    a = replay(str(path), "gac", recorded(str(path), "gac", 1.5))
    assert_agrees(a)


@pytest.mark.parametrize("m", [1, 2, 3, 4, 6])
def test_newton_c_compiles_with_the_strict_flags(tmp_path, m):
    """gac_cli/nearest/newton.c for every phase dimension the library tasks have, alone, with the export's flags."""
    from gac_cli.codegen import compiler
    from gac_cli.nearest.evaluators import newton_source

    cc = compiler()
    if cc is None:
        pytest.skip("no C compiler")
    src = tmp_path / "newton.c"
    src.write_text(
        "#include <math.h>\ntypedef double casadi_real;\ntypedef long long casadi_int;\n#define CASADI_SYMBOL_EXPORT\n"
        "static int gac_eval(const casadi_real* z, casadi_real* out, casadi_int* iw, casadi_real* w) {\n"
        "  (void)iw; (void)w; out[0] = z[0] * z[0]; return 0;\n}\n" + newton_source(m)
    )
    r = subprocess.run(
        [cc, *binding.CFLAGS, "-c", str(src), "-o", str(tmp_path / "n.o")], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr


def test_start_phase_at_a_given_sigma_agrees_with_python():
    """``NAME_start_phase_at`` (gac drive's live switch onto the C library): the phase begins with the nearest-pose
    search at a given sigma, as the Python controller's ``start_phase(..., sigma0=)``; from sigma0 instead the
    search's window (11) could not reach the tool's sigma*, and the torque would differ."""
    from gac_cli.errors import GacError
    from gac_cli.export.controller import make_backend_controller
    from gac_cli.pose import Pose
    from gac_cli.robot.arm import task_robot
    from gac_cli.robot.ik import solve_ik

    task = library_task("cutting")
    robot, ph = task_robot(task), task.phases[0]
    q0 = np.radians(task.spec.robot.q0_deg)
    x0 = robot.fk(q0)
    anchor = np.concatenate((x0.p, x0.Q))
    s = ph.sigma0 + 0.6 * (ph.upper - ph.sigma0)  # well along the arc
    d = ph.desired(s, anchor)
    ik = solve_ik(robot, Pose(d.p + np.array([0.002, 0.0, 0.0]), d.Q / np.linalg.norm(d.Q)), q0)
    assert ik.success
    runs = {}
    for backend, start in (("python", s), ("c", s), ("c", None)):
        ctrl = make_backend_controller(task, "gac", backend, robot)
        ctrl.start_phase(ph, anchor, sigma0=start)
        taus, sigmas = [], []
        for k in range(5):
            taus.append(ctrl.command(FRIState(k * 1e-3, ik.q, np.zeros(robot.nq), np.zeros(6))))
            sigmas.append(np.array(ctrl.info.sigma))
        runs[(backend, start is None)] = (np.array(taus), np.array(sigmas))
    (tp, sp), (tc, sc), (t0, s0) = runs[("python", False)], runs[("c", False)], runs[("c", True)]
    assert np.allclose(tc, tp, rtol=1e-9, atol=1e-9) and np.allclose(sc, sp, atol=1e-9)
    # from sigma0 the first cycle's window [sigma0 - alpha, sigma0 + alpha] cannot reach the tool's sigma*
    assert s0[0, 0] <= ph.sigma0[0] + ph.alpha[0] + 1e-12 < sc[0, 0] - 0.02 and not np.allclose(t0[0], tp[0], atol=1e-3)
    c = make_backend_controller(task, "gac", "c", robot)
    with pytest.raises(GacError, match="start_phase"):
        c.start_phase(ph, anchor, sigma0=ph.upper + 1.0)  # outside the box: refused, with the arguments
