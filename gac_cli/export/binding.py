"""Compile an exported library and call it from Python: one ctypes call per cycle over preallocated buffers.

:func:`build_library` compiles ``NAME.c`` with the system compiler and the
flags the export promises (``-std=c99 -Wall -Wextra -Werror -O2``, plus
``-shared -fPIC``) into the evaluator cache (``$GAC_CACHE_DIR``, see
:func:`gac_cli.codegen.cache_dir`), keyed by a hash of the sources, the
compiler and the flags. :class:`ExportedLibrary` loads it and builds the
ctypes twins of ``NAME_input``, ``NAME_output``, ``NAME_params`` and
``NAME_kin`` (checked against the library's own ``sizeof``), and
:class:`CContext` is one controller context with its input and output
structs: write the input through the numpy views, call :meth:`CContext.step`
(or ``step_q``) -- a ``functools.partial`` over three pointers, so the call
converts no arguments -- and read the output struct.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import re
import subprocess
import tempfile
import threading
from pathlib import Path
from typing import Any

import numpy as np

from gac_cli import codegen
from gac_cli.errors import GacError
from gac_cli.export.generate import DC_VARIANT_CODES, ExportSources
from gac_cli.robot.model import FRI_PERIOD_S

#: what the export promises to compile with (the issue's flags), and what a shared library needs
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2")
SHARED_FLAGS = ("-shared", "-fPIC")
STATUS = {0: "ok", 1: "stopped", 2: "bad input", 3: "not started", 4: "bad argument"}
CONTROLLER_CODES = {"gac": 0, "gac-paper": 0, "gc": 1, "dc": 2}
#: the output struct's ints, in order (then two long longs, the safe GAC's ints, then the doubles)
OUTPUT_INTS = ("status", "flags", "phase", "switched", "have_pose", "have_nearest", "have_energy", "iterations")
#: the safe GAC's ints after the long longs: its delay level, the delay estimator's lag and plausible delays (bits)
OUTPUT_LEVEL_INTS = ("level", "delay_lag", "delay_plausible", "stale")
#: the output's scalar doubles (the others are arrays)
OUTPUT_SCALARS = frozenset(
    "t psi position_error angle_error torque_demand stored_energy rho K_max S_max observer_energy observer_band "
    "noise_var law_damping_scale".split()
)

_lock = threading.Lock()
_loaded: dict[str, ExportedLibrary] = {}


def compile_sources(sources: ExportSources, target: Path, flags: tuple[str, ...] = CFLAGS) -> None:
    """Compile ``NAME.c`` of ``sources`` into the shared library ``target``; raises GacError with the compiler's output."""
    cc = codegen.compiler()
    if cc is None:
        raise GacError("no C compiler found (set CC or install cc/gcc): the exported library cannot be built")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="gac-export-") as tmp:
        for fname in (f"{sources.name}.h", f"{sources.name}.c"):
            (Path(tmp) / fname).write_text(sources.files[fname], encoding="utf-8")
        tmp_so = target.parent / f".{target.name}.{os.getpid()}.{threading.get_ident()}.tmp"
        cmd = [cc, *flags, *SHARED_FLAGS, str(Path(tmp) / f"{sources.name}.c"), "-o", str(tmp_so), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            tmp_so.unlink(missing_ok=True)
            raise GacError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr.strip()[:4000]}")
        os.replace(tmp_so, target)  # atomic: concurrent processes see a complete library or none


def build_library(sources: ExportSources) -> Path:
    """The compiled shared library of ``sources`` (compiled on first use, then cached)."""
    cc = codegen.compiler() or ""
    text = "\0".join((sources.files[f"{sources.name}.h"], sources.files[f"{sources.name}.c"], cc, *CFLAGS))
    key = hashlib.sha256(text.encode()).hexdigest()[:24]
    path = codegen.cache_dir() / "export" / f"lib{sources.name}_{key}.so"
    with _lock:
        if not path.exists():
            compile_sources(sources, path)
    return path


def _struct(name: str, fields: list[tuple[str, Any]]) -> type[ctypes.Structure]:
    return type(name, (ctypes.Structure,), {"_fields_": fields})


