"""The operator's cycle in C (gac_cli/sim/operator_cycle.c) against the Python models it twins.

Both models, subjects at the low end, the middle and the high end of every parameter and trait
range (and mixed, and three of the default population), on scripted tool trajectories: a tool
that follows the hand with a lag (a viscous body driven by the wrench), one held still (the person
gives up), one stopped by a wall for 2 s (told by sense_contact), the cutting task's screen with and
without a hand-picture rotation, and a clock jump past the tremor's blocks. The reference and the
twin get the same inputs at every cycle (the tool driven by the reference's wrench); the wrench,
the progress and the person's decisions must be equal bit for bit: the C code does the same
floating-point operations in the same order (no numpy reduction is on the per-cycle path).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

import gac_cli.codegen as codegen
import gac_cli.sim.operator_native as native
from gac_cli.errors import GacError, UnknownNameError
from gac_cli.pose import Pose
from gac_cli.sim.human import (
    PARAM_RANGES,
    CompliantOperator,
    CorrectiveOperator,
    Operator,
    SubjectParams,
    sample_population,
)
from gac_cli.sim.human.rotations import exp_rotvec, qmul
from gac_cli.sim.human.traits import TRAIT_RANGES, CorrectiveTraits
from gac_cli.sim.human.viewing import ScreenViewing

DT = 1e-3

needs_c = pytest.mark.skipif(bool(native.native_operator_backend()), reason="no C operator cycle here")


def _at(r, level):
    if level == "low":
        return r.low
    if level == "high":
        return r.high
    return math.sqrt(r.low * r.high) if r.dist == "loguniform" else 0.5 * (r.low + r.high)


def range_subject(level, index, seed):
    """Every parameter and trait at the low end, the middle or the high end of its range."""
    values = {name: _at(r, level) for name, r in PARAM_RANGES.items()}
    traits = CorrectiveTraits(**{name: _at(r, level) for name, r in TRAIT_RANGES.items()})
    return SubjectParams(index=index, seed=seed, **values), traits


def subjects():
    """(label, subject, traits or None: the subject's own), deterministic, spanning the ranges."""
    out = [(lvl, *range_subject(lvl, 900 + k, 12345 + k)) for k, lvl in enumerate(("low", "mid", "high"))]
    lo, lo_t = range_subject("low", 910, 777)
    hi, hi_t = range_subject("high", 911, 778)
    out += [("low/high-traits", lo, hi_t), ("high/low-traits", hi, lo_t)]
    pop = sample_population(17)
    return out + [(f"pop{i}", pop[i], None) for i in (0, 5, 12)]


SUBJECTS = subjects()
SCENARIOS = ("follow", "still", "wall", "screen", "screen-mapped", "jump")


def path_a(u):
    p = np.array([0.4 + 0.15 * u, 0.1 + 0.04 * math.sin(math.pi * u), 0.3 - 0.02 * u])
    q = qmul(exp_rotvec((0.1 * u, -0.2 * u, 0.8 * u)), (0.9238795325112867, 0.0, 0.3826834323650898, 0.0))
    return Pose(p, np.array(q))


def path_b(u):
    p = np.array([0.55 - 0.1 * u, 0.1 + 0.06 * u, 0.28 + 0.03 * math.sin(2 * math.pi * u)])
    return Pose(p, np.array(qmul(exp_rotvec((0.0, 0.3 * u, -0.4 * u)), path_a(1.0).Q)))


def screen(mapping_deg=0.0):
    """The cutting task's screen (task_library/cutting.yaml ``viewing:``), optionally with a hand-picture rotation."""
    return ScreenViewing.look_at(
        (0.79, 1.25, 1.16),
        (0.04, 0.50, 0.10),
        (0.0, 0.0, 1.0),
        fov_deg=45.0,
        latency_s=0.03,
        frame_rate_hz=30.0,
        mapping_rotation_deg=mapping_deg,
    )


def build(model, subject, traits, dt=DT):
    if model == "compliant":
        return CompliantOperator(subject, dt), native.NativeCompliantOperator(CompliantOperator(subject, dt))
    ref = CorrectiveOperator(subject, dt, traits=traits)
    return ref, native.NativeCorrectiveOperator(CorrectiveOperator(subject, dt, traits=traits))


DECISIONS = ("abandoned", "declared_done", "abandon_reason", "done_at", "replans", "held", "done_threshold")


def drive(ref, twin, scenario, events, dt=DT):
    """Both operators through ``scenario`` on the same inputs; asserts every cycle equal. Returns cycles run."""
    if scenario.startswith("screen"):
        view = screen(20.0 if scenario == "screen-mapped" else 0.0)
        ref.set_viewing(view)
        twin.set_viewing(view)
    duration = {"still": 22.0, "jump": 6.0}.get(scenario, 7.0)
    p = path_a(0.0).p + np.array([0.002, -0.001, 0.0015])
    q = np.array(qmul(exp_rotvec((0.01, 0.0, -0.02)), path_a(0.0).Q))
    v = np.zeros(6)
    for op in (ref, twin):
        op.start_segment(0.0, path_a, Pose(p.copy(), q.copy()), rotation_weight=1.0)
    spy = twin.decide
    twin.decide = lambda bits: (events.append(bits), spy(bits))
    n, jump = int(round(duration / dt)), 0.0
    second, leap, wall_from, wall_to = (int(round(x / dt)) for x in (3.5, 2.0, 1.0, 3.0))
    for k in range(n):
        if k == second:
            for op in (ref, twin):
                op.start_segment(k * dt + jump, path_b, Pose(p.copy(), q.copy()), rotation_weight=2.0)
        if scenario == "jump" and k == leap:
            jump = 12.0  # past the next tremor block
        t = k * dt + jump
        wall = scenario == "wall" and wall_from <= k < wall_to
        if scenario == "wall" and isinstance(ref, CorrectiveOperator):  # (the compliant model is not told)
            for op in (ref, twin):
                op.sense_contact(wall and p[1] >= 0.104)
        tool = Pose(p, q)
        w = ref.wrench(t, tool, v)
        w2 = twin.wrench(t, tool, v)
        if not np.array_equal(w, w2):
            raise AssertionError(f"cycle {k} (t = {t}): wrench {w2.tolist()} != the reference's {w.tolist()}")
        assert twin.progress == ref.progress, k
        assert getattr(twin, "abandoned", False) == getattr(ref, "abandoned", False), k
        assert getattr(twin, "declared_done", False) == getattr(ref, "declared_done", False), k
        if scenario == "still":
            continue
        v = np.concatenate((w[:3] / 40.0, w[3:] / 0.4))
        p = p + dt * v[:3]
        if wall and p[1] > 0.104:
            p[1], v[1] = 0.104, 0.0
        q = np.array(qmul(exp_rotvec(tuple(dt * v[3:])), tuple(q)))
        q /= np.linalg.norm(q)
    for name in DECISIONS:
        if hasattr(ref, name):
            assert getattr(twin, name) == getattr(ref, name), name
    for name in ("intended", "hand"):
        a, b = getattr(ref, name), getattr(twin, name)
        assert np.array_equal(a.p, b.p) and np.array_equal(a.Q, b.Q), name
    if isinstance(ref, CorrectiveOperator):
        for a, b in zip((*ref.correction, *ref.believed_offset), (*twin.correction, *twin.believed_offset)):
            assert np.array_equal(a, b)
    return n


@needs_c
@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("model", ["corrective", "compliant"])
def test_twin_equals_reference(model, scenario):
    """Every cycle's wrench and progress, and the decisions, bit for bit, for every subject of the ranges."""
    seen = 0
    for _label, subject, traits in SUBJECTS:
        events: list[int] = []
        ref, twin = build(model, subject, traits)
        assert isinstance(twin, Operator)
        drive(ref, twin, scenario, events)
        for bits in events:
            seen |= bits
    # the decisions were run from the C cycle's events (so the comparison covers them)
    assert seen & native.TREMOR
    if model == "corrective":
        assert seen & native.REPLAN and seen & native.JUDGE
    if scenario == "jump":
        assert seen & native.TREMOR_STARVED


@needs_c
@pytest.mark.parametrize("dt", [5e-4, 2e-3])
@pytest.mark.parametrize("model", ["corrective", "compliant"])
def test_twin_equals_reference_at_other_periods(model, dt):
    """The delays, rings and records are counted in calls: other call periods, the same bits."""
    for label, subject, traits in SUBJECTS[:3]:
        for scenario in ("screen-mapped", "wall"):
            ref, twin = build(model, subject, traits, dt)
            drive(ref, twin, scenario, [], dt)


@needs_c
def test_give_up_and_done_are_reached():
    """The scripted runs reach the decisions they are meant to test (so equal means something)."""
    lo, lo_t = range_subject("low", 900, 12345)
    ref, twin = build("corrective", lo, lo_t)
    drive(ref, twin, "still", [])
    assert twin.abandoned and twin.abandon_reason and ref.abandoned
    hi, hi_t = range_subject("high", 911, 778)
    ref, twin = build("corrective", hi, lo_t)
    drive(ref, twin, "follow", [])
    assert ref.done_at[0] is not None and twin.done_at == ref.done_at


@needs_c
def test_interval_record_overflow_is_taken():
    """A record of what the hand felt that fills up is handed to Python (INTERVAL_FULL) with nothing lost."""
    subject, traits = range_subject("mid", 901, 12346)
    ref, twin = build("corrective", subject, traits)
    twin.struct.int_cap = 3
    events: list[int] = []
    drive(ref, twin, "wall", events)
    assert any(b & native.INTERVAL_FULL for b in events)


@needs_c
def test_plain_c_call_protocol():
    """gac_operator_cycle on caller-owned arrays, PRE bits answered by decide() and a second call: a C loop's use."""
    subject, traits = range_subject("mid", 901, 12346)
    ref, twin = build("corrective", subject, traits)
    lib, _ = native._library()
    p = path_a(0.0).p.copy()
    q = path_a(0.0).Q.copy()
    v, w = np.zeros(6), np.zeros(6)
    for op in (ref, twin):
        op.start_segment(0.0, path_a, Pose(p.copy(), q.copy()))
    ptr = native._DP
    s = ctypes.byref(twin.struct)
    for k in range(3000):
        t = k * DT
        w_ref = ref.wrench(t, Pose(p, q), v)
        bits = lib.gac_operator_cycle(
            s, t, p.ctypes.data_as(ptr), q.ctypes.data_as(ptr), v.ctypes.data_as(ptr), w.ctypes.data_as(ptr)
        )
        while bits & native.PRE:
            twin.decide(bits)
            bits = lib.gac_operator_cycle(
                s, t, p.ctypes.data_as(ptr), q.ctypes.data_as(ptr), v.ctypes.data_as(ptr), w.ctypes.data_as(ptr)
            )
        twin.decide(bits)
        assert np.array_equal(w, w_ref), k
        v = np.concatenate((w[:3] / 40.0, w[3:] / 0.4))
        p = p + DT * v[:3]
        q = np.array(qmul(exp_rotvec(tuple(DT * v[3:])), tuple(q)))
        q /= np.linalg.norm(q)


@needs_c
def test_errors_as_the_reference():
    """Before a segment: RuntimeError; a wrapped operator must be new; unknown names are named."""
    subject = sample_population(1)[0]
    for model in ("compliant", "corrective"):
        twin = native.native_operator(model, subject, DT)
        assert twin is not None
        with pytest.raises(RuntimeError, match="start_segment"):
            twin.wrench(0.0, path_a(0.0), np.zeros(6))
    used = CompliantOperator(subject, DT)
    used.start_segment(0.0, path_a, path_a(0.0))
    with pytest.raises(ValueError, match="new operator"):
        native.NativeCompliantOperator(used)
    with pytest.raises(UnknownNameError):
        native.native_operator("nobody", subject, DT)
    with pytest.raises(UnknownNameError):
        native.make_operator("compliant", subject, DT, backend="fortran")


@needs_c
def test_selection(monkeypatch):
    """native_operator / make_operator pick C when it can be built; GAC_OPERATOR_BACKEND=python, the reference."""
    subject = sample_population(1)[0]
    assert isinstance(native.make_operator("corrective", subject, DT), native.NativeCorrectiveOperator)
    assert isinstance(native.make_operator("compliant", subject, DT), native.NativeCompliantOperator)
    assert type(native.make_operator("corrective", subject, DT, backend="python")) is CorrectiveOperator
    monkeypatch.setenv(native.BACKEND_ENV, "python")
    assert native.native_operator_backend() == "GAC_OPERATOR_BACKEND=python"
    assert native.native_operator("corrective", subject, DT) is None
    assert type(native.make_operator("corrective", subject, DT)) is CorrectiveOperator


def test_fallback_without_compiler(monkeypatch):
    """No compiler: the library cannot be built; the binding says why and gives the Python model."""
    subject = sample_population(1)[0]
    had_c = not native.native_operator_backend()
    monkeypatch.delenv(native.BACKEND_ENV, raising=False)
    monkeypatch.setattr(codegen, "compiler", lambda: None)
    native._library.cache_clear()
    try:
        why = native.native_operator_backend()
        assert "no C compiler" in why
        assert native.native_operator("compliant", subject, DT) is None
        assert type(native.make_operator("compliant", subject, DT)) is CompliantOperator
        assert type(native.make_operator("corrective", subject, DT, backend="auto")) is CorrectiveOperator
        with pytest.raises(GacError, match="no C compiler"):
            native.make_operator("corrective", subject, DT, backend="native")
        with pytest.raises(RuntimeError, match="no C compiler"):
            native.NativeCorrectiveOperator(CorrectiveOperator(subject, DT))
    finally:
        monkeypatch.undo()
        native._library.cache_clear()
    assert (native.native_operator_backend() == "") == had_c
