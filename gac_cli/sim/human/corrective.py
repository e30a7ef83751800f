"""The corrective operator: a person who corrects what they see, pushes through resistance, searches when unsure, and gives up.

The same person as :class:`~gac_cli.sim.human.compliant.CompliantOperator`
-- the same subject parameters, the same tremor and perception streams, the
same minimum-jerk plan along the perceived path with its waiting rule, the
same hand spring on the tool's present state -- with four behaviours from the
motor-control, manual-control and perception literature added
(``docs/operator.md``, "The corrective operator"):

1. **voluntary correction** (:mod:`~gac_cli.sim.human.correction`): the hand's
   equilibrium point drifts at ``crossover_rad_s`` times the visible error
   seen ``reaction_delay_s`` late (McRuer's crossover model on a gain-like
   element), with anti-windup at the person's maximal push force and torque;
2. **intermittent re-planning** (:mod:`~gac_cli.sim.human.replan`): every
   ``replan_interval_s`` the person looks again -- the orientation is
   re-estimated with its uncertainty (times the task's ``rotation_weight``)
   -- and starts a minimum-jerk sub-movement of the aim, executed with
   signal-dependent motor noise;
3. **visual-haptic cue integration** (:mod:`~gac_cli.sim.human.cues`): a
   sustained force across the path moves the believed target toward where
   the hand is held, by the maximum-likelihood weight of touch against
   vision, and the correction pushing against it is relaxed by as much;
4. **done, and giving up** (:mod:`~gac_cli.sim.human.giveup`): once the
   plan has ended and the tool is, as the person sees it, within their own
   perceptual threshold of the goal, they hold still (no corrections) and
   after one look say so (:attr:`~CorrectiveOperator.declared_done`); while
   they still believe they are away, after ``abandon_after_s`` without
   progress along their plan they let go and
   :attr:`~CorrectiveOperator.abandoned` becomes true (the run ends as
   ``abandoned``, with :attr:`~CorrectiveOperator.abandon_reason`). A rigid
   contact with the environment (:meth:`~CorrectiveOperator.sense_contact`)
   is not taken for a guide: it does not move the belief.

One call of :meth:`CorrectiveOperator.wrench` is the person's cycle:
re-plan when due -> delayed perception verdict -> voluntary progress ->
reference pose (the perceived path moved by the aim) -> visible error ->
correction of the equilibrium point (none while done) -> motor noise and
tremor -> impedance, saturated at the maximal force and torque -> progress
along the plan, done or not.

Reproducibility: the streams are children of ``SeedSequence(params.seed)``:
tremor and perception offsets as in the compliant model (the same person
perceives the same offsets), re-planning noise, traits
(:mod:`~gac_cli.sim.human.traits`). Re-plans happen at fixed intervals and
draw the same number of normals each, so the k-th re-plan of a run gets the
k-th draw whichever controller runs.

Units: SI (m, rad, s, N, Nm); vectors in the world frame; velocity ``[v; omega]``
with the world-frame angular velocity; quaternions ``[w, x, y, z]``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from gac_cli.pose import Pose
from gac_cli.sim.human.base import ReferencePath
from gac_cli.sim.human.correction import Error, LoadFeel, VisualCorrection, expected_lag_removed
from gac_cli.sim.human.cues import Interval, VisualHapticBelief, across
from gac_cli.sim.human.giveup import Judgement, ProgressWatch, angle_between
from gac_cli.sim.human.hand import HandImpedance, Wrench
from gac_cli.sim.human.perception import PerceivedPath, Travel, offset_weight
from gac_cli.sim.human.plan import (
    WAIT_LEVER_M,
    DelayedVerdict,
    PlannedSegments,
    VoluntaryProgress,
    minimum_jerk,
    planned_duration,
)
from gac_cli.sim.human.population import SubjectParams
from gac_cli.sim.human.replan import SubMovement, amplitude, fresh_orientation, lateral_noise, steering_speed
from gac_cli.sim.human.rotations import Array, Quat, Vec3, exp_rotvec, qmul, rotvec_between
from gac_cli.sim.human.traits import (
    DONE_EXIT_FACTOR,
    DONE_Z,
    FEEL_MIN_RATE_RAD_S,
    FEEL_MIN_SPEED_M_S,
    FORCE_DETECT_N,
    HOLD_MOTION_M,
    HOLD_MOTION_RAD,
    LAG_CAP_S,
    ORIENTATION_DISCRIMINATION_RAD,
    PROGRESS_CHECK_S,
    PROGRESS_LEVER_M,
    PROGRESS_MARGIN_M,
    STEERING_Z,
    STREAM_OFFSETS,
    STREAM_REPLAN,
    STREAM_TREMOR,
    TORQUE_DETECT_NM,
    CorrectiveTraits,
    corrective_traits,
    cue_weight,
)
from gac_cli.sim.human.tremor import ResonantTremor
from gac_cli.sim.human.viewing import DisplayDelay, ScreenViewing, apply

__all__ = ["CorrectiveOperator"]

NO_TRAVEL: Travel = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # a target given from outside: no direction of travel
NO_ERROR: Error = (0.0,) * 6  # what a person who believes they are done corrects (a dead zone)
SLOW_CALLS = 10  # the aim and the motor noise (sub-movements of hundreds of ms) are sampled every 10 calls
#: the weight of the perception offset at the goal, offset_weight(1.0) (a constant: each look would cost 8 us in numpy)
FADE_AT_GOAL = float(offset_weight(1.0))


def lags(e: Error, travel: Travel, wait_p: float, wait_r: float) -> bool:
    """Whether the visible error ``e`` (reference (-) tool) says the tool lags along the directions of travel.

    The test of :func:`gac_cli.sim.human.plan.lags_behind`, from an error already formed: the position lag
    projected on the direction of travel exceeds ``wait_p``, or the rotation lag on the axis exceeds ``wait_r``.
    """
    (tx, ty, tz), (ax, ay, az) = travel
    return e[0] * tx + e[1] * ty + e[2] * tz > wait_p or e[3] * ax + e[4] * ay + e[5] * az > wait_r


class CorrectiveOperator(PlannedSegments):
    """A person's hand on the tool: ``wrench(t, tool, tool_velocity)`` every ``dt`` [s].

    Implements :class:`gac_cli.sim.human.base.Operator`; knows nothing of the
    controller. ``traits`` defaults to the subject's own
    (:func:`~gac_cli.sim.human.traits.corrective_traits`); tests may pass
    others. ``wrench`` must be called every ``dt``: the delays are counted in
    calls.
    """

    def __init__(self, params: SubjectParams, dt: float = 1e-3, traits: CorrectiveTraits | None = None) -> None:
        if not dt > 0:
            raise ValueError("dt must be > 0")
        self.params = params
        self.traits = corrective_traits(params) if traits is None else traits
        self.dt = float(dt)
        tr = self.traits
        streams = np.random.SeedSequence(params.seed).spawn(STREAM_REPLAN + 1)
        self._rng_offset = np.random.default_rng(streams[STREAM_OFFSETS])
        self._rng_replan = np.random.default_rng(streams[STREAM_REPLAN])
        self._tremor = ResonantTremor(
            params.tremor_rms_m, params.tremor_freq_hz, self.dt, np.random.default_rng(streams[STREAM_TREMOR])
        )
        self._arm = HandImpedance(
            params.stiffness_t, params.damping_t, params.stiffness_r, params.damping_r, tr.force_max_N, tr.torque_max_Nm
        )
        delay = max(0, int(round(params.reaction_delay_s / self.dt)))
        # the lag verdict is formed at the end of a call from its visible error, so it is one call old already
        self._verdicts = DelayedVerdict(max(0, delay - 1))
        self._correction = VisualCorrection(
            tr.crossover_rad_s,
            delay,
            self.dt,
            tr.force_max_N / params.stiffness_t,
            tr.torque_max_Nm / params.stiffness_r,
        )
        self._feel = LoadFeel(
            params.damping_t / params.stiffness_t,
            params.damping_r / params.stiffness_r,
            LAG_CAP_S,
            FEEL_MIN_SPEED_M_S,
            FEEL_MIN_RATE_RAD_S,
        )
        self._belief = VisualHapticBelief()
        self._interval = Interval()  # what the hand felt and the eyes saw since the last re-plan
        self._aim = SubMovement()  # the believed target's offset from the perceived path (the reference)
        self._noise = SubMovement()  # the motor noise of the current sub-movement (in the equilibrium point)
        self._watch = ProgressWatch(
            tr.abandon_after_s, PROGRESS_MARGIN_M, PROGRESS_LEVER_M, PROGRESS_CHECK_S, exit_factor=DONE_EXIT_FACTOR
        )
        self._touching = False  # the tool touches an object of the environment (told by sense_contact)
        self._touched = False  # ... at some call of the current re-plan interval
        self.done_at: list[float | None] = []  #: per segment, when the person first believed they were done
        self._wait_p = params.wait_distance_m
        self._wait_r = params.wait_distance_m / WAIT_LEVER_M

        self._seg = -1
        self._last_t = 0.0  # the time of the last call of wrench()
        self._rotation_weight = 1.0
        self._path: PerceivedPath | None = None
        self._plan: VoluntaryProgress | None = None
        self._ref: tuple[Vec3, Quat, Travel] | None = None  # the reference (intended pose) of the last call
        self._hand: tuple[Vec3, Quat] | None = None  # the hand's equilibrium with tremor at the last call
        self._next_replan = math.inf
        self._interval_start: tuple[Vec3, Quat] | None = None  # the tool when the current interval began
        self._guess: Vec3 = (0.0, 0.0, 0.0)  # the current orientation guess (its error), held once the plan ends
        self._next_adapt = 0.0  # next re-estimate of the tool's lag when tracking a target from outside
        self._tick = 0  # calls so far (the slow loop samples every SLOW_CALLS of them)
        # the slow signals, refreshed every SLOW_CALLS calls: the aim (position, orientation as a quaternion),
        # the motor noise, and the equilibrium's rotation exp(c_r + n_r) for the correction it was built from
        self._slow_left = 0
        self._aim_p: Vec3 = (0.0, 0.0, 0.0)
        self._aim_q: Quat = (1.0, 0.0, 0.0, 0.0)
        self._noise_now: tuple[float, ...] = (0.0,) * 6
        self._eq_for: Vec3 | None = None
        self._cn_for: Vec3 | None = None
        self._eq_q: Quat = (1.0, 0.0, 0.0, 0.0)
        self._cn: Error = (0.0,) * 6  # c + n: the equilibrium's offset from the reference
        self._lagging = False
        self._e: Error = (0.0,) * 6  # the error to the tool of the last call
        self._e_seen: Error = self._e  # ... and to the tool as seen (on a screen: as the display shows it)
        self._viewing: ScreenViewing | None = None  # direct viewing (set_viewing: a screen)
        self._display: DisplayDelay | None = None
        self.replans = 0  #: re-plans so far in the run
        self.held = (False, False)  #: whether the last re-plan found the hand held (position, orientation)

    def set_viewing(self, viewing: ScreenViewing | None) -> None:
        """See the task on a screen through a camera (``docs/viewing.md``); None: directly, the default.

        A property of the task (its ``viewing:``), the same for every
        controller; call before the first segment. The perception offsets and
        the visual uncertainties (of the cue weights, the re-estimated
        orientation, the threshold of being done) are then set per camera axis,
        the tool is seen ``latency_s`` late, and the corrections are turned by
        the hand-picture mapping.
        """
        self._viewing = viewing
        self._display = None if viewing is None else viewing.delay(self.dt)

    # -------------------------------------------------------------- planning

    def start_segment(
        self, t: float, path: ReferencePath, tool: Pose, *, rotation_weight: float = 1.0, width: float | None = None
    ) -> None:
        """Begin a phase at time ``t``: perceive ``path``, plan a minimum-jerk progression, re-plan at once.

        ``rotation_weight`` (>= 0) says how hard the phase's rotation is to
        imagine: it scales the orientation perception error (as in the
        compliant model) and the uncertainty of every re-estimate. ``width``
        [m], if given, is the width of a tunnel the person steers through: the
        speed is then at most :func:`~gac_cli.sim.human.replan.steering_speed`.
        """
        if not (rotation_weight >= 0 and math.isfinite(rotation_weight)):
            raise ValueError("rotation_weight must be finite and >= 0")
        if width is not None and not (width > 0 and math.isfinite(width)):
            raise ValueError("width must be finite and > 0 (or None: no tunnel)")
        p, tr, view = self.params, self.traits, self._viewing
        self._rotation_weight = float(rotation_weight)
        maps = None if view is None else (view.position_map, view.rotation_map)
        self._path = PerceivedPath(
            path, tool, self._rng_offset, p.offset_pos_m, p.offset_rot_rad * rotation_weight, maps=maps
        )
        speed = p.speed_m_s
        if width is not None:
            speed = min(speed, steering_speed(width, tr.motor_noise_fraction, tr.replan_interval_s, STEERING_Z))
        self._plan = VoluntaryProgress(planned_duration(self._path.lengths, speed, p.angular_speed_rad_s), float(t))
        self._seg += 1
        self._correction.reset()
        self._feel.reset()
        self._belief.reset()
        self._interval.take()  # what was felt in the last phase is not evidence about this one
        self._aim.reset()
        self._guess = (0.0, 0.0, 0.0)
        self._noise.reset()
        self._ref = self._path.at(0.0)
        self._lagging = False  # the lag verdict formed at the last call
        self._slow_left = 0  # calls until the slow signals (aim, motor noise) are refreshed
        self._next_replan = float(t)
        self._interval_start = None
        self._touched = False
        self._watch.restart(float(t))
        # the person's perceptual threshold at the goal: DONE_Z of their own visual uncertainty there, in angle
        # no finer than vision resolves
        # (on a screen: across the line of sight here, along the error's direction at every look)
        fade = FADE_AT_GOAL
        sd_p, sd_o = tr.visual_sd_m * fade, tr.orientation_sd_rad * rotation_weight * fade
        if view is not None:
            sd_p, sd_o = view.position_sd(sd_p, (0.0, 0.0, 0.0)), view.rotation_sd(sd_o, (0.0, 0.0, 0.0))
        angle = max(DONE_Z * sd_o, ORIENTATION_DISCRIMINATION_RAD)
        self._watch.threshold = (DONE_Z * sd_p, angle)
        self.done_at.append(None)

    def perception_offset(self, u: float) -> tuple[Array, Array]:
        """(position offset [m], rotation-vector offset [rad]) of the current segment's perceived path at ``u``."""
        return self._segment_path().offset(u)

    def perceived(self, u: float) -> Pose:
        """The perceived path of the current segment at ``u`` (before any belief correction)."""
        p, q, _ = self._segment_path().at(min(max(float(u), 0.0), 1.0))
        return Pose(np.array(p), np.array(q))

    def sense_contact(self, touching: bool) -> None:
        """Whether the tool touches an object of the environment now (the person sees it and feels it stop).

        A rigid contact that stops the hand is not a guide: while the tool
        touches the environment, what the hand feels is no evidence of where
        the goal lies, and the belief is not moved (docs/operator.md, "A wall
        is not a guide"). Call before :meth:`wrench`; an operator never told
        treats every force as guidance (the model before this distinction).
        """
        self._touching = bool(touching)
        self._touched = self._touched or self._touching

    # -------------------------------------------------------------- per call

    def wrench(self, t: float, tool: Pose, tool_velocity: ArrayLike) -> Array:
        """6-vector ``[f; m]`` [N, Nm] the hand applies at the tool point, world frame (zero once abandoned)."""
        path, plan, ref = self._path, self._plan, self._ref
        if path is None or plan is None or ref is None:
            raise RuntimeError("CorrectiveOperator: call start_segment() before wrench()")
        if self._watch.abandoned:
            return np.zeros(6)  # the person has let go
        t = self._last_t = float(t)
        p, q, v = _floats(tool, tool_velocity)
        # what the person sees of the tool: itself, or on a screen the display's picture of it
        sp, sq = (p, q) if self._display is None else self._display.seen(p, q)

        # 1. re-plan when due: what the hand felt updates the belief, the orientation is re-estimated,
        #    a new sub-movement starts
        if t >= self._next_replan:
            self._replan(t, p, q)
            self._touched = self._touching
        if self._slow_left <= 0:
            self._refresh_slow(t)
        self._slow_left -= 1
        # 2. delayed perception: act on the verdict -- does the tool lag the reference along the direction of
        #    travel? -- made reaction_delay_s ago (each call's verdict is formed from its visible error, step 5)
        lagging = self._verdicts.deliver(self._lagging, self._seg)
        # 3. voluntary progress: the planned time stops while the tool is seen to lag
        u = plan.step(t, lagging)
        # 4. reference: the perceived path at u, moved by the aim (the belief's offset, as a sub-movement)
        path_p, path_q, travel = path.at(u)
        a_p = self._aim_p
        ref_p = (path_p[0] + a_p[0], path_p[1] + a_p[1], path_p[2] + a_p[2])
        ref_q = qmul(self._aim_q, path_q)
        self._ref = ref_p, ref_q, travel
        # 5-8. visible error, correction, motor noise and tremor, impedance
        # (the lag the person expects, and tolerates, is that of a tool following a moving plan: not while they
        # wait for it, nor once the plan has ended)
        moving = u < 1.0 and not plan.waiting
        if self._display is None:
            w = self._hand_cycle(t, ref_p, ref_q, travel if moving else NO_TRAVEL, p, q, v)
        else:
            w = self._hand_cycle(t, ref_p, ref_q, travel if moving else NO_TRAVEL, p, q, v, sp, sq)
        self._lagging = lags(self._e_seen, travel, self._wait_p, self._wait_r)
        # 9. progress toward the goal, as the person sees it
        if self._watch.due(t):
            self._judge_progress(t, sp, sq)
        return np.array(w)

    def track(self, t: float, target: Pose, tool: Pose, tool_velocity: ArrayLike, *, seen: Pose | None = None) -> Array:
        """The hand's wrench toward a ``target`` given from outside (a display target), with no plan and no re-plans.

        The voluntary loop (with its adaptation to the tool's lag, every
        ``replan_interval_s``), the tremor and the mechanics of :meth:`wrench`
        alone: what a compensatory tracking task measures. ``seen``, if given,
        is the pose the person sees instead of the tool's (a display that shows
        the tool displaced: a compensatory display); the hand still holds the
        tool. Call every ``dt``.
        """
        t = float(t)
        if t >= self._next_adapt:
            felt = self._interval.take()
            self._correction.adapt(*self._feel.update(*((felt.deflection, felt.velocity) if felt else (None, None))))
            self._next_adapt = t + self.traits.replan_interval_s
        p, q, v = _floats(tool, tool_velocity)
        tp, tq = _floats(target, (0.0,) * 6)[:2]
        sp, sq = (p, q) if seen is None else _floats(seen, (0.0,) * 6)[:2]
        return np.array(self._hand_cycle(t, tp, tq, NO_TRAVEL, p, q, v, sp, sq))

    def _hand_cycle(
        self,
        t: float,
        ref_p: Vec3,
        ref_q: Quat,
        travel: Travel,
        p: Vec3,
        q: Quat,
        v: Wrench,
        seen_p: Vec3 | None = None,
        seen_q: Quat | None = None,
    ) -> tuple:
        """Visible error -> correction of the equilibrium point -> motor noise, tremor -> saturated impedance.

        ``seen_p``, ``seen_q``: where the person sees the tool, if not where it is (a compensatory display).
        """
        # 5. the visible error, reference (-) tool, formed now and acted on reaction_delay_s later; along the
        #    direction of travel only a lag beyond the one the person tolerates (wait_distance_m) is an error
        er = rotvec_between(ref_q, q)
        e: Error = (ref_p[0] - p[0], ref_p[1] - p[1], ref_p[2] - p[2], er[0], er[1], er[2])  # to the tool
        if seen_p is not None and seen_q is not None:  # to where the tool is seen
            es = rotvec_between(ref_q, seen_q)
            e_seen: Error = (ref_p[0] - seen_p[0], ref_p[1] - seen_p[1], ref_p[2] - seen_p[2], es[0], es[1], es[2])
        else:
            e_seen = e
        # 6. the equilibrium point drifts at crossover_rad_s (lowered for a sluggish tool) times the delayed
        #    error, sampled every 10 ms (a slow loop); anti-windup at F_max, T_max at every call
        corr = self._correction
        if self._tick % SLOW_CALLS == 0:
            meant = NO_ERROR if self._watch.done else expected_lag_removed(e_seen, travel, self._wait_p, self._wait_r)
            if self._viewing is not None:  # the hand-picture mapping turns the correction the hand makes
                meant = self._viewing.map_error(meant)  # type: ignore[assignment]
            corr.sample(meant)
        c_p, c_r = corr.clamp(e)
        self._e, self._e_seen = e, e_seen
        # 7. the sub-movement's motor noise and the tremor displace the equilibrium point; the hand's
        #    deflection from the tool tells how sluggish the tool is
        n = self._noise_now
        self._tick += 1
        (tx, ty, tz), tremor_q = self._tremor.at(t)
        hand_p = (ref_p[0] + c_p[0] + n[0] + tx, ref_p[1] + c_p[1] + n[1] + ty, ref_p[2] + c_p[2] + n[2] + tz)
        if c_r is not self._eq_for or c_p is not self._cn_for:  # c changes every UPDATE_CALLS calls (and when clamped)
            self._eq_q = exp_rotvec((c_r[0] + n[3], c_r[1] + n[4], c_r[2] + n[5]))
            self._cn = (c_p[0] + n[0], c_p[1] + n[1], c_p[2] + n[2], c_r[0] + n[3], c_r[1] + n[4], c_r[2] + n[5])
            self._eq_for, self._cn_for = c_r, c_p
        hand_q = qmul(tremor_q, qmul(self._eq_q, ref_q))
        self._hand = hand_p, hand_q
        # 8. the arm's spring-damper on the tool's present state, saturated at the maximal force and torque
        w = self._arm.wrench(hand_p, hand_q, p, q, v)
        if self._tick % SLOW_CALLS == 1:  # what was felt and seen, every 10 ms (the deflection is e + cn)
            self._interval.add(w, e_seen, e, self._cn, v)
        return w

    def _refresh_slow(self, t: float) -> None:
        """The aim and the motor noise at ``t``: they move over a sub-movement (hundreds of ms), sampled every 10 ms."""
        a = self._aim.at(t)
        self._aim_p = a[0], a[1], a[2]
        self._aim_q = exp_rotvec(a[3:])
        self._noise_now = self._noise.at(t)
        self._eq_for = self._cn_for = None
        self._slow_left = SLOW_CALLS

    # ------------------------------------------------------------ re-plans

    def _replan(self, t: float, tool_p: Vec3, tool_q: Quat) -> None:
        """Belief from what the hand felt; re-estimated orientation; a new sub-movement of the aim with its noise."""
        path, plan = self._segment_path(), self._plan
        assert plan is not None
        tr = self.traits
        # how sluggish the tool felt in the last interval (the lag the correction's lead compensates)
        felt = self._interval.take()
        self._correction.adapt(*self._feel.update(*((felt.deflection, felt.velocity) if felt else (None, None))))
        start, self._interval_start = self._interval_start, (tool_p, tool_q)
        u = plan.u
        path_p, path_q, travel = path.at(u)
        fade = float(offset_weight(u))
        sd_o = tr.orientation_sd_rad * self._rotation_weight * fade
        view = self._viewing
        if view is None:
            w_p = cue_weight(tr.visual_sd_m * fade, tr.proprio_sd_m)
            w_r = cue_weight(sd_o, tr.orientation_proprio_sd_rad)
        else:  # on a screen, vision's uncertainty in the direction of the discrepancy seen (per camera axis)
            seen = felt.error_seen.mean(axis=0).tolist() if felt is not None else [0.0] * 6
            w_p = cue_weight(view.position_sd(tr.visual_sd_m * fade, across(seen[:3], travel[0])), tr.proprio_sd_m)
            w_r = cue_weight(view.rotation_sd(sd_o, across(seen[3:], travel[1])), tr.orientation_proprio_sd_rad)
        # cue integration: a sustained force across the path moves the belief toward where the hand is held,
        # and the correction that pushed against it is relaxed by as much
        held_p = held_r = False
        if self._touched:  # held by a wall, not by a guide: no evidence of the goal (sense_contact)
            self._belief.interrupt()
        elif felt is not None and start is not None:
            mean_wrench, mean_error = felt.wrench.mean(axis=0), felt.error_seen.mean(axis=0)
            moved = (*(tool_p[i] - start[0][i] for i in range(3)), *rotvec_between(tool_q, start[1]))
            held_p, held_r = self._belief.update(
                mean_wrench.tolist(),
                (-mean_error).tolist(),
                moved,
                travel,
                (w_p, w_r),
                (FORCE_DETECT_N, TORQUE_DETECT_NM, HOLD_MOTION_M, HOLD_MOTION_RAD),
            )
            if held_p or held_r:
                self._correction.relax_across(
                    travel[0], 1.0 - w_p if held_p else 1.0, travel[1], 1.0 - w_r if held_r else 1.0
                )
        self.held = (held_p, held_r)
        # the orientation re-estimated with its uncertainty; what the hand feels keeps 1 - w_r of the new guess.
        # Once the plan has reached its end the person holds their last guess (they look at the result, they
        # no longer aim anew); the draw is made all the same, so the k-th re-plan always gets the k-th draw
        draw = fresh_orientation(self._rng_replan, sd_o)
        if view is not None:  # the same draw, per camera axis
            draw = apply(view.rotation_map, draw)
        if plan.u < 1.0:
            keep = 1.0 - w_r if held_r else 1.0
            self._guess = keep * draw[0], keep * draw[1], keep * draw[2]
        r_p, r_r, g = self._belief.r_p, self._belief.r_r, self._guess
        self._aim.retarget(t, (*r_p, r_r[0] + g[0], r_r[1] + g[1], r_r[2] + g[2]), tr.replan_interval_s)
        # the new sub-movement's motor noise: lateral scatter k x its amplitude (what the plan covers next)
        u_next = minimum_jerk(min(1.0, (plan.tau + tr.replan_interval_s) / plan.duration))
        next_p, next_q, _ = path.at(u_next)
        k = tr.motor_noise_fraction
        noise_p = lateral_noise(self._rng_replan, k * amplitude(path_p, next_p), travel[0])
        turn = rotvec_between(next_q, path_q)
        noise_r = lateral_noise(self._rng_replan, k * math.sqrt(sum(x * x for x in turn)), travel[1])
        self._noise.retarget(t, (*noise_p, *noise_r), tr.replan_interval_s)
        self._next_replan = t + tr.replan_interval_s
        self._slow_left = 0  # the new sub-movement starts now
        self.replans += 1

    def _judge_progress(self, t: float, p: Vec3, q: Quat) -> None:
        """Where the person believes they are on their plan: the distance to go, and whether they are done.

        Distance to go (:mod:`~gac_cli.sim.human.giveup`): from the tool to the
        plan's place at ``u`` (the perceived path there, moved by the belief
        -- not by the re-estimation noise of the aim, which would read as
        progress whenever a fresh guess happens to lie nearer), plus the
        perceived path still ahead of ``u``. Done: the error to the pose they
        aim at now (the reference of this call).
        """
        plan, path, ref = self._plan, self._path, self._ref
        assert plan is not None and path is not None and ref is not None
        path_p, path_q, _ = path.at(plan.u)
        r_p, r_r = self._belief.r_p, self._belief.r_r
        place_p = (path_p[0] + r_p[0], path_p[1] + r_p[1], path_p[2] + r_p[2])
        place_q = qmul(exp_rotvec(r_r), path_q)
        ahead_p, ahead_r = path.remaining(plan.u)
        lever = self._watch.lever_m
        to_go = math.dist(p, place_p) + ahead_p + lever * (angle_between(q, place_q) + ahead_r)
        ref_p, ref_q, _ = ref
        error_m, error_rad = math.dist(p, ref_p), angle_between(q, ref_q)
        view = self._viewing
        if view is not None:  # on a screen the threshold depends on the error's direction (per camera axis)
            tr, fade = self.traits, FADE_AT_GOAL
            d_p = (ref_p[0] - p[0], ref_p[1] - p[1], ref_p[2] - p[2])
            sd_p = view.position_sd(tr.visual_sd_m * fade, d_p)
            sd_o = view.rotation_sd(tr.orientation_sd_rad * self._rotation_weight * fade, rotvec_between(ref_q, q))
            self._watch.threshold = (DONE_Z * sd_p, max(DONE_Z * sd_o, ORIENTATION_DISCRIMINATION_RAD))
        self._watch.judge(Judgement(t, to_go, error_m, error_rad, plan.u >= 1.0))
        if self._watch.done and self.done_at[-1] is None:
            self.done_at[-1] = t

    # ------------------------------------------------------------ properties

    @property
    def abandoned(self) -> bool:
        """The person has given up (and lets go of the tool)."""
        return self._watch.abandoned

    @property
    def last_progress_s(self) -> float:
        """When the person last saw progress along their plan (or the segment began, or they were done) [s]."""
        return self._watch.last_progress_s

    @property
    def abandon_reason(self) -> str | None:
        """Why the person gave up, in words (None if they have not)."""
        return self._watch.reason

    @property
    def done(self) -> bool:
        """The person believes the tool is at the goal of the segment (within their perceptual threshold)."""
        return self._watch.done

    @property
    def declared_done(self) -> bool:
        """The person says they are done: they have believed so for one of their looks (``replan_interval_s``)."""
        since = self._watch.done_since
        return since is not None and self._watch.done and self._last_t - since >= self.traits.replan_interval_s

    @property
    def done_threshold(self) -> tuple[float, float]:
        """The person's perceptual threshold at the current segment's goal: (position [m], angle [rad])."""
        return self._watch.threshold

    @property
    def intended(self) -> Pose | None:
        """The reference of the last call: the believed target on the plan (perceived path moved by the aim)."""
        return None if self._ref is None else Pose(np.array(self._ref[0]), np.array(self._ref[1]))

    @property
    def believed_offset(self) -> tuple[Array, Array]:
        """The belief's correction of what the person sees: (position [m], rotation vector [rad])."""
        return np.array(self._belief.r_p), np.array(self._belief.r_r)

    @property
    def correction(self) -> tuple[Array, Array]:
        """The voluntary correction of the equilibrium point: (position [m], rotation vector [rad])."""
        return np.array(self._correction.c_p), np.array(self._correction.c_r)

    @property
    def hand(self) -> Pose | None:
        """The hand's equilibrium point with tremor at the last call (the spring's anchor)."""
        return None if self._hand is None else Pose(np.array(self._hand[0]), np.array(self._hand[1]))

    # ------------------------------------------------------------- internals

    def _segment_path(self) -> PerceivedPath:
        if self._path is None:
            raise RuntimeError("CorrectiveOperator: call start_segment() before perceived()/perception_offset()")
        return self._path


def _floats(tool: Pose, velocity: ArrayLike) -> tuple[Vec3, Quat, Wrench]:
    """The tool's pose and velocity as Python floats (rotations.py says why floats)."""
    try:
        return tool.p.tolist(), tool.Q.tolist(), velocity.tolist()  # type: ignore[union-attr]
    except AttributeError:  # plain sequences instead of numpy arrays
        p = tuple(float(c) for c in tool.p)
        q = tuple(float(c) for c in tool.Q)
        return p, q, tuple(float(c) for c in np.asarray(velocity, float))  # type: ignore[return-value]