class ExportedLibrary:
    """A loaded exported library: its functions and the ctypes twins of its structs.

    Args:
        path: the shared library (:func:`build_library`).
        sources: what it was built from (sizes, name, phases).
    """

    def __init__(self, path: Path, sources: ExportSources):
        self.path = Path(path)
        self.sources = sources
        self.name = sources.name
        nq, mm = sources.nq, sources.max_m
        self.nq, self.max_m = nq, mm
        found = re.search(rf"#define {self.name.upper()}_MAX_MARGIN (\d+)", sources.files[f"{self.name}.h"])
        self.max_margin = int(found.group(1)) if found else 0  #: the largest params.delay_margin
        self.with_kinematics = sources.with_kinematics
        self.dll = ctypes.PyDLL(str(self.path))  # the GIL stays held for the microsecond call
        d, i, ll = ctypes.c_double, ctypes.c_int, ctypes.c_longlong
        self.DCParams = _struct(
            "DCParams",
            [
                *(
                    (f, d)
                    for f in "sigma0_t sigma0_r sigma1_t sigma1_r sigma2_t sigma2_r fc tau_c theta d_tr_t d_tr_r d_min_t d_min_r".split()
                ),
                ("variant", i),  # DC_VARIANT_CODES
            ],
        )
        self.Params = _struct(
            "Params",
            [
                ("controller", i),
                ("safety", i),
                ("delay_cycles", i),
                ("delay_margin", i),
                ("dt", d),
                ("max_iterations", i),
                ("tau_limit", d * nq),
                ("qdot_limit", d * nq),
                ("q_lower", d * nq),
                ("q_upper", d * nq),
                ("q_margin", d),
                ("wrench_limit_N", d),
                ("wrench_limit_Nm", d),
                ("slew_limit", d),
                ("dc", self.DCParams),
            ],
        )
        self.Input = _struct(
            "Input",
            [
                ("t", d),
                ("q", d * nq),
                ("qdot", d * nq),
                ("wrench_ext", d * 6),
                ("wrench_contact", d * 6),
                ("p", d * 3),
                ("Q", d * 4),
                ("J", (d * nq) * 6),
                ("M", (d * nq) * nq),
                ("g", d * nq),
            ],
        )
        self.Output = _struct(
            "Output",
            [
                *((f, i) for f in OUTPUT_INTS),
                ("rejected", ll),
                ("errors", ll),
                *((f, i) for f in OUTPUT_LEVEL_INTS),
                *((f, d if f in OUTPUT_SCALARS else d * n) for f, n in self.output_doubles()),
            ],
        )
        self.Kin = _struct(
            "Kin", [("p", d * 3), ("Q", d * 4), ("J", (d * nq) * 6), ("M", (d * nq) * nq), ("g", d * nq)]
        )
        sizes = (ctypes.c_size_t * 4)()
        self._fn("sizes", None, [ctypes.c_void_p])(sizes)
        want = [ctypes.sizeof(self.Input), ctypes.sizeof(self.Output), ctypes.sizeof(self.Params)]
        if list(sizes)[:3] != want:
            raise GacError(f"{self.path}: struct sizes {list(sizes)[:3]} != the binding's {want} (stale library?)")
        self.context_size = int(sizes[3])
        vp = ctypes.c_void_p
        self.init = self._fn("init", ctypes.c_int, [vp, vp])
        self.start_phase = self._fn("start_phase", ctypes.c_int, [vp, ctypes.c_int, vp])
        self.start_phase_at = self._fn("start_phase_at", ctypes.c_int, [vp, ctypes.c_int, vp, vp])
        self.step = self._fn("step", ctypes.c_int, [vp, vp, vp])
        self.step_q: Any = self._fn("step_q", ctypes.c_int, [vp, vp, vp]) if self.with_kinematics else None
        self.kinematics: Any = self._fn("kinematics", ctypes.c_int, [vp, vp]) if self.with_kinematics else None
        self.stored_energy = self._fn("stored_energy", ctypes.c_int, [vp, ctypes.c_double, vp])
        self.default_params_fn = self._fn("default_params", None, [vp])
        self.phase_count = int(self._fn("phase_count", ctypes.c_int, [])())

    def output_doubles(self) -> list[tuple[str, int]]:
        """The output struct's doubles (contiguous, in order) and their lengths."""
        nq, mm = self.nq, self.max_m
        return [("t", 1), ("tau", nq), ("tau_total", nq), ("u", 6), ("p", 3), ("Q", 4), ("twist", 6), ("sigma", mm),
                ("psi", 1), ("position_error", 1), ("angle_error", 1), ("torque_demand", 1), ("stored_energy", 1),
                ("pd", 3), ("Qd", 4), ("e", 6), ("rho", 1), ("K_max", 1), ("S_max", 1), ("observer_energy", 1),
                ("observer_band", 1), ("noise_var", 1), ("law_damping_scale", 1), ("anchor", 7)]  # fmt: skip

    def _fn(self, what: str, restype: Any, argtypes: list[Any]) -> Any:
        fn = getattr(self.dll, f"{self.name}_{what}")
        fn.restype = restype
        fn.argtypes = argtypes
        return fn

    def default_params(self) -> ctypes.Structure:
        """``NAME_default_params``: GAC, the phases' safety setting, one cycle of delay, 1 ms."""
        p = self.Params()
        self.default_params_fn(ctypes.addressof(p))
        return p

    def params(
        self,
        controller: str = "gac",
        *,
        safety: bool | None = None,
        delay_cycles: int = 1,
        dt: float = FRI_PERIOD_S,
        delay_margin: int | None = None,
        dc_variant: str = "reconstruction",
        tau_limit: Any = None,
        qdot_limit: Any = None,
        q_margin: float | None = None,
        wrench_limit: tuple[float, float] | None = None,
        slew_limit: float | None = None,
    ) -> ctypes.Structure:
        """Parameters for a controller name (``gac``, ``gac-paper``, ``gc``, ``dc``) as :func:`make_controller` takes them.

        ``delay_margin``: the safe GAC's (``GACController``'s; None: the library's default, gac.py ``DELAY_MARGIN``).
        ``dc_variant``: the form of DC's law (a name of ``DC_VARIANTS``, docs/dc_baseline.md; only DC uses it).
        ``tau_limit`` (Nm), ``qdot_limit`` (rad/s; one value or one per joint), ``q_margin`` (rad),
        ``wrench_limit`` (``(N, Nm)``) and ``slew_limit`` (Nm per cycle): as
        :class:`~gac_cli.controllers.base.Controller` takes them; None: the library's defaults (the model file's
        limits, safety.py ``POSITION_MARGIN_RAD``, ``WRENCH_LIMIT_N``/``_NM``, base.py ``SLEW_LIMIT_NM``).
        """
        from gac_cli.errors import UnknownNameError

        if controller not in CONTROLLER_CODES:
            raise UnknownNameError("controller", controller, list(CONTROLLER_CODES))
        if dc_variant not in DC_VARIANT_CODES:
            raise UnknownNameError("DC variant", dc_variant, list(DC_VARIANT_CODES))
        p = self.default_params()
        p.controller = CONTROLLER_CODES[controller]
        p.safety = 0 if controller == "gac-paper" else (-1 if safety is None else int(bool(safety)))
        p.delay_cycles = int(delay_cycles)
        if delay_margin is not None:
            p.delay_margin = int(delay_margin)
        p.dt = float(dt)
        p.dc.variant = DC_VARIANT_CODES[dc_variant]
        if tau_limit is not None:
            p.tau_limit[:] = np.broadcast_to(np.asarray(tau_limit, float), (self.nq,)).tolist()
        if qdot_limit is not None:
            p.qdot_limit[:] = np.broadcast_to(np.asarray(qdot_limit, float), (self.nq,)).tolist()
        if q_margin is not None:
            p.q_margin = float(q_margin)
        if wrench_limit is not None:
            p.wrench_limit_N, p.wrench_limit_Nm = (float(v) for v in wrench_limit)
        if slew_limit is not None:
            p.slew_limit = float(slew_limit)
        return p

    def context(self, params: ctypes.Structure | None = None) -> CContext:
        """A new controller context (its own state and buffers)."""
        return CContext(self, self.default_params() if params is None else params)


