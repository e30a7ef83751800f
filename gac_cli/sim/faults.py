"""What a real arm's loop does that the nominal simulation does not: the plant, the controller's model, the sensors.

One :class:`Faults` bundle describes a run's conditions, as public options of
:func:`~gac_cli.sim.run.simulate` (``faults=``) and ``--fault`` on
``gac simulate`` / ``gac stress`` (:func:`parse_faults`):

* :class:`PlantFaults`, the arm as it really is: an unknown payload at the
  tool, white torque noise and a position-dependent torque ripple of the
  drives, joint friction other than the model file's, an actuation delay
  longer than the controller was told and a jitter on it, another control
  period, libfranka's low-pass on the commanded torque;
* :class:`ModelErrors`, the controller's model of the arm: its gravity and
  its inertia off by a factor;
* sensor faults (:mod:`gac_cli.sim.sensors`): quantization with velocities
  from differences, a wrench bias, measurement delay, spikes, noise, stale
  packets.

**Energy bookkeeping** (docs/safety.md, "Faults"). A disturbance is an energy
source the controller cannot be blamed for, so the passivity check counts
its work as that of another port (``RunLog.disturbance_work``): the work of
the drives' noise and ripple (the plant measures it per step, the torque
being constant over a step), and the work of the gravity the controller does
not compensate, ``-(U(q) - U(q0))`` with ``U = PE_true - PE_model`` (an
unknown payload, a wrong gravity model). Nothing else is credited: the
delay, the jitter, the torque filter (a linear causal filter on the command,
like a delay part of the loop), the sensors' faults and the inertia error act
only through what the controller does with them.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from gac_cli.errors import GacError, UnknownNameError
from gac_cli.robot.model import FRI_PERIOD_S
from gac_cli.sim.sensors import Bias, Delay, Noise, Quantization, SensorFault, SensorFaults, Spike, Spikes, Stale

#: default spatial period of the ripple, rad of joint angle (a harmonic drive's ripple repeats a few times per
#: degree of output; 0.05 rad gives 3 Hz at 1 rad/s, inside the band a 1 kHz loop renders)
RIPPLE_PERIOD_RAD = 0.05


#: libfranka's ``kMaxCutoffFrequency``: at this cutoff or above it does not filter the commanded torque, Hz
LOWPASS_MAX_CUTOFF_HZ = 1000.0


def lowpass_gain(cutoff_hz: float, period_s: float) -> float:
    """The gain ``a`` of libfranka's ``franka::lowpassFilter``, ``y_k = a x_k + (1 - a) y_(k-1)``.

    ``a = T / (T + 1 / (2 pi f_c))`` with ``T`` the period, written as
    libfranka computes it; 1 (no filter) at or above
    :data:`LOWPASS_MAX_CUTOFF_HZ`, as libfranka's control loop skips the
    filter there. ``gac_cli.export.loop_model.filter_gain`` (the loop model of the libfranka glue) is this one.
    """
    if not cutoff_hz > 0.0:
        raise FaultSpecError(f"fault torque-filter: the cutoff must be > 0 Hz (got {cutoff_hz!r})")
    if cutoff_hz >= LOWPASS_MAX_CUTOFF_HZ:
        return 1.0
    return period_s / (period_s + (1.0 / (2.0 * math.pi * cutoff_hz)))


class FaultSpecError(GacError, ValueError):
    """A ``--fault`` specification that cannot be read (the message lists what is valid)."""


def _finite(name: str, value: float, lo: float = -math.inf, hi: float = math.inf) -> float:
    v = float(value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise FaultSpecError(f"fault {name}: expected a finite number in [{lo:g}, {hi:g}], got {value!r}")
    return v


@dataclass(frozen=True)
class PlantFaults:
    """The real arm, where it differs from the model file (every field's default changes nothing)."""

    payload_kg: float = 0.0  #: an unknown point mass at the tool, kg (the controller's model does not have it)
    payload_com_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: its position in the tool frame, m
    torque_noise_Nm: float = 0.0  #: standard deviation of white noise on every joint's torque, Nm (per cycle)
    ripple_Nm: float = 0.0  #: amplitude of a torque ripple ``A sin(2 pi q_i / period + phi_i)`` per joint, Nm
    ripple_period_rad: float = RIPPLE_PERIOD_RAD  #: its spatial period, rad
    #: actuation delay beyond what the controller was told, cycles (< 0: shorter than told, e.g. a controller told
    #: the delay of a filter's lag as well, as the libfranka glue's)
    extra_delay_cycles: int = 0
    jitter_cycles: int = 0  #: each command arrives up to this many cycles later still (uniform), cycles
    friction_scale: float = 1.0  #: the arm's viscous joint friction over the model file's
    coulomb_Nm: float = 0.0  #: dry (Coulomb) friction on every joint, Nm
    period_s: float | None = None  #: the control period, s (None: the interface's, 1 ms); the controller is told
    #: cutoff of libfranka's first-order low-pass on the commanded torque, Hz (None or 0: no filter; at or above
    #: :data:`LOWPASS_MAX_CUTOFF_HZ` libfranka does not filter either): see :func:`lowpass_gain`
    torque_filter_hz: float | None = None
    seed: int = 0  #: the random streams of the noise, the jitter and the ripple's phases

    def __post_init__(self) -> None:
        _finite("payload mass (kg)", self.payload_kg, 0.0, 100.0)
        if len(self.payload_com_m) != 3:
            raise FaultSpecError(f"fault payload: the centre of mass needs 3 numbers (got {self.payload_com_m})")
        for c in self.payload_com_m:
            _finite("payload centre of mass (m)", c, -2.0, 2.0)
        _finite("torque noise (Nm)", self.torque_noise_Nm, 0.0, 1e3)
        _finite("torque ripple (Nm)", self.ripple_Nm, 0.0, 1e3)
        if not (math.isfinite(self.ripple_period_rad) and self.ripple_period_rad > 0.0):
            raise FaultSpecError(f"fault ripple: the period must be > 0 rad (got {self.ripple_period_rad})")
        for name, lowest in (("extra_delay_cycles", -100), ("jitter_cycles", 0)):  # a delay may be shorter than told
            v = getattr(self, name)
            if not (isinstance(v, int) and lowest <= v <= 100):
                raise FaultSpecError(f"fault {name}: expected an integer in [{lowest}, 100] cycles, got {v!r}")
        _finite("friction scale", self.friction_scale, 0.0, 100.0)
        _finite("Coulomb friction (Nm)", self.coulomb_Nm, 0.0, 1e3)
        if self.period_s is not None:
            _finite("control period (s)", self.period_s, 1e-4, 0.02)
        if self.torque_filter_hz is not None:
            cutoff = _finite("torque filter cutoff (Hz)", self.torque_filter_hz, 0.0, 1e6)
            # 0 is no filter, as None (one spelling of "off": PlantFaults() == PlantFaults(torque_filter_hz=0))
            object.__setattr__(self, "torque_filter_hz", cutoff if cutoff > 0.0 else None)

    def torque_filter_gain(self, period_s: float) -> float:
        """The gain ``a`` of the torque low-pass at the control period ``period_s`` (1: no filter)."""
        return 1.0 if self.torque_filter_hz is None else lowpass_gain(self.torque_filter_hz, period_s)

    @property
    def torque_disturbance(self) -> bool:
        """The drives add noise or ripple to the commanded torque."""
        return self.torque_noise_Nm > 0.0 or self.ripple_Nm > 0.0

    @property
    def active(self) -> bool:
        """Some field differs from the model file."""
        return self != PlantFaults(seed=self.seed)


@dataclass(frozen=True)
class ModelErrors:
    """How the controller's model of the arm is wrong: its gravity and its link inertias times a factor."""

    gravity_scale: float = 1.0  #: the model's gravity torques over the arm's (1.1: 10 % heavier)
    inertia_scale: float = 1.0  #: the model's link masses and inertias over the arm's, in M(q)

    def __post_init__(self) -> None:
        _finite("gravity scale", self.gravity_scale, 0.0, 10.0)
        _finite("inertia scale", self.inertia_scale, 0.01, 100.0)

    @property
    def active(self) -> bool:
        """The model is wrong at all."""
        return self.gravity_scale != 1.0 or self.inertia_scale != 1.0

    def apply(self, robot: Any) -> Any:
        """The controller's model: ``robot`` (a :class:`~gac_cli.robot.model.RobotModel`) with these errors."""
        if not self.active:
            return robot
        return robot.with_errors(gravity_scale=self.gravity_scale, inertia_scale=self.inertia_scale)


@dataclass(frozen=True)
class Faults:
    """A run's conditions: the plant, the controller's model and the sensor faults (:func:`parse_faults`)."""

    plant: PlantFaults = field(default_factory=PlantFaults)
    model: ModelErrors = field(default_factory=ModelErrors)
    sensors: tuple[SensorFault, ...] = ()
    specs: tuple[str, ...] = ()  #: the ``--fault`` texts this was read from (to print a reproducible command)

    @property
    def active(self) -> bool:
        """Anything differs from the nominal loop."""
        return self.plant.active or self.model.active or any(s.active for s in self.sensors)

    def sensor_set(self, dt: float, base: SensorFaults | None = None) -> SensorFaults | None:
        """The sensor faults as one :class:`SensorFaults` (after ``base``'s parts), None when there are none."""
        parts = (*(base.parts if base is not None else ()), *self.sensors)
        if not parts:
            return base
        seed = base.seed if base is not None else self.plant.seed
        return SensorFaults.of(*parts, seed=seed, dt=dt)

    def describe(self) -> str:
        """The ``--fault`` options that give these conditions (``''``: none)."""
        return " ".join(f"--fault {s}" for s in self.specs)


# ----------------------------------------------------------------------------------------------- parsing

#: ``--fault NAME=VALUE``: what each name sets (docs/cli.md, "Faults")
FAULT_NAMES: dict[str, str] = {
    "delay": "actuation delay beyond what the controller is told, cycles (integer, e.g. delay=2; < 0: shorter)",
    "jitter": "each command arrives up to N cycles later still, uniformly (integer)",
    "period": "control period, s (e.g. period=0.002; the controller is told)",
    "payload": "unknown payload, kg, optionally @x,y,z its centre in the tool frame, m (payload=1@0,0,0.05)",
    "torque-noise": "white noise on every joint torque, standard deviation in Nm (torque-noise=1)",
    "ripple": "torque ripple amplitude, Nm, optionally @period in rad of joint angle (ripple=1@0.05)",
    "friction": "viscous joint friction as a multiple of the model file's (friction=0.5)",
    "coulomb": "dry friction on every joint, Nm",
    "torque-filter": "libfranka's low-pass on the commanded torque, cutoff in Hz (torque-filter=100; 0: none)",
    "gravity": "the controller's gravity model over the arm's (gravity=1.1: 10 % heavier)",
    "inertia": "the controller's link inertias over the arm's (inertia=0.9)",
    "bias": "measured wrench bias fx,fy,fz[,mx,my,mz], N and Nm, world frame (bias=5,0,0,0,0.5,0)",
    "quantization": "encoder step, rad, velocities from differences (quantization=1e-4)",
    "noise": "sensor noise q[,qdot[,wrench]]: rad, rad/s, N (noise=1e-4,1e-3)",
    "stale": "probability of a repeated (stale) packet (stale=0.1)",
    "sensor-delay": "measurement delay, cycles (integer)",
    "spike": "one corrupted sample at t, s, optionally @joint (0-based) and :size in rad or nan (spike=0.4@1:0.01)",
    "seed": "seed of the faults' random streams (integer)",
}

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def _numbers(name: str, text: str, counts: Sequence[int]) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in counts or not all(re.fullmatch(_NUMBER, p) for p in parts):
        want = " or ".join(str(c) for c in counts)
        raise FaultSpecError(
            f"fault {name}: expected {want} comma-separated numbers, got '{text}' ({FAULT_NAMES[name]})"
        )
    return [float(p) for p in parts]


def _integer(name: str, text: str, signed: bool = False) -> int:
    t = text.strip().lstrip("+")
    if not re.fullmatch(r"-?\d+" if signed else r"\d+", t):
        what = "an integer" if signed else "an integer >= 0"
        raise FaultSpecError(f"fault {name}: expected {what}, got '{text}' ({FAULT_NAMES[name]})")
    return int(t)


def parse_faults(specs: Sequence[str], base: Faults | None = None, dt: float = FRI_PERIOD_S) -> Faults:
    """The :class:`Faults` of ``--fault NAME=VALUE`` texts (:data:`FAULT_NAMES`), applied in order onto ``base``.

    Raises :class:`FaultSpecError` naming the text and what is valid.
    """
    out = base if base is not None else Faults()
    plant: dict[str, Any] = {}
    model: dict[str, Any] = {}
    sensors: list[SensorFault] = list(out.sensors)
    for spec in specs:
        name, eq, value = spec.partition("=")
        name = name.strip().lower()
        if name not in FAULT_NAMES:
            raise UnknownNameError("fault", name, FAULT_NAMES)
        if not eq or not value.strip():
            raise FaultSpecError(f"fault '{spec}': expected {name}=VALUE ({FAULT_NAMES[name]})")
        value = value.strip()
        if name == "delay":
            plant["extra_delay_cycles"] = _integer(name, value, signed=True)
        elif name == "jitter":
            plant["jitter_cycles"] = _integer(name, value)
        elif name == "period":
            plant["period_s"] = _numbers(name, value, (1,))[0]
        elif name == "payload":
            mass, _, com = value.partition("@")
            plant["payload_kg"] = _numbers(name, mass, (1,))[0]
            if com:
                plant["payload_com_m"] = tuple(_numbers(name, com, (3,)))
        elif name == "torque-noise":
            plant["torque_noise_Nm"] = _numbers(name, value, (1,))[0]
        elif name == "ripple":
            amp, _, period = value.partition("@")
            plant["ripple_Nm"] = _numbers(name, amp, (1,))[0]
            if period:
                plant["ripple_period_rad"] = _numbers(name, period, (1,))[0]
        elif name == "friction":
            plant["friction_scale"] = _numbers(name, value, (1,))[0]
        elif name == "coulomb":
            plant["coulomb_Nm"] = _numbers(name, value, (1,))[0]
        elif name == "torque-filter":
            plant["torque_filter_hz"] = _numbers(name, value, (1,))[0]
        elif name == "gravity":
            model["gravity_scale"] = _numbers(name, value, (1,))[0]
        elif name == "inertia":
            model["inertia_scale"] = _numbers(name, value, (1,))[0]
        elif name == "bias":
            sensors.append(Bias(_numbers(name, value, (3, 6))))
        elif name == "quantization":
            sensors.append(Quantization(_numbers(name, value, (1,))[0], "difference", dt))
        elif name == "noise":
            sensors.append(Noise(*_numbers(name, value, (1, 2, 3))))
        elif name == "stale":
            sensors.append(Stale(_numbers(name, value, (1,))[0]))
        elif name == "sensor-delay":
            sensors.append(Delay(_integer(name, value)))
        elif name == "spike":
            sensors.append(Spikes((_spike(value),), dt))
        elif name == "seed":
            plant["seed"] = _integer(name, value)
    return Faults(replace(out.plant, **plant), replace(out.model, **model), tuple(sensors), (*out.specs, *specs))


def _spike(value: str) -> Spike:
    t, _, rest = value.partition("@")
    joint, _, size = rest.partition(":")
    time_s = _numbers("spike", t, (1,))[0]
    j = _integer("spike", joint) if joint else 1
    s = math.nan if size.strip().lower() == "nan" else (_numbers("spike", size, (1,))[0] if size else 0.01)
    return Spike(time_s, j, s)


# ------------------------------------------------------------------------------------- the drives' torque


class TorqueDisturbance:
    """The drives' noise and ripple on the acting torque (:class:`PlantFaults`), with its work.

    ``tau_limit``: the acting torque stays within the limits (a drive cannot
    exceed its peak torque); :meth:`apply` returns the disturbance that
    acted, whose work over the step the plant adds to :attr:`work`.
    """

    def __init__(self, faults: PlantFaults, nq: int):
        self.faults, self.nq = faults, nq
        self.reset()

    def reset(self) -> None:
        """A new run: the same random stream and ripple phases."""
        rng = np.random.default_rng([self.faults.seed, 1])
        self._phase = rng.uniform(0.0, 2.0 * math.pi, self.nq)
        self._rng = np.random.default_rng([self.faults.seed, 2])
        self.work = 0.0  #: work of the disturbance on the arm so far, J

    def apply(self, tau: np.ndarray, q: np.ndarray, tau_limit: np.ndarray) -> np.ndarray:
        """Add the disturbance to ``tau`` in place (kept within ``tau_limit``); returns what was added."""
        f = self.faults
        d = np.zeros(self.nq)
        if f.torque_noise_Nm:
            d += self._rng.normal(0.0, f.torque_noise_Nm, self.nq)
        if f.ripple_Nm:
            d += f.ripple_Nm * np.sin(2.0 * math.pi * q / f.ripple_period_rad + self._phase)
        before = tau.copy()
        np.clip(tau + d, -tau_limit, tau_limit, out=tau)
        return tau - before


__all__ = [
    "FAULT_NAMES",
    "LOWPASS_MAX_CUTOFF_HZ",
    "FaultSpecError",
    "Faults",
    "ModelErrors",
    "PlantFaults",
    "TorqueDisturbance",
    "lowpass_gain",
    "parse_faults",
]
