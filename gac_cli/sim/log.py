"""The log of a guided run: one row per 1 kHz cycle, and the hook that records it."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from gac_cli.sim.hooks import RunHook
from gac_cli.typing import Array

if TYPE_CHECKING:
    from gac_cli.sim.run import Cycle, GuidedRun


@dataclass
class RunLog:
    """Time series of one run (arrays with one row per control cycle of ``dt`` seconds).

    The errors (``sigma``, ``psi``, ``position_error``, ``angle_error``) are
    measured against the WORLD's task: the true geometry the operator aims
    at. The ``model_*`` series are the controller's own view, against its
    task model; they are the same numbers when the controller's model is the
    world's task (``simulate(..., model=None)``).
    """

    dt: float  #: control period, s
    t: Array  #: time at the start of each cycle, s
    q: Array  #: joint positions, rad (n, nq)
    qdot: Array  #: joint velocities, rad/s (n, nq)
    tau: Array  #: commanded joint torques, Nm (n, nq)
    x: Array  #: tool pose [p; Q] (n, 7)
    v: Array  #: tool velocity [v; omega], world (n, 6)
    sigma: Array  #: nearest sigma* on the world's task, NaN-padded to the largest phase dimension
    psi: Array  #: psi* (6) against the world's task
    position_error: Array  #: |p - pd(sigma*)| against the world's task, m
    angle_error: Array  #: angle between Q and Qd(sigma*) of the world's task, rad
    model_sigma: Array  #: the controller's sigma* on its own task model
    model_psi: Array  #: the controller's psi*
    model_position_error: Array  #: the controller's |p - pd(sigma*)|, m
    model_angle_error: Array  #: the controller's angle error, rad
    wrench_operator: Array  #: (n, 6) [f; m] of the hand on the tool, world, N and Nm
    wrench_env: Array  #: (n, 6) of the environment objects
    phase: Array  #: phase index (n,)
    storage: Array  #: storage V (J): the plant's kinetic energy + the controller's stored energy (Vq, Remark 3)
    saturated: Array  #: the commanded torque was clipped in this cycle (n,)
    flags: Array  #: what the controller's cycle did, :class:`~gac_cli.controllers.safety.Flag` bits (n,)
    torque_demand: Array  #: max_i |tau_i| / tau_limit_i of the controller's torque before its limits (n,)
    #: work done on the arm by disturbances up to each cycle's start, J (n,): the drives' noise and ripple and the
    #: gravity the controller does not compensate (:mod:`gac_cli.sim.faults`); zeros in a nominal run, empty in a
    #: log written before it existed
    disturbance_work: Array = field(default_factory=lambda: np.zeros(0))

    def __len__(self) -> int:
        return len(self.t)

    def save(self, path: str, **meta: Any) -> None:
        """Write the log as a compressed ``.npz`` (metadata as 0-d string arrays ``meta_<key>``)."""
        arrays: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        arrays.update({f"meta_{k}": np.array(str(v)) for k, v in meta.items()})
        np.savez_compressed(path, **arrays)


CHUNK = 1000
"""Cycles kept as the objects the loop handed over before they are packed into the log's arrays (1 s at 1 kHz)."""

PREALLOCATE_MAX = 1 << 20
"""Most rows reserved at reset (about 17 min at 1 kHz); a longer run grows the arrays by doubling."""

_MODEL = ("model_sigma", "model_psi", "model_position_error", "model_angle_error")


