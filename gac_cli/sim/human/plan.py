"""The voluntary loop: a minimum-jerk plan along the perceived path that pauses while the tool is seen to lag.

Plan (Flash & Hogan 1985): the progress along the perceived path is
``u = 10 s^3 - 15 s^4 + 6 s^5``, ``s = tau / T``, with the duration
``T = max(L / speed, Theta / angular_speed, 0.5 s)`` (``L``, ``Theta``: the
perceived path's length and total rotation). ``tau`` is the *planned* time:
it advances with the clock except while the person waits.

Waiting uses the DELAYED perception. The person sees the tool
``reaction_delay_s`` late and compares it with its own hand target of that
same moment (an efference copy, delayed like the feedback, so a tool that
follows the hand never looks late). If the seen tool lags *along the
direction of travel* by more than ``wait_distance_m`` (in rotation: by more
than ``wait_distance_m / 0.1 m`` rad about the direction of rotation),
``tau`` stops. Only the along-track lag counts: a tool held *across* the path
(e.g. by a fixture pulling it to the true path) is not a reason to stop.

The comparison depends only on the moment it is about, so it is made when
that moment is now, and its verdict is delivered ``reaction_delay_s`` later:
a ring of one verdict per call (:class:`DelayedVerdict`) instead of a
history of poses.
"""

from __future__ import annotations

from collections.abc import Sequence

from gac_cli.sim.human.perception import PerceivedPath, Travel
from gac_cli.sim.human.rotations import Quat, Vec3, rotvec_between

MIN_DURATION_S = 0.5  # shortest planned movement (degenerate, zero-length segments)
WAIT_LEVER_M = 0.1  # rotational wait threshold = wait_distance_m / lever


def minimum_jerk(s: float) -> float:
    """Flash & Hogan (1985) normalised profile ``10 s^3 - 15 s^4 + 6 s^5``, clipped to [0, 1]."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def planned_duration(lengths: tuple[float, float], speed_m_s: float, angular_speed_rad_s: float) -> float:
    """``T = max(L / speed, Theta / angular_speed, MIN_DURATION_S)`` [s] for ``lengths = (L [m], Theta [rad])``."""
    length, rotation = lengths
    return max(length / speed_m_s, rotation / angular_speed_rad_s, MIN_DURATION_S)


def lags_behind(
    target: tuple[Vec3, Quat, Travel], tool_p: Sequence[float], tool_q: Sequence[float], wait_p: float, wait_r: float
) -> bool:
    """Whether the tool lags the hand target along its direction of travel.

    ``target`` is the hand target's pose and directions of travel (as
    :meth:`PerceivedPath.at <gac_cli.sim.human.perception.PerceivedPath.at>`
    gives them). True when the position lag projected on the direction of
    travel exceeds ``wait_p`` [m], or the rotation lag ``log(Q_target Q_tool^-1)``
    projected on the axis of the rotation exceeds ``wait_r`` [rad].
    """
    (hx, hy, hz), hq, ((tx, ty, tz), (ax, ay, az)) = target
    if (hx - tool_p[0]) * tx + (hy - tool_p[1]) * ty + (hz - tool_p[2]) * tz > wait_p:
        return True
    rx, ry, rz = rotvec_between(hq, tool_q)
    return rx * ax + ry * ay + rz * az > wait_r


class DelayedVerdict:
    """Verdicts delivered ``delay_calls`` calls after they were made, within a segment.

    ``deliver(verdict, segment)`` records this call's verdict and returns the
    one made ``delay_calls`` calls ago, or this call's own when that one is
    from an earlier segment (in a new segment there is nothing older to see).
    Before the first call the past is taken to be like the first call.
    """

    def __init__(self, delay_calls: int) -> None:
        if delay_calls < 0:
            raise ValueError("delay_calls must be >= 0")
        self._n = delay_calls + 1
        self._verdicts: list[bool] = []
        self._segments: list[int] = []
        self._i = 0  # the slot of the last recorded verdict

    def deliver(self, verdict: bool, segment: int) -> bool:
        """Record ``verdict`` made now in ``segment``; return the one to act on now."""
        if not self._verdicts:
            self._verdicts, self._segments = [verdict] * self._n, [segment] * self._n
        self._i = (self._i + 1) % self._n
        self._verdicts[self._i], self._segments[self._i] = verdict, segment
        oldest = (self._i + 1) % self._n  # written delay_calls calls ago
        return self._verdicts[oldest] if self._segments[oldest] == segment else verdict


class VoluntaryProgress:
    """Progress ``u`` of one segment's plan: minimum jerk in the planned time, which stops while waiting."""

    def __init__(self, duration: float, t0: float) -> None:
        self.duration = duration  #: planned duration T [s]
        self.tau = 0.0  #: planned time elapsed [s]
        self.u = 0.0  #: progress in [0, 1]
        self.waiting = False  #: whether the last step paused
        self._t_prev = t0

    def step(self, t: float, lagging: bool) -> float:
        """Advance to time ``t`` [s]; ``lagging``: the (delayed) verdict on the tool. Returns the new ``u``."""
        self.waiting = self.u < 1.0 and lagging
        if not self.waiting:
            self.tau += t - self._t_prev
        self._t_prev = t
        self.u = minimum_jerk(self.tau / self.duration)
        return self.u


class PlannedSegments:
    """What an operator that follows one :class:`VoluntaryProgress` plan per segment reports of it.

    The base of :class:`~gac_cli.sim.human.compliant.CompliantOperator` and
    :class:`~gac_cli.sim.human.corrective.CorrectiveOperator`: both keep the
    segment's index, its perceived path and its plan in these attributes.
    """

    _seg: int  #: index of the current segment, -1 before any
    _path: PerceivedPath | None  #: the current segment's perceived path
    _plan: VoluntaryProgress | None  #: and its progress

    @property
    def progress(self) -> float:
        """u in [0, 1] of the current segment."""
        return 0.0 if self._plan is None else self._plan.u

    @property
    def finished_plan(self) -> bool:
        """The plan has reached u = 1 (the true goal and settling are the simulator's to check)."""
        return self._plan is not None and self._plan.u >= 1.0

    @property
    def duration(self) -> float:
        """Planned duration T [s] of the current segment (without waiting)."""
        return 0.0 if self._plan is None else self._plan.duration

    @property
    def planned_time(self) -> float:
        """Planned time tau [s] elapsed in the segment (stops while waiting)."""
        return 0.0 if self._plan is None else self._plan.tau

    @property
    def waiting(self) -> bool:
        """Whether the last call paused progress."""
        return self._plan is not None and self._plan.waiting

    @property
    def segment(self) -> int:
        """Index of the current segment (0 for the first), -1 before any."""
        return self._seg

    @property
    def perceived_lengths(self) -> tuple[float, float]:
        """(length [m], total rotation [rad]) of the current perceived path."""
        return (0.0, 0.0) if self._path is None else self._path.lengths
