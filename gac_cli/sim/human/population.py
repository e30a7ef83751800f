"""Who the simulated people are: the subject parameters, their literature ranges, the population.

The experiments of the paper (Section VI) had two groups of 17 people. The
ranges below were fixed from the literature before any controller comparison
was run, never from results; ``docs/operator.md`` gives the sources and the
reasoning, and ``tests/test_operator.py::test_ranges_frozen`` pins the numbers.

Reproducibility: ``sample_population(n, seed)`` draws subject ``i`` from
``SeedSequence(seed, spawn_key=(i,))``, so subject ``i`` is the same for every
``n > i``. One child of that sequence draws the parameters (in the order of
``PARAM_RANGES``), the other gives the subject's own ``seed``, from which its
tremor and perception streams come.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class ParamRange:
    """Where one subject parameter is drawn from, and why."""

    low: float
    high: float
    dist: str  # "uniform" or "loguniform" (uniform in log, geometric mean sqrt(low*high))
    unit: str
    source: str

    def draw(self, rng: np.random.Generator) -> float:
        """One value from this range (one draw of ``rng``)."""
        if self.dist == "uniform":
            return float(rng.uniform(self.low, self.high))
        if self.dist == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        raise ValueError(f"unknown distribution {self.dist!r}")


#: The population: fixed from the literature before any controller comparison.
#: ``tests/test_operator.py::test_ranges_frozen`` pins these numbers, so that a
#: change is a visible, deliberate edit (with docs/operator.md), never a quiet
#: retune after looking at results. Drawn in this order.
PARAM_RANGES: dict[str, ParamRange] = {
    "stiffness_t": ParamRange(
        275.0,
        1100.0,
        "loguniform",
        "N/m",
        "hand endpoint stiffness ~550 N/m in admittance/impedance pHRI studies "
        "(Tsumugiwa et al. 2002; Ikeura & Inooka 1995), swept x0.5..x2",
    ),
    "damping_t": ParamRange(20.0, 25.0, "uniform", "Ns/m", "hand endpoint damping 20-25 Ns/m (same studies)"),
    "stiffness_r": ParamRange(
        1.5,
        6.0,
        "loguniform",
        "Nm/rad",
        "'a few Nm/rad' at the wrist/grip (active wrist stiffness, e.g. Formica et al. 2012 "
        "report passive values ~1 Nm/rad that rise with co-contraction); x0.5..x2 around 3",
    ),
    "damping_r": ParamRange(
        0.05,
        0.2,
        "loguniform",
        "Nms/rad",
        "judgement: B_r/K_r spans the same ~0.02-0.1 s time constant as B_t/K_t",
    ),
    "force_limit": ParamRange(
        20.0, 40.0, "uniform", "N", "comfortable hand-guiding force: tens of N (design notes s.5)"
    ),
    "torque_limit": ParamRange(
        1.0,
        3.0,
        "uniform",
        "Nm",
        "comfortable grip torque: ~10-30 % of maximal voluntary wrist torques (~5-20 Nm)",
    ),
    "tremor_rms_m": ParamRange(
        20e-6,
        120e-6,
        "loguniform",
        "m",
        "postural hand tremor 0.0015-0.035 g peak, modal 0.01 g, modal ~7 Hz (normative study, "
        "Arch Neurol 1982;39:358): A/(2 pi f)^2 = ~3-125 um RMS at 7-10 Hz, modal ~18-36 um; "
        "finger ~30 um at rest, x4-5 with the arm held out (Growdon et al. 2000); per axis",
    ),
    "tremor_freq_hz": ParamRange(
        7.0,
        11.0,
        "uniform",
        "Hz",
        "spectral peak 6-12 Hz (Elble & Koller 1990; Lakie et al. 2015), kept inside the band",
    ),
    "reaction_delay_s": ParamRange(0.15, 0.20, "uniform", "s", "visuomotor reaction time 0.15-0.2 s"),
    "speed_m_s": ParamRange(
        0.04,
        0.12,
        "loguniform",
        "m/s",
        "judgement: accuracy-constrained path following (steering regime, Accot & Zhai 1997) "
        "while moving an arm of several kg: an order of magnitude below free reaching "
        "(~0.3-0.6 m/s mean); NOT fitted to the paper's durations",
    ),
    "angular_speed_rad_s": ParamRange(
        0.25,
        0.75,
        "loguniform",
        "rad/s",
        "judgement, same scaling for careful wrist/forearm rotation (15-43 deg/s mean)",
    ),
    "offset_pos_m": ParamRange(
        0.003,
        0.020,
        "loguniform",
        "m",
        "position perception/localisation error mm to cm (visual depth and proprioceptive "
        "localisation errors ~1 cm, van Beers et al. 1999); peak of the segment",
    ),
    "offset_rot_rad": ParamRange(
        math.radians(3.0),
        math.radians(12.0),
        "loguniform",
        "rad",
        "orientation is perceived and controlled poorly (Parsons 1995: people cannot "
        "mentally rotate about oblique axes; the paper's GC users could not 'imagine' the "
        "folding rotation): several degrees; peak of the segment",
    ),
    "wait_distance_m": ParamRange(
        0.010,
        0.030,
        "uniform",
        "m",
        "judgement: K_t * wait_distance spans ~3-33 N, i.e. the comfortable forces",
    ),
}


@dataclass(frozen=True)
class SubjectParams:
    """One simulated person. All SI; ranges and sources in ``PARAM_RANGES``."""

    index: int
    stiffness_t: float  # hand translational stiffness [N/m]
    damping_t: float  # hand translational damping [Ns/m]
    stiffness_r: float  # hand rotational stiffness [Nm/rad]
    damping_r: float  # hand rotational damping [Nms/rad]
    force_limit: float  # largest force norm the person applies [N]
    torque_limit: float  # largest torque norm [Nm]
    tremor_rms_m: float  # tremor of the hand target, RMS per axis [m]
    tremor_freq_hz: float  # tremor resonance [Hz]
    reaction_delay_s: float  # visual feedback delay [s]
    speed_m_s: float  # preferred mean speed along the path [m/s]
    angular_speed_rad_s: float  # preferred mean angular speed [rad/s]
    offset_pos_m: float  # peak position perception error of a segment [m]
    offset_rot_rad: float  # peak orientation perception error of a segment [rad]
    wait_distance_m: float  # along-track lag at which progress pauses [m]
    seed: int  # the subject's own random streams (tremor, offsets)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("index", "seed"):
                if int(v) != v or v < 0:
                    raise ValueError(f"{f.name} must be a non-negative integer, got {v!r}")
                continue
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"{f.name} must be finite and >= 0, got {v!r}")
        for name in (
            "stiffness_t",
            "stiffness_r",
            "speed_m_s",
            "angular_speed_rad_s",
            "wait_distance_m",
            "tremor_freq_hz",
        ):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0")


def _subject(index: int, seed: int) -> SubjectParams:
    ss = np.random.SeedSequence(seed, spawn_key=(index,))
    params_ss, own_ss = ss.spawn(2)
    rng = np.random.default_rng(params_ss)
    values = {name: r.draw(rng) for name, r in PARAM_RANGES.items()}
    own = own_ss.generate_state(2, np.uint32)
    return SubjectParams(index=index, seed=int(own[0]) << 32 | int(own[1]), **values)


def sample_population(n: int = 17, seed: int = 0) -> list[SubjectParams]:
    """``n`` subjects; subject ``i`` depends only on ``(seed, i)``."""
    if n < 0:
        raise ValueError("n must be >= 0")
    return [_subject(i, seed) for i in range(n)]


def default_subject() -> SubjectParams:
    """Subject 0 of the default population (seed 0)."""
    return _subject(0, 0)