class LogRecorder(RunHook):
    """A run hook that records every cycle into a :class:`RunLog` with memory proportional to the run's length.

    The cycles are kept as the (fresh) arrays the plant and controller hand
    over, which is the cheapest thing to do per cycle, and packed every
    :data:`CHUNK` cycles into arrays reserved at reset for the run's
    duration (``GuidedRun.n_max`` rows; the operating system maps the pages
    when they are first written). A run therefore holds about 0.5 kB per
    cycle (0.5 MB per simulated second) plus at most one chunk of objects,
    instead of one set of Python objects per cycle, and the packing costs
    what stacking all cycles once at the end did.
    """

    def __init__(self) -> None:
        self.rows: list[Cycle] = []
        self._arrays: dict[str, Array] = {}
        self._n = 0
        self._shape: tuple[int, int] = (0, 0)
        self._model_is_world = True

    def on_reset(self, run: GuidedRun) -> None:
        nq = run.plant.robot.nq
        m_max = max(ph.m for ph in run.world.phases)
        self._allocate(min(max(int(run.n_max), 1), PREALLOCATE_MAX), nq, m_max)
        self.rows = []

    def on_cycle(self, run: GuidedRun, cycle: Cycle) -> None:
        self.rows.append(cycle)
        if len(self.rows) >= CHUNK:
            self._pack()

    def log(self, dt: float, nq: int, m_max: int) -> RunLog:
        """The log so far (``nq`` joints; sigma padded to ``m_max`` columns); views of the recorder's arrays."""
        if self._shape != (nq, m_max):
            if self._n:
                raise ValueError(f"the log holds {self._shape} (nq, m_max) columns, not {(nq, m_max)}")
            self._allocate(max(len(self.rows), 1), nq, m_max)
        self._pack()
        n = self._n
        out = {k: a[:n] for k, a in self._arrays.items()}
        if self._model_is_world:
            out.update({m: out[m.removeprefix("model_")] for m in _MODEL})
        return RunLog(dt=dt, **out)

    # ---------------------------------------------------------------- packing

    def _allocate(self, rows: int, nq: int, m_max: int) -> None:
        e = np.empty
        self._arrays = {
            "t": e(rows), "q": e((rows, nq)), "qdot": e((rows, nq)), "tau": e((rows, nq)), "x": e((rows, 7)),
            "v": e((rows, 6)), "sigma": e((rows, m_max)), "psi": e(rows), "position_error": e(rows),
            "angle_error": e(rows), "wrench_operator": e((rows, 6)), "wrench_env": e((rows, 6)),
            "phase": e(rows, np.int8), "storage": e(rows), "saturated": e(rows, bool), "flags": e(rows, np.int32),
            "torque_demand": e(rows), "disturbance_work": e(rows),
        }  # fmt: skip
        self._n = 0
        self._shape = (nq, m_max)
        self._model_is_world = True

    def _reserve(self, rows: int) -> None:
        """Room for ``rows`` more rows (doubling the arrays when they are full)."""
        cap = len(self._arrays["t"])
        if self._n + rows <= cap:
            return
        new = max(2 * cap, self._n + rows)
        for k, a in self._arrays.items():
            b = np.empty((new, *a.shape[1:]), a.dtype)
            b[: self._n] = a[: self._n]
            self._arrays[k] = b

    def _pack(self) -> None:
        """Move the kept cycles into the arrays."""
        rows, self.rows = self.rows, []
        k = len(rows)
        if k == 0:
            return
        t, phase, states, tau, w_op, model, world, storage, saturated, flags, demand, work = zip(*rows, strict=True)
        same = all(w is m for w, m in zip(world, model, strict=True))
        if self._model_is_world and not same:  # the controller's model is not the world's task: keep both
            for m in _MODEL:
                world_array = self._arrays[m.removeprefix("model_")]
                self._arrays[m] = np.empty_like(world_array)
                self._arrays[m][: self._n] = world_array[: self._n]
            self._model_is_world = False
        self._reserve(k)
        a, i, j = self._arrays, self._n, self._n + k

        def put(name: str, values: Any) -> None:
            a[name][i:j] = np.array(values, dtype=a[name].dtype).reshape(a[name][i:j].shape)

        def tracking(prefix: str, infos: Any) -> None:
            sig = a[prefix + "sigma"][i:j]
            rows = [info.sigma for info in infos]
            if all(len(s) == sig.shape[1] for s in rows):
                sig[:] = np.array(rows, dtype=float).reshape(sig.shape)
            else:  # phases of different dimension: NaN-pad the shorter ones
                sig.fill(np.nan)
                for r, s in enumerate(rows):
                    sig[r, : len(s)] = s
            put(prefix + "psi", [f.psi for f in infos])
            put(prefix + "position_error", [f.position_error_m for f in infos])
            put(prefix + "angle_error", [f.angle_error_rad for f in infos])

        put("t", t)
        put("q", [s.q for s in states])
        put("qdot", [s.qdot for s in states])
        put("tau", tau)
        a["x"][i:j, :3] = np.array([s.tool.p for s in states], float).reshape(k, 3)
        a["x"][i:j, 3:] = np.array([s.tool.Q for s in states], float).reshape(k, 4)
        put("v", [s.tool_velocity for s in states])
        tracking("", world)
        if not self._model_is_world:
            tracking("model_", model)
        put("wrench_operator", w_op)
        put("wrench_env", [s.wrench_env for s in states])
        put("phase", phase)
        put("storage", storage)
        put("saturated", saturated)
        put("flags", flags)
        put("torque_demand", demand)
        put("disturbance_work", work)
        self._n = j
