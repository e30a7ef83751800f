"""The loop in C (sim/loop.c, sim/fast_loop.py) against the Python loop (GuidedRun.step): the same log, bit for bit.

Every field of the RunLog, the status, the switch times, the person's report and the plant's and the
controller's counters must be equal with NaNs in the same places, for runs that end every way a run
ends (completed, the time limit, the person giving up) and pass through every event the C loop hands
to Python (the person's decisions, the library's phase check, a phase switch on contact, progress
reports, a full log). A run the C loop cannot take runs in Python and says why.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest
from helpers import ROOT, library_task

from gac_cli.codegen import compiler
from gac_cli.controllers.safety import Flag
from gac_cli.export.controller import make_backend_controller
from gac_cli.sim import log as sim_log
from gac_cli.sim import run as sim_run
from gac_cli.sim.fast_loop import fast_loop_refusal
from gac_cli.sim.faults import parse_faults
from gac_cli.sim.hooks import RunHook
from gac_cli.sim.log import RunLog
from gac_cli.sim.run import GuidedRun, simulate

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler: neither the library nor the loop builds")


def both(monkeypatch, task_name, controller, subject=0, **options):
    """The same run through the Python loop and the C loop: (python result, c result)."""
    task = library_task(task_name)
    out = {}
    for loop in ("python", "c"):
        monkeypatch.setenv("GAC_LOOP_BACKEND", "python" if loop == "python" else "")
        ctrl = make_backend_controller(task, controller, "c", delay_cycles=options.get("delay_cycles"))
        out[loop] = simulate(task, ctrl, subject, **options)
    assert out["python"].loop == "python" and out["c"].loop == "c"
    return out["python"], out["c"]


def assert_same(a, b):
    for f in dataclasses.fields(RunLog):
        if f.name == "dt":
            continue
        x, y = getattr(a.log, f.name), getattr(b.log, f.name)
        assert x.shape == y.shape, f.name
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f"{f.name} differs"
    assert (a.status, a.completed, a.switch_times, a.person) == (b.status, b.completed, b.switch_times, b.person)
    for name in ("saturated_steps", "speed_limit_steps", "position_limit_steps", "max_position_excess_rad",
                 "controller_errors", "rejected_samples"):  # fmt: skip
        assert getattr(a, name) == getattr(b, name), name


@pytest.mark.parametrize(
    ("task", "controller", "subject", "status"),
    [
        ("cutting", "gac", 0, "completed"),  # the master-slave screen (viewing), the sphere
        ("cutting", "dc", 4, None),
        ("cutting", "gc", 2, None),
        ("folding", "gac", 0, "completed"),  # a contact switch on the case's wall (a plane), two phases
        ("folding", "gc", 1, "abandoned"),  # the person gives up
        ("cutting", "dc", 11, "declared done"),  # the person says they are done (away from the goal)
    ],
)
def test_the_c_loop_is_the_python_loop(monkeypatch, task, controller, subject, status):
    a, b = both(monkeypatch, task, controller, subject)
    assert_same(a, b)
    if status is not None:
        assert b.status == status
    if task == "folding" and status == "completed":
        assert len(b.switch_times) == 1


def test_time_limit_delays_filter_and_the_compliant_person(monkeypatch):
    for options in (
        {"duration": 1.5, "delay_cycles": 0},
        {"duration": 1.5, "delay_cycles": 3},
        {"duration": 1.5, "faults": parse_faults(["torque-filter=100"])},
        {"duration": 1.5, "operator": "compliant"},
    ):
        a, b = both(monkeypatch, "cutting", "gac", 3, **options)
        assert_same(a, b)
        assert b.status == "time limit" and len(b.log) == 1500


def test_progress_reports_and_a_full_log(monkeypatch):
    monkeypatch.setattr(sim_log, "PREALLOCATE_MAX", 64)  # the log's arrays fill up and grow while the loop runs
    task = library_task("cutting")
    times = {}
    for loop in ("python", "c"):
        monkeypatch.setenv("GAC_LOOP_BACKEND", "python" if loop == "python" else "")
        seen: list[float] = []
        res = simulate(task, make_backend_controller(task, "gac", "c"), 1, duration=1.6, progress=seen.append)
        times[loop] = (seen, res)
    assert times["python"][0] == times["c"][0] == [0.5, 1.0, 1.5]
    assert_same(times["python"][1], times["c"][1])


class _Watcher(RunHook):
    def on_cycle(self, run, cycle):
        pass


def test_what_the_c_loop_cannot_take_runs_in_python_and_says_why(monkeypatch, caplog):
    task = library_task("cutting")
    monkeypatch.setattr(sim_run, "_said", set())
    cases = [
        ({"controller": "gac"}, "the controller runs in Python"),
        ({"hooks": [_Watcher()]}, "a run hook watches every cycle"),
        ({"faults": parse_faults(["torque-noise=0.1"])}, "noise or ripple"),
        ({"faults": parse_faults(["noise=1e-5"])}, "sensor faults"),
        ({"faults": parse_faults(["jitter=1"])}, "jitters"),
    ]
    for options, why in cases:
        controller = options.pop("controller", None)
        ctrl = make_backend_controller(task, "gac", "python" if controller else "c")
        with caplog.at_level(logging.INFO, logger="gac.run"):
            res = simulate(task, ctrl, 0, duration=0.05, **options)
        assert res.loop == "python", why
        assert any(why in r.getMessage() for r in caplog.records), (why, [r.getMessage() for r in caplog.records])
    monkeypatch.setenv("GAC_OPERATOR_BACKEND", "python")
    run = GuidedRun(task, make_backend_controller(task, "gac", "c"), sim_run.make_native_or_python_operator(
        "corrective", sim_run.default_subject()))  # fmt: skip
    run.reset()
    assert fast_loop_refusal(run) == "the person is a Python object (CorrectiveOperator), not the C operator cycle"


DIVERGE = r"""
typedef int (*step_fn)(void*);
static step_fn real;
static long long calls, after;
void diverge_after(void* f, long long n) { real = (step_fn)f; calls = 0; after = n; }
int diverging_step(void* plant) { int bits = real(plant); return ++calls > after ? (bits | 16) : bits; }
"""


def test_a_plant_that_diverges_ends_both_loops_alike(monkeypatch):
    """The plant's state stops being finite at the 201st step (its STATE_NOT_FINITE bit, injected into the
    compiled step both loops call): both stop with the same status and log, the last cycle included."""
    import ctypes

    from gac_cli.codegen import load_c_library
    from gac_cli.sim import fast_loop, native

    lib, info = load_c_library("test_diverging_step", DIVERGE)
    assert lib is not None, info
    real = ctypes.cast(native._library()[0].gac_plant_step, ctypes.c_void_p).value
    lib.diverge_after.argtypes = [ctypes.c_void_p, ctypes.c_longlong]
    original_init, original_step = fast_loop.FastLoop.__init__, native.NativeStep.__init__

    def c_loop_init(self, *args, **kwargs):
        original_init(self, *args, **kwargs)
        lib.diverge_after(real, 200)
        self.L.plant_step = ctypes.cast(lib.diverging_step, ctypes.c_void_p).value

    def python_step_init(self, *args, **kwargs):
        original_step(self, *args, **kwargs)
        run, calls = self.run, [0]

        def diverging() -> int:
            calls[0] += 1
            return run() | (16 if calls[0] > 200 else 0)

        self.run = diverging

    monkeypatch.setattr(fast_loop.FastLoop, "__init__", c_loop_init)
    monkeypatch.setattr(native.NativeStep, "__init__", python_step_init)
    a, b = both(monkeypatch, "cutting", "gac", 0, duration=1.0)
    assert b.status.startswith("diverged: plant: simulation diverged at t=0.2010 s"), b.status
    assert len(b.log) == 201
    assert_same(a, b)


@pytest.mark.parametrize(
    ("cell", "controller", "subject", "duration"),
    [(3, "gac", 0, 6.0), (10, "dc", 5, 6.0), (7, "gac", 15, None)],  # the last leaves the tube
)
def test_a_wrong_model_the_world_tracked_in_c(monkeypatch, cell, controller, subject, duration):
    """Section VII's study: the controller's model of the cutting task is shifted or turned; the world's errors
    come from a second tracker (in C too), the controller's own are the log's model_* series."""
    from gac_cli.app.study import load_study, setup_cell
    from gac_cli.robot.arm import task_robot

    study = load_study(str(ROOT / "task_library" / "studies" / "perception_error.yaml"))
    setup = setup_cell(study, study.cells()[cell])
    out = {}
    for loop in ("python", "c"):
        monkeypatch.setenv("GAC_LOOP_BACKEND", "python" if loop == "python" else "")
        ctrl = make_backend_controller(setup.model, controller, "c", task_robot(setup.model))
        out[loop] = simulate(setup.world, ctrl, subject, model=setup.model, q0=setup.q0, duration=duration)
    a, b = out["python"], out["c"]
    assert (a.loop, b.loop) == ("python", "c")
    assert not np.array_equal(b.log.psi, b.log.model_psi)  # two trackers: the world's and the model's
    assert_same(a, b)
    if duration is None:  # outside the tube, the barrier capped: flags that are not a saturation (Flag.TORQUE)
        assert np.any(b.log.flags & int(Flag.OUTSIDE)) and not b.log.saturated.any()


def test_saturation_counts_alike(monkeypatch):
    """A plant whose drives give at most 8 Nm: the plant clips (its SATURATED bit) and the controller limits its
    own torque (Flag.TORQUE); both loops log the same saturated cycles and count the same clipped steps."""
    task = library_task("cutting")
    out = {}
    for loop in ("python", "c"):
        monkeypatch.setenv("GAC_LOOP_BACKEND", "python" if loop == "python" else "")
        person = sim_run.make_native_or_python_operator("corrective", sim_run.default_subject())
        run = GuidedRun(task, make_backend_controller(task, "gac", "c"), person, duration=1.0)
        run.plant.tau_limit = 8.0
        run.run()
        out[loop] = run.result()
    a, b = out["python"], out["c"]
    assert b.loop == "c" and b.saturated_steps > 0 and b.log.saturated.any()
    assert_same(a, b)