class CContext:
    """One controller context of an :class:`ExportedLibrary`, with its input and output structs.

    Attributes (numpy views of the input struct, write into them): ``q``,
    ``qdot``, ``wrench_ext``, ``wrench_contact``, ``p``, ``Q``, ``J``,
    ``M``, ``g``; ``input.t``; ``measured``, the first four as one view
    (``[q; qdot; wrench_ext; wrench_contact]``, 2 nq + 12 doubles). ``output`` is the output struct; ``tau``,
    ``tau_total`` ... are numpy views of it (read them before the next step).
    """

    def __init__(self, lib: ExportedLibrary, params: ctypes.Structure):
        self.lib = lib
        self.params = params
        self._ctx = (ctypes.c_double * (lib.context_size // 8 + 1))()
        self.input = lib.Input()
        self.output = lib.Output()
        ptr = ctypes.addressof
        self._ptr = ptr(self._ctx)
        status = lib.init(self._ptr, ptr(params))
        if status != 0:
            raise GacError(f"{lib.name}_init refused the parameters (status {status}: {STATUS.get(status, status)})")
        ins, outs = ptr(self.input), ptr(self.output)
        self.step = functools.partial(lib.step, self._ptr, ins, outs)  #: run one cycle from the whole input
        #: run one cycle from t, q, qdot and the wrenches (kinematics in C); None without kinematics
        self.step_q: Any = functools.partial(lib.step_q, self._ptr, ins, outs) if lib.step_q is not None else None
        view = np.ctypeslib.as_array
        i, o = self.input, self.output
        self.q, self.qdot, self.wrench_ext, self.wrench_contact = (
            view(i.q),
            view(i.qdot),
            view(i.wrench_ext),
            view(i.wrench_contact),
        )
        self.p, self.Q, self.J, self.M, self.g = view(i.p), view(i.Q), view(i.J), view(i.M), view(i.g)
        In = type(i)
        n_measured = 2 * lib.nq + 12
        if In.wrench_contact.offset + 48 - In.q.offset != 8 * n_measured:  # pragma: no cover (C99 packs doubles)
            raise GacError(f"{lib.name}_input: q ... wrench_contact are not contiguous")
        #: q, qdot, wrench_ext, wrench_contact as one view of the input struct: one write per cycle
        self.measured = np.frombuffer(memoryview(i).cast("B"), dtype=np.float64, count=n_measured, offset=In.q.offset)
        self.tau, self.tau_total, self.u = view(o.tau), view(o.tau_total), view(o.u)
        n_doubles = sum(n for _, n in lib.output_doubles())
        start = type(o).t.offset
        #: every double of the output, t to anchor (one copy reads them all); offsets in :attr:`offsets`
        self.doubles = np.frombuffer(memoryview(o).cast("B"), dtype=np.float64, count=n_doubles, offset=start)
        self.ints = np.frombuffer(
            memoryview(o).cast("B"), dtype=np.intc, count=len(OUTPUT_INTS)
        )  #: status ... iterations
        self.offsets: dict[str, int] = {}
        at = 0
        for f, n in lib.output_doubles():
            self.offsets[f] = at
            at += n
        self.out_p, self.out_Q, self.twist, self.sigma = view(o.p), view(o.Q), view(o.twist), view(o.sigma)
        self._anchor = (ctypes.c_double * 7)()
        self._energy = ctypes.c_double(0.0)
        self._kin = lib.Kin() if lib.with_kinematics else None

    def start_phase(self, phase: int, anchor: Any, sigma: Any = None) -> int:
        """``NAME_start_phase`` (``sigma`` None) or ``NAME_start_phase_at`` from ``sigma``: 0 (ok) or 4 (bad argument)."""
        self._anchor[:] = [float(v) for v in np.asarray(anchor, float).reshape(7)]
        if sigma is None:
            return int(self.lib.start_phase(self._ptr, int(phase), ctypes.addressof(self._anchor)))
        s = np.asarray(sigma, float).reshape(-1)
        at = (ctypes.c_double * max(1, len(s)))(*s.tolist())
        return int(self.lib.start_phase_at(self._ptr, int(phase), ctypes.addressof(self._anchor), ctypes.addressof(at)))

    def stored_energy(self, psi: float) -> float:
        """``NAME_stored_energy`` at ``psi``: J, or NaN where it is undefined."""
        ok = self.lib.stored_energy(self._ptr, float(psi), ctypes.addressof(self._energy))
        return float(self._energy.value) if ok else float("nan")

    def kinematics(self, q: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """``NAME_kinematics``: (p, Q, J, M, g) at q, or None when q or a result is not finite (or no kinematics)."""
        if self._kin is None:
            return None
        qa = (ctypes.c_double * self.lib.nq)(*[float(v) for v in np.asarray(q, float).reshape(self.lib.nq)])
        ok = self.lib.kinematics(ctypes.addressof(qa), ctypes.addressof(self._kin))
        if not ok:
            return None
        k, view = self._kin, np.ctypeslib.as_array
        return view(k.p).copy(), view(k.Q).copy(), view(k.J).copy(), view(k.M).copy(), view(k.g).copy()


def load(sources: ExportSources) -> ExportedLibrary:
    """The compiled, loaded library of ``sources`` (once per process and library file)."""
    path = build_library(sources)
    with _lock:
        lib = _loaded.get(str(path))
        if lib is None:
            lib = _loaded[str(path)] = ExportedLibrary(path, sources)
    return lib


__all__ = ["CFLAGS", "CContext", "ExportedLibrary", "build_library", "compile_sources", "load"]
