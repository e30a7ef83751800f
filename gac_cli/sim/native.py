"""The plant's step in C (``plant_step.c``): one ctypes call per 1 kHz period instead of Python glue around MuJoCo.

:class:`NativeStep` holds the C struct of one plant (its MjModel/MjData
pointers, limits and in/out buffers) and calls ``gac_plant_step``, which does
what :meth:`gac_cli.sim.plant.Plant.step` does for ``substeps = 1`` (clip the
torque, apply the wrenches at the tool, ``mj_step2`` + ``mj_step1``, read the
tool state, the limit checks) with the same operations on the same doubles:
the two plants agree bit for bit (``tests/test_plant.py``). It saves about
4-8 us of a 1 kHz cycle (``bench/simulate.py``: the plant's line).
``gac_plant_lowpass`` is the torque low-pass of the ``torque-filter`` fault
(libfranka's), which the plant applies to each command before its delay
queue, bit for bit with the Python plant's (``tests/test_plant_filter.py``).

The library is compiled on first use against the headers and the library of
the installed MuJoCo wheel (``mujoco/include``, ``libmujoco.so.*``), with the
evaluators' compiler and flags (:mod:`gac_cli.codegen`), and cached under the
MuJoCo version and a hash of the source (:func:`~gac_cli.codegen.load_c_library`:
a changed ``plant_step.c`` is built anew). When that cannot be done (no
compiler, no headers in the wheel, another platform), :func:`native_plant`
says why and the plant runs its Python step; ``GAC_PLANT_BACKEND=python``
forces that.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import os
import sys
from importlib import resources
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from gac_cli.codegen import load_c_library

log = logging.getLogger("gac.plant")

_LINUX = sys.platform.startswith("linux")  # where the wheel ships libmujoco.so and the step is built

MAX_NQ = 32  #: GAC_PLANT_MAX_NQ of plant_step.c: joints the C buffers hold
SATURATED, OVER_SPEED, PAST_LIMIT = 1, 2, 4  #: return bits of gac_plant_step
TORQUE_NOT_FINITE, STATE_NOT_FINITE = 8, 16  #: its error bits
ERRORS = TORQUE_NOT_FINITE | STATE_NOT_FINITE

_Doubles = ctypes.c_double * MAX_NQ


class _PlantStruct(ctypes.Structure):
    """The ctypes twin of ``gac_plant`` in plant_step.c (same fields, same order; the size is checked)."""

    _fields_ = [
        ("m", ctypes.c_void_p),
        ("d", ctypes.c_void_p),
        ("nq", ctypes.c_int),
        ("site", ctypes.c_int),
        ("body", ctypes.c_int),
        ("sensor", ctypes.c_int),
        ("tau_max", _Doubles),
        ("qdot_max", _Doubles),
        ("q_lo", _Doubles),
        ("q_hi", _Doubles),
        ("tau", _Doubles),
        ("w_op", ctypes.c_double * 6),
        ("w_env", ctypes.c_double * 6),
        ("out", ctypes.c_double * (2 * MAX_NQ + 13)),
        ("excess", ctypes.c_double),
        ("lp_a", ctypes.c_double),
        ("lp_b", ctypes.c_double),
        ("lp_y", _Doubles),
    ]


def _mujoco_build_args() -> tuple[tuple[str, ...], str]:
    """(compiler arguments to build against the installed MuJoCo, '') or ((), why not)."""
    if not _LINUX:
        return (), f"the compiled plant step is built on Linux only (this is {sys.platform})"
    root = Path(mujoco.__file__).resolve().parent
    if not (root / "include" / "mujoco" / "mujoco.h").is_file():
        return (), f"the MuJoCo wheel at {root} has no C headers (include/mujoco/mujoco.h)"
    libs = sorted(root.glob("libmujoco.so*"))
    if not libs:
        return (), f"the MuJoCo wheel at {root} has no libmujoco.so"
    return (f"-I{root / 'include'}", str(libs[-1]), f"-Wl,-rpath,{root}"), ""


@functools.cache
def _library() -> tuple[Any, str]:
    """(the loaded plant_step library, '') or (None, why not); built and checked once per process.

    Why not is logged once: as a warning where it should have worked (Linux), as
    information elsewhere (expected), not at all when ``GAC_PLANT_BACKEND=python`` asked for it.
    """
    if os.environ.get("GAC_PLANT_BACKEND", "") == "python":
        return None, "GAC_PLANT_BACKEND=python"
    lib, why = _build()
    if lib is None:
        level = logging.WARNING if _LINUX else logging.INFO
        log.log(level, "the plant's step runs in Python (slower, the same results): %s", why)
    return lib, why


def _build() -> tuple[Any, str]:
    """Compile (or find in the cache) and check the library: (library, '') or (None, why not)."""
    args, why = _mujoco_build_args()
    if why:
        return None, why
    src = resources.files("gac_cli.sim").joinpath("plant_step.c").read_text(encoding="utf-8")
    lib, info = load_c_library("plant_step", src, args, key=(mujoco.__version__,))
    if lib is None:
        return None, info
    if lib.gac_plant_version() != mujoco.mj_version():
        return None, f"{info} was built with MuJoCo {lib.gac_plant_version()}, running {mujoco.mj_version()}"
    if lib.gac_plant_size() != ctypes.sizeof(_PlantStruct):
        return None, f"{info}: struct size {lib.gac_plant_size()} != the binding's {ctypes.sizeof(_PlantStruct)}"
    lib.gac_plant_step.restype = ctypes.c_int
    lib.gac_plant_lowpass.restype = None
    return lib, ""


def native_plant() -> str:
    """'' when the compiled plant step can be used in this process, else why not."""
    return _library()[1]


class NativeStep:
    """The C step of one plant: write :attr:`tau`, :attr:`w_op`, :attr:`w_env`, call :meth:`run`, read :attr:`out`.

    ``out`` holds ``q, qdot`` (nq each), the tool's ``p`` (3), ``Q`` (4) and
    ``[v; omega]`` (6) after the step (:meth:`state` splits a copy of it);
    :attr:`excess` the largest distance past a position limit. :meth:`run`
    returns the bits of plant_step.c.
    The plant keeps ``model`` and ``data`` alive (the struct holds their
    addresses); the limits are re-read with :meth:`set_limits`.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, nq: int, site: int, body: int, sensor: int):
        lib, why = _library()
        if lib is None:
            raise RuntimeError(why)
        if nq > MAX_NQ:
            raise RuntimeError(f"the compiled plant step holds at most {MAX_NQ} joints, the model has {nq}")
        s = self._struct = _PlantStruct()
        s.m, s.d = model._address, data._address
        s.nq, s.site, s.body, s.sensor = nq, site, body, sensor
        self._model, self._data = model, data  # what the addresses point into
        self.nq = nq
        self.tau = np.ctypeslib.as_array(s.tau)[:nq]
        self.w_op = np.ctypeslib.as_array(s.w_op)
        self.w_env = np.ctypeslib.as_array(s.w_env)
        self.out = np.ctypeslib.as_array(s.out)[: 2 * nq + 13]
        n = nq  # where q, qdot, p, Q and [v; omega] lie in out
        self._fields = (
            slice(0, n),
            slice(n, 2 * n),
            slice(2 * n, 2 * n + 3),
            slice(2 * n + 3, 2 * n + 7),
            slice(2 * n + 7, None),
        )
        self.run = functools.partial(lib.gac_plant_step, ctypes.byref(s))
        self._lowpass = functools.partial(lib.gac_plant_lowpass, ctypes.byref(s))
        self.lp_y = np.ctypeslib.as_array(s.lp_y)[:nq]

    def set_lowpass(self, a: float, b: float, y: np.ndarray) -> None:
        """The torque low-pass ``y = a x + b y_prev`` and its state ``y`` (Nm), for :meth:`lowpass`."""
        self._struct.lp_a, self._struct.lp_b = a, b
        self.lp_y[:] = y

    def lowpass(self, tau: np.ndarray) -> np.ndarray:
        """``tau`` through the torque low-pass (``gac_plant_lowpass``): a fresh array; the state moves on."""
        self.tau[:] = tau
        self._lowpass()
        return self.tau.copy()

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qdot, p, Q, [v; omega])`` after the last step: views of one fresh copy of :attr:`out`."""
        x, (q, qdot, p, Q, v) = self.out.copy(), self._fields
        return x[q], x[qdot], x[p], x[Q], x[v]

    @property
    def excess(self) -> float:
        """The largest distance past a position limit after the last step, rad (<= 0: within every range)."""
        return float(self._struct.excess)

    def set_limits(self, tau_max: list[float], qdot_max: list[float], q_lo: list[float], q_hi: list[float]) -> None:
        """The torque [Nm] and speed [rad/s] limits and the position ranges [rad] the step applies and checks."""
        s, n = self._struct, self.nq
        s.tau_max[:n], s.qdot_max[:n], s.q_lo[:n], s.q_hi[:n] = tau_max, qdot_max, q_lo, q_hi


__all__ = ["ERRORS", "NativeStep", "native_plant"]
