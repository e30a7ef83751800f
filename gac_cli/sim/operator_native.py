"""The simulated person's per-cycle arm in C (``operator_cycle.c``), its decisions in the Python models.

The operator models of :mod:`gac_cli.sim.human` stay the reference. Each native operator here
wraps one of them (:class:`NativeCompliantOperator`, :class:`NativeCorrectiveOperator`) and splits
its ``wrench()`` in two (``docs/operator.md``, "The operator's cycle in C"):

* what the person's ARM does every cycle runs in C, ``gac_operator_cycle`` on a struct
  (:class:`OperatorStruct`): the delayed lag verdict, the minimum-jerk progress, the perceived
  path's interpolation, the aim's and the motor noise's sub-movements, the visual correction's
  delayed integrator and anti-windup, the tremor's look-up, the display delay of a screen, the
  saturated spring-damper, the record of what the hand felt;
* what the person DECIDES runs in the wrapped Python model, by its own methods, when the C cycle
  says it is due: a new segment (the perceived path is drawn and tabled), a re-plan (belief, cue
  weights, the fresh orientation guess and the motor noise drawn, the crossover regression), the
  progress judgement every 10 ms (done, giving up), the tremor's next block of 4096 steps.

The C code does the same operations in the same order on the same doubles, so the wrenches, the
progress and the decisions equal the Python model's bit for bit (``tests/test_operator_native.py``).

Use :func:`make_operator` (a drop-in for :func:`gac_cli.sim.human.make_operator` with a
``backend``) or :func:`native_operator`; :func:`native_operator_backend` says why the C cycle
cannot be used (no compiler, ``GAC_OPERATOR_BACKEND=python``), '' when it can. The library is
compiled on first use with :mod:`gac_cli.codegen`'s compiler, flags (``-ffp-contract=off``) and
cache.

For a loop in C: the struct is :attr:`NativeCompliantOperator.struct`; ``gac_operator_cycle(op, t,
p, Q, v, wrench)`` returns event bits; with a bit of :data:`PRE` nothing was done, with the others
the wrench is valid. Either way call :meth:`NativeCompliantOperator.decide` with the bits (it runs
the decisions from the struct's inputs of that call) and, after a :data:`PRE` bit, the cycle again
with the same inputs.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import os
from collections.abc import Callable
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gac_cli.codegen import load_c_library
from gac_cli.errors import GacError, UnknownNameError, lookup
from gac_cli.pose import Pose
from gac_cli.sim.human import OPERATORS, CompliantOperator, CorrectiveOperator, Operator, SubjectParams
from gac_cli.sim.human import make_operator as make_python_operator
from gac_cli.sim.human.base import ReferencePath
from gac_cli.sim.human.perception import GRID_N
from gac_cli.sim.human.rotations import exp_rows
from gac_cli.sim.human.traits import CorrectiveTraits
from gac_cli.sim.human.tremor import MAX_STEPS_PER_CALL, TREMOR_BLOCK
from gac_cli.sim.human.viewing import ScreenViewing

log = logging.getLogger("gac.operator")

COMPLIANT, CORRECTIVE = 0, 1  #: GAC_OP_COMPLIANT, GAC_OP_CORRECTIVE
#: PRE event bits of gac_operator_cycle (nothing was done: decide, then call again)
REPLAN, TREMOR_STARVED, NO_SEGMENT, BAD_TIME, INTERVAL_OVERFLOW = 1, 2, 4, 8, 512
#: POST event bits (the wrench is valid: decide before the next cycle); PLAN_ENDED is information only
JUDGE, TREMOR, INTERVAL_FULL, PLAN_ENDED, ABANDONED = 16, 32, 64, 128, 256
PRE = REPLAN | TREMOR_STARVED | NO_SEGMENT | BAD_TIME | INTERVAL_OVERFLOW
ROW, TREMOR_ROW, CELL = 30, 7, 20  #: doubles per interval row, tremor step, path cell

#: the environment variable that forces the Python reference ("python") or the C cycle ("native")
BACKEND_ENV = "GAC_OPERATOR_BACKEND"
BACKENDS = ("auto", "native", "python")

_D = ctypes.c_double
_DP = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)
_I = ctypes.c_int
_LL = ctypes.c_longlong


class OperatorStruct(ctypes.Structure):
    """The ctypes twin of ``gac_operator`` in operator_cycle.c (same fields, same order; offsets checked)."""

    _fields_ = [
        ("model", _I),
        ("n_cells", _I),
        ("dt", _D),
        ("kt", _D),
        ("bt", _D),
        ("kr", _D),
        ("br", _D),
        ("f_lim", _D),
        ("t_lim", _D),
        ("wait_p", _D),
        ("wait_r", _D),
        ("has_viewing", _I),
        ("has_mapping", _I),
        ("mapping", _D * 9),
        ("disp_latency", _I),
        ("disp_period", _I),
        ("disp_size", _I),
        ("disp_i", _LL),
        ("disp_buf", _DP),
        ("has_segment", _I),
        ("seg", _I),
        ("cells", _DP),
        ("duration", _D),
        ("tau", _D),
        ("u", _D),
        ("t_prev", _D),
        ("waiting", _I),
        ("v_n", _I),
        ("v_i", _I),
        ("v_filled", _I),
        ("v_verdict", _IP),
        ("v_seg", _IP),
        ("lagging", _I),
        ("ref_p", _D * 3),
        ("ref_q", _D * 4),
        ("ref_travel", _D * 6),
        ("intended_p", _D * 3),
        ("intended_q", _D * 4),
        ("hand_p", _D * 3),
        ("hand_q", _D * 4),
        ("calls", _LL),
        ("tremor_started", _I),
        ("tremor_t", _D),
        ("tremor_i", _LL),
        ("max_steps", _LL),
        ("tremor_n_cur", _I),
        ("tremor_n_next", _I),
        ("tremor_skip", _I),
        ("tremor_cur", _DP),
        ("tremor_next", _DP),
        ("c_p", _D * 3),
        ("c_r", _D * 3),
        ("gain_p", _D * 9),
        ("gain_r", _D * 9),
        ("reach_p", _D),
        ("reach_r", _D),
        ("ring_n", _I),
        ("ring_i", _I),
        ("ring", _DP),
        ("slow_left", _I),
        ("tick", _LL),
        ("aim_start", _D * 6),
        ("aim_end", _D * 6),
        ("aim_t0", _D),
        ("aim_dur", _D),
        ("noise_start", _D * 6),
        ("noise_end", _D * 6),
        ("noise_t0", _D),
        ("noise_dur", _D),
        ("aim_p", _D * 3),
        ("aim_q", _D * 4),
        ("noise_now", _D * 6),
        ("eq_dirty", _I),
        ("eq_q", _D * 4),
        ("cn", _D * 6),
        ("e", _D * 6),
        ("e_seen", _D * 6),
        ("int_n", _I),
        ("int_cap", _I),
        ("int_rows", _DP),
        ("next_replan", _D),
        ("next_judge", _D),
        ("done", _I),
        ("abandoned", _I),
        ("touching", _I),
        ("touched", _I),
        ("last_t", _D),
        ("has_done_since", _I),
        ("done_since", _D),
        ("look_s", _D),
        ("t_in", _D),
        ("p_in", _D * 3),
        ("q_in", _D * 4),
        ("v_in", _D * 6),
        ("seen_p", _D * 3),
        ("seen_q", _D * 4),
        ("w_out", _D * 6),
    ]


# ------------------------------------------------------------------ the library


def _build() -> tuple[Any, str]:
    """Compile (or find in the cache) and check the library: (library, '') or (None, why not)."""
    src = resources.files("gac_cli.sim").joinpath("operator_cycle.c").read_text(encoding="utf-8")
    lib, info = load_c_library("operator_cycle", src)
    if lib is None:
        return None, info
    if lib.gac_operator_size() != ctypes.sizeof(OperatorStruct):
        return None, f"{info}: struct size {lib.gac_operator_size()} != the binding's {ctypes.sizeof(OperatorStruct)}"
    lib.gac_operator_offset.restype = ctypes.c_longlong
    names = [f[0] for f in OperatorStruct._fields_]
    if lib.gac_operator_fields() != len(names):
        return None, f"{info}: {lib.gac_operator_fields()} struct fields != the binding's {len(names)}"
    for i, name in enumerate(names):
        if lib.gac_operator_offset(i) != getattr(OperatorStruct, name).offset:
            return None, f"{info}: the offset of {name} differs from the binding's"
    ptr = ctypes.POINTER(OperatorStruct)
    lib.gac_operator_step.argtypes = [ptr, ctypes.c_double]
    lib.gac_operator_step.restype = ctypes.c_int
    lib.gac_operator_cycle.argtypes = [ptr, ctypes.c_double, _DP, _DP, _DP, _DP]
    lib.gac_operator_cycle.restype = ctypes.c_int
    lib.gac_tremor_block.argtypes = [ctypes.c_double, ctypes.c_double, _DP, _DP, _DP, ctypes.c_int, _DP]
    lib.gac_tremor_block.restype = None
    lib.gac_operator_declared_done.argtypes = [ptr]
    lib.gac_operator_declared_done.restype = ctypes.c_int
    return lib, ""


@functools.cache
def _library() -> tuple[Any, str]:
    """(the loaded operator_cycle library, '') or (None, why not); built and checked once per process."""
    lib, why = _build()
    if lib is None:
        log.warning("the operator's cycle runs in Python (slower, the same results): %s", why)
    return lib, why


def native_operator_backend() -> str:
    """'' when the C operator cycle can be used in this process, else why not.

    ``GAC_OPERATOR_BACKEND=python`` (read at every call) asks for the Python reference.
    """
    if os.environ.get(BACKEND_ENV, "") == "python":
        return f"{BACKEND_ENV}=python"
    return _library()[1]


def native_operator(
    name: str, subject: SubjectParams, dt: float = 1e-3, *, traits: CorrectiveTraits | None = None
) -> NativeCompliantOperator | None:
    """The operator model ``name`` for ``subject`` with its cycle in C, or None when that cannot be
    (:func:`native_operator_backend` says why). ``traits``: the corrective model's (default: the subject's own).

    Raises :class:`gac_cli.errors.UnknownNameError` for a model that is not in ``OPERATORS``.
    """
    lookup(OPERATORS, "operator model", name)
    if native_operator_backend():
        return None
    if name == "corrective":
        return NativeCorrectiveOperator(CorrectiveOperator(subject, dt, traits=traits))
    if name == "compliant":
        return NativeCompliantOperator(CompliantOperator(subject, dt))
    return None  # a model without a C twin (none today)


def make_operator(name: str, subject: SubjectParams, dt: float = 1e-3, backend: str | None = None) -> Operator:
    """The operator model ``name`` for ``subject``: with its cycle in C when it can, else the Python model.

    ``backend``: "auto" (the default, or ``$GAC_OPERATOR_BACKEND``): C when available, else Python
    (logged once); "native": C or :class:`gac_cli.errors.GacError` saying why not; "python": the
    reference model of :func:`gac_cli.sim.human.make_operator`. The results are the same.
    """
    choice = backend or os.environ.get(BACKEND_ENV) or "auto"
    if choice not in BACKENDS:
        raise UnknownNameError("operator backend", choice, BACKENDS)
    if choice == "python":
        return make_python_operator(name, subject, dt)
    op = native_operator(name, subject, dt)
    if op is not None:
        return op
    if choice == "native":
        raise GacError(f"the operator's C cycle cannot be used: {native_operator_backend()}")
    return make_python_operator(name, subject, dt)


# ------------------------------------------------------------------ the operators


def _buffer(shape: tuple[int, ...], dtype: type = np.float64) -> NDArray[Any]:
    return np.zeros(shape, dtype=dtype)


def _ptr(a: NDArray[Any], kind: Any = _DP) -> Any:
    return a.ctypes.data_as(kind)


def _flat(m: tuple[tuple[float, float, float], ...]) -> list[float]:
    return [x for row in m for x in row]


class NativeCompliantOperator:
    """:class:`~gac_cli.sim.human.compliant.CompliantOperator` with its cycle in C (the same results).

    ``NativeCompliantOperator(CompliantOperator(params, dt))``: the wrapped model must be new (no
    segment, no call yet); it runs the segments' perception and the tremor's blocks, the C cycle the
    rest. Implements :class:`gac_cli.sim.human.base.Operator`.
    """

    _model = COMPLIANT

    def __init__(self, reference: CompliantOperator | CorrectiveOperator) -> None:
        lib, why = _library()
        if lib is None:
            raise RuntimeError(why)
        if reference._seg >= 0:
            raise ValueError("wrap a new operator (no segment started yet)")
        self._py = py = reference
        self._lib = lib
        self.params, self.dt = py.params, py.dt
        s = self._s = OperatorStruct()
        self.struct = s  #: the C struct (for a loop in C: pass ctypes.byref(struct) to gac_operator_cycle)
        arm = py._arm
        s.model, s.n_cells, s.dt = self._model, GRID_N - 1, py.dt
        s.kt, s.bt, s.kr, s.br = arm.stiffness_t, arm.damping_t, arm.stiffness_r, arm.damping_r
        s.f_lim, s.t_lim = arm.force_limit, arm.torque_limit
        s.wait_p, s.wait_r = py._wait_p, py._wait_r
        self._cells = _buffer((GRID_N - 1, CELL))
        s.cells = _ptr(self._cells)
        n = py._verdicts._n
        self._verdicts, self._verdict_segs = _buffer((n,), np.int32), _buffer((n,), np.int32)
        s.v_n, s.v_verdict, s.v_seg = n, _ptr(self._verdicts, _IP), _ptr(self._verdict_segs, _IP)
        self._display = _buffer((1, 7))
        s.disp_buf, s.disp_size, s.disp_period, s.disp_i = _ptr(self._display), 1, 1, -1
        # the tremor: the stationary start (a block of one step), the next block at hand
        tremor = py._tremor
        self._tremor_blocks = [_buffer((TREMOR_BLOCK, TREMOR_ROW)), _buffer((TREMOR_BLOCK, TREMOR_ROW))]
        first = self._tremor_blocks[0]
        k = len(tremor._offsets)
        first[:k, :3], first[:k, 3:] = tremor._offsets, tremor._turns
        s.tremor_cur, s.tremor_n_cur = _ptr(first), k
        s.tremor_next, s.tremor_n_next = _ptr(self._tremor_blocks[1]), 0
        s.tremor_i, s.tremor_started, s.max_steps = tremor._i, tremor._t is not None, MAX_STEPS_PER_CALL
        s.tremor_t = 0.0 if tremor._t is None else tremor._t
        self._fill_next_tremor()
        self._io = np.ctypeslib.as_array((ctypes.c_double * 13).from_buffer(s, OperatorStruct.p_in.offset))
        self._w = np.ctypeslib.as_array(s.w_out)
        self._step: Callable[[float], int] = functools.partial(lib.gac_operator_step, ctypes.byref(s))

    # -------------------------------------------------------------- the protocol

    def set_viewing(self, viewing: ScreenViewing | None) -> None:
        """See the task on a screen (``docs/viewing.md``); None: directly. Call before the first segment."""
        self._py.set_viewing(viewing)
        s, display = self._s, self._py._display
        s.has_viewing = viewing is not None
        mapping = None if viewing is None else viewing.mapping
        s.has_mapping = mapping is not None
        s.mapping[:] = _flat(mapping) if mapping is not None else [0.0] * 9
        if display is not None:
            self._display = _buffer((display._size, 7))
            s.disp_buf, s.disp_size = _ptr(self._display), display._size
            s.disp_latency, s.disp_period, s.disp_i = display.latency, display.period, display._i

    def start_segment(self, t: float, path: ReferencePath, tool: Pose, *, rotation_weight: float = 1.0) -> None:
        """Begin a phase (:meth:`CompliantOperator.start_segment <gac_cli.sim.human.compliant.CompliantOperator.start_segment>`)."""
        py = self._py
        assert isinstance(py, CompliantOperator)
        py.start_segment(t, path, tool, rotation_weight=rotation_weight)
        self._load_segment()
        s, target = self._s, py._target
        assert target is not None
        s.ref_p[:], s.ref_q[:], s.ref_travel[:] = target[0], target[1], (*target[2][0], *target[2][1])

    def wrench(self, t: float, tool: Pose, tool_velocity: ArrayLike) -> NDArray[np.float64]:
        """6-vector ``[f; m]`` [N, Nm] the hand applies at the tool point, world frame (as the Python model's)."""
        io = self._io
        io[:3], io[3:7], io[7:] = tool.p, tool.Q, tool_velocity
        t = float(t)
        events = self._step(t)
        if events:
            self._events(events, t)
        return self._w.copy()

    @property
    def progress(self) -> float:
        """u in [0, 1] of the current segment."""
        return self._s.u if self._s.has_segment else 0.0

    # -------------------------------------------------------------- the decisions

    def decide(self, events: int) -> None:
        """Run what the event bits of a ``gac_operator_cycle`` call ask for, from the struct's inputs of that call.

        After a :data:`PRE` bit the caller calls the cycle again with the same inputs.
        """
        if events & (NO_SEGMENT | BAD_TIME):
            if events & NO_SEGMENT:
                raise RuntimeError(f"{type(self._py).__name__}: call start_segment() before wrench()")
            raise ValueError(f"the operator's time must be finite, got {self._s.t_in!r}")
        if events & TREMOR_STARVED:
            self._tremor_catch_up()
        if events & TREMOR:
            self._fill_next_tremor()

    def resolve(self, events: int, t: float) -> int:
        """Answer the bits of a cycle at time ``t``: decide; after a :data:`PRE` bit, the cycle again on the
        struct's inputs of that call (its wrench then in ``w_out``), until it is done. Returns the last bits."""
        while events & PRE:
            self.decide(events)
            events = self._step(t)
        if events:
            self.decide(events)
        return events

    _events = resolve

    def _load_segment(self) -> None:
        """The new segment's perceived path table and plan, from the Python model."""
        py, s = self._py, self._s
        path, plan = py._path, py._plan
        assert path is not None and plan is not None
        self._cells[:, :14] = path._cells
        self._cells[:, 14:] = [(*a, *b) for a, b in path._travel]
        s.duration, s.tau, s.u, s.t_prev, s.waiting = plan.duration, plan.tau, plan.u, plan._t_prev, plan.waiting
        s.seg, s.has_segment = py._seg, 1

    def _sync_plan(self) -> None:
        """The Python model's plan as the C cycle left it (for a decision or a view)."""
        plan, s = self._py._plan, self._s
        if plan is not None:
            plan.tau, plan.u, plan.waiting, plan._t_prev = s.tau, s.u, bool(s.waiting), s.t_prev

    def _fill_next_tremor(self) -> None:
        """The tremor's next block where the C cycle will find it (:meth:`_next_tremor_block`)."""
        s = self._s
        self._next_tremor_block(self._tremor_block(s.tremor_next))
        s.tremor_n_next = TREMOR_BLOCK

    def _next_tremor_block(self, block: NDArray[np.float64]) -> None:
        """:meth:`ResonantTremor._next_block <gac_cli.sim.human.tremor.ResonantTremor._next_block>` into ``block``.

        The same operations on the same doubles: the noise drawn from the model's stream and scaled
        by numpy, the AR(2) recursion (a loop of Python floats there) by ``gac_tremor_block``, the
        rotation's exponential by the same :func:`~gac_cli.sim.human.rotations.exp_rows` on an array of
        the same layout; the model's recursion state is updated.
        """
        tremor = self._py._tremor
        drive = np.ascontiguousarray(tremor._rng.standard_normal((TREMOR_BLOCK, 6)) * tremor._sigma)
        cols = np.empty((6, TREMOR_BLOCK))
        x1, x2 = (ctypes.c_double * 6)(*tremor._x1), (ctypes.c_double * 6)(*tremor._x2)
        self._lib.gac_tremor_block(tremor._a1, tremor._a2, x1, x2, _ptr(drive), TREMOR_BLOCK, _ptr(cols))
        tremor._x1, tremor._x2 = list(x1), list(x2)
        block[:, :3] = cols[:3].T
        block[:, 3:] = exp_rows(cols[3:].T)

    def _tremor_block(self, pointer: Any) -> NDArray[np.float64]:
        address = ctypes.cast(pointer, ctypes.c_void_p).value
        return next(b for b in self._tremor_blocks if b.ctypes.data == address)

    def _tremor_catch_up(self) -> None:
        """A clock jump past the blocks held: :meth:`ResonantTremor.at <gac_cli.sim.human.tremor.ResonantTremor.at>`
        in Python, on the C cycle's tremor state; the cycle then does not advance it again for this call."""
        s, tremor = self._s, self._py._tremor
        steps = int(round((s.t_in - s.tremor_t) / tremor.dt))
        s.tremor_t += steps * tremor.dt
        i, n = s.tremor_i + min(steps, MAX_STEPS_PER_CALL), s.tremor_n_cur
        while i >= n:
            i -= n
            if s.tremor_n_next:  # (pointer fields read as views of the struct: swap through the arrays)
                cur, nxt = self._tremor_block(s.tremor_cur), self._tremor_block(s.tremor_next)
                s.tremor_cur, s.tremor_next = _ptr(nxt), _ptr(cur)
                n, s.tremor_n_next = s.tremor_n_next, 0
            else:
                self._next_tremor_block(self._tremor_block(s.tremor_cur))
                n = TREMOR_BLOCK
        s.tremor_i, s.tremor_n_cur, s.tremor_skip = i, n, 1
        if not s.tremor_n_next:
            self._fill_next_tremor()

    # -------------------------------------------------------------- views

    @property
    def reference(self) -> CompliantOperator | CorrectiveOperator:
        """The wrapped Python model (its decision state; its per-cycle state is the C struct's)."""
        return self._py

    @property
    def finished_plan(self) -> bool:
        """The plan has reached u = 1."""
        return bool(self._s.has_segment) and self._s.u >= 1.0

    @property
    def duration(self) -> float:
        """Planned duration T [s] of the current segment."""
        return self._s.duration if self._s.has_segment else 0.0

    @property
    def planned_time(self) -> float:
        """Planned time tau [s] elapsed in the segment."""
        return self._s.tau if self._s.has_segment else 0.0

    @property
    def waiting(self) -> bool:
        """Whether the last call paused progress."""
        return bool(self._s.has_segment and self._s.waiting)

    @property
    def segment(self) -> int:
        """Index of the current segment, -1 before any."""
        return self._py._seg

    @property
    def perceived_lengths(self) -> tuple[float, float]:
        """(length [m], total rotation [rad]) of the current perceived path."""
        return self._py.perceived_lengths

    def perceived(self, u: float) -> Pose:
        """The perceived path of the current segment at ``u``."""
        return self._py.perceived(u)

    def perception_offset(self, u: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(position offset [m], rotation-vector offset [rad]) of the current segment at ``u``."""
        return self._py.perception_offset(u)

    @property
    def intended(self) -> Pose | None:
        """Hand target without tremor at the last call."""
        s = self._s
        return Pose(np.array(s.intended_p[:]), np.array(s.intended_q[:])) if s.calls else None

    @property
    def hand(self) -> Pose | None:
        """Hand target with tremor at the last call (the spring's anchor)."""
        s = self._s
        return Pose(np.array(s.hand_p[:]), np.array(s.hand_q[:])) if s.calls else None


class NativeCorrectiveOperator(NativeCompliantOperator):
    """:class:`~gac_cli.sim.human.corrective.CorrectiveOperator` with its cycle in C (the same results).

    ``NativeCorrectiveOperator(CorrectiveOperator(params, dt, traits=...))``. The wrapped model runs
    the re-plans (:data:`REPLAN`, every ``replan_interval_s``), the progress judgement
    (:data:`JUDGE`, every 10 ms), the segments and the tremor's blocks. Not supported: ``track``.
    """

    _model = CORRECTIVE
    _py: CorrectiveOperator

    def __init__(self, reference: CorrectiveOperator) -> None:
        super().__init__(reference)
        py, s = reference, self._s
        corr = py._correction
        s.reach_p, s.reach_r = corr.reach_p, corr.reach_r
        self._ring = _buffer((corr._n, 6))
        s.ring, s.ring_n = _ptr(self._ring), corr._n
        cap = int(py.traits.replan_interval_s / (py.dt * 10)) + 8
        self._rows = _buffer((cap, ROW))
        s.int_rows, s.int_cap = _ptr(self._rows), cap
        self._taken: list[Any] = []  # rows taken from a full record since the last re-plan
        s.next_replan = s.next_judge = float("inf")
        s.look_s = py.traits.replan_interval_s

    def start_segment(
        self, t: float, path: ReferencePath, tool: Pose, *, rotation_weight: float = 1.0, width: float | None = None
    ) -> None:
        """Begin a phase (:meth:`CorrectiveOperator.start_segment <gac_cli.sim.human.corrective.CorrectiveOperator.start_segment>`)."""
        py, s = self._py, self._s
        py.start_segment(t, path, tool, rotation_weight=rotation_weight, width=width)
        self._load_segment()
        ref = py._ref
        assert ref is not None
        s.ref_p[:], s.ref_q[:], s.ref_travel[:] = ref[0], ref[1], (*ref[2][0], *ref[2][1])
        self._put_correction()
        self._ring[:] = 0.0
        s.ring_i = py._correction._i
        s.int_n, self._taken = 0, []
        self._put_sub_movements()
        s.lagging, s.slow_left, s.next_replan, s.touched = py._lagging, py._slow_left, py._next_replan, py._touched
        self._put_watch()

    def wrench(self, t: float, tool: Pose, tool_velocity: ArrayLike) -> NDArray[np.float64]:
        """6-vector ``[f; m]`` [N, Nm] the hand applies at the tool point, world frame (zero once abandoned)."""
        s = self._s
        if s.abandoned:
            return np.zeros(6)  # the person has let go
        io = self._io
        io[:3], io[3:7], io[7:] = tool.p, tool.Q, tool_velocity
        t = float(t)
        events = self._step(t)
        if events:
            self._events(events, t)
        return self._w.copy()

    def sense_contact(self, touching: bool) -> None:
        """Whether the tool touches an object of the environment now (:meth:`CorrectiveOperator.sense_contact`)."""
        s = self._s
        s.touching = bool(touching)
        s.touched = s.touched or s.touching

    # -------------------------------------------------------------- the decisions

    def decide(self, events: int) -> None:
        """Run what the event bits of a ``gac_operator_cycle`` call ask for, from the struct's inputs of that call."""
        super().decide(events)
        if events & (INTERVAL_FULL | INTERVAL_OVERFLOW):
            self._take_rows()
        if events & REPLAN:
            self._replan()
        if events & JUDGE:
            self._judge()

    def _take_rows(self) -> None:
        s = self._s
        n = s.int_n
        self._taken += self._rows[:n].reshape(n, 5, 6).tolist()
        s.int_n = 0

    def _replan(self) -> None:
        """:meth:`CorrectiveOperator._replan` on the C cycle's state, which then takes the new plan."""
        py, s = self._py, self._s
        self._sync_plan()
        corr = py._correction
        corr.c_p, corr.c_r = tuple(s.c_p), tuple(s.c_r)
        self._take_rows()
        py._interval._rows, self._taken = self._taken, []
        py._touched, py._touching = bool(s.touched), bool(s.touching)
        py._replan(s.t_in, s.p_in[:], s.q_in[:])
        py._touched = py._touching
        s.touched = s.touching
        self._put_correction()
        self._put_sub_movements()
        s.next_replan, s.slow_left, s.eq_dirty = py._next_replan, py._slow_left, 1

    def _judge(self) -> None:
        """:meth:`CorrectiveOperator._judge_progress` on what the C cycle saw and aimed at."""
        py, s = self._py, self._s
        self._sync_plan()
        py._ref = (tuple(s.ref_p), tuple(s.ref_q), (tuple(s.ref_travel[:3]), tuple(s.ref_travel[3:])))
        py._last_t = s.last_t
        py._judge_progress(s.t_in, s.seen_p[:], s.seen_q[:])
        self._put_watch()

    def _put_correction(self) -> None:
        corr, s = self._py._correction, self._s
        s.c_p[:], s.c_r[:] = corr.c_p, corr.c_r
        s.gain_p[:], s.gain_r[:] = _flat(corr.gain_p), _flat(corr.gain_r)
        s.eq_dirty = 1

    def _put_sub_movements(self) -> None:
        py, s = self._py, self._s
        aim, noise = py._aim, py._noise
        s.aim_start[:], s.aim_end[:], s.aim_t0, s.aim_dur = aim.start, aim.end, aim._t0, aim._duration
        s.noise_start[:], s.noise_end[:], s.noise_t0 = noise.start, noise.end, noise._t0
        s.noise_dur = noise._duration

    def _put_watch(self) -> None:
        watch, s = self._py._watch, self._s
        s.done, s.abandoned, s.next_judge = watch.done, watch.abandoned, watch._next
        s.has_done_since = watch.done_since is not None
        s.done_since = 0.0 if watch.done_since is None else watch.done_since

    # -------------------------------------------------------------- views

    @property
    def abandoned(self) -> bool:
        """The person has given up (and lets go of the tool)."""
        return bool(self._s.abandoned)

    @property
    def done_at(self) -> list[float | None]:
        """Per segment, when the person first believed they were done."""
        return self._py.done_at

    @property
    def abandon_reason(self) -> str | None:
        """Why the person gave up, in words (None if they have not)."""
        return self._py.abandon_reason

    @property
    def done(self) -> bool:
        """The person believes the tool is at the goal of the segment."""
        return self._py.done

    @property
    def declared_done(self) -> bool:
        """The person says they are done: they have believed so for one of their looks."""
        return bool(self._lib.gac_operator_declared_done(ctypes.byref(self._s)))

    @property
    def done_threshold(self) -> tuple[float, float]:
        """The person's perceptual threshold at the current segment's goal: (position [m], angle [rad])."""
        return self._py.done_threshold

    @property
    def last_progress_s(self) -> float:
        """When the person last saw progress along their plan [s]."""
        return self._py.last_progress_s

    @property
    def traits(self) -> CorrectiveTraits:
        """The person's corrective traits."""
        return self._py.traits

    @property
    def replans(self) -> int:
        """Re-plans so far in the run."""
        return self._py.replans

    @property
    def held(self) -> tuple[bool, bool]:
        """Whether the last re-plan found the hand held (position, orientation)."""
        return self._py.held

    @property
    def believed_offset(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The belief's correction of what the person sees: (position [m], rotation vector [rad])."""
        return self._py.believed_offset

    @property
    def correction(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The voluntary correction of the equilibrium point: (position [m], rotation vector [rad])."""
        return np.array(self._s.c_p[:]), np.array(self._s.c_r[:])

    @property
    def intended(self) -> Pose | None:
        """The reference of the last call: the believed target on the plan."""
        s = self._s
        return Pose(np.array(s.ref_p[:]), np.array(s.ref_q[:])) if s.has_segment else None


__all__ = [
    "BACKEND_ENV",
    "NativeCompliantOperator",
    "NativeCorrectiveOperator",
    "OperatorStruct",
    "make_operator",
    "native_operator",
    "native_operator_backend",
]
