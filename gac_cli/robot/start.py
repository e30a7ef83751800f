"""A start configuration q0 for a task: joints that put the tool at x0 and keep a path reachable with the largest margin.

``gac q0`` (:mod:`gac_cli.app.q0`) hands this module the start pose x0 =
xd(sigma0) and the poses of the operator's plan, phase after phase; the
search knows nothing of tasks. It uses the inverse kinematics of
:mod:`gac_cli.robot.ik` (damped least squares with joint limits) in three
steps:

1. **seeds**: the given configurations (the file's q0, if any) and
   ``n_random`` configurations drawn uniformly inside the joint limits
   (seeded, so the answer is reproducible);
2. **start**: from every seed, IK to x0; the seeds that converge are the
   candidate starts (the LWR4+ has 7 joints for a 6-D pose, so they differ
   in the elbow's position on its self-motion circle and in the wrist and
   elbow branches);
3. **score**: each candidate follows the path as ``gac validate`` does
   (:func:`follow_path`: IK to every pose of a plan, each warm-started from
   the previous solution), and scores the smallest joint-limit margin met
   on the way; an unreachable path scores -inf. The best candidates are
   then moved along their self-motion (a step in the null space of the
   Jacobian, then IK back to x0) while the score improves.

The result maximises, over the candidates found, the smallest margin along
the whole path; it is a local search from many starts, not a global optimum.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from gac_cli.pose import Pose
from gac_cli.robot.ik import IKResult, solve_ik
from gac_cli.robot.model import RobotModel
from gac_cli.typing import Array


class PathSegment(NamedTuple):
    """Poses the tool must reach one after the other (one phase's plan).

    ``chained``: each IK starts from the previous solution (an operator plan,
    as the arm moves along it); otherwise every pose is solved from the
    segment's first configuration (samples of a phase without a plan).
    """

    targets: Sequence[Pose]
    chained: bool = True


class PathFollow(NamedTuple):
    """Outcome of :func:`follow_path`."""

    reachable: bool
    min_margin_rad: float  #: smallest joint-limit margin at the start and along the path, rad (-inf if unreachable)
    q_end: Array  #: the configuration at the last pose reached
    failed: tuple[int, int, IKResult] | None  #: (segment, pose index, IK result) of the first unreachable pose


class StartSearch(NamedTuple):
    """Outcome of :func:`find_start`."""

    q: Array  #: the best start configuration, rad (the best seed's IK when nothing reaches the path)
    reachable: bool  #: x0 and the whole path are reachable from ``q``
    min_margin_rad: float  #: its smallest joint margin along the path, rad
    candidates: int  #: seeds whose IK reached x0
    seeds: int  #: seeds tried


def follow_path(
    robot: RobotModel, q0: ArrayLike, segments: Sequence[PathSegment], *, include_start: bool = True
) -> PathFollow:
    """IK along ``segments`` from ``q0``; the smallest joint margin on the way (``gac validate``'s reachability).

    ``include_start``: count the margin of ``q0`` itself too (else only the configurations that reach the targets).
    """
    q = np.asarray(q0, float).copy()
    margin = float(np.min(robot.joint_margin(q))) if include_start else math.inf
    for k, seg in enumerate(segments):
        q_seg = q.copy()
        for i, target in enumerate(seg.targets):
            res = solve_ik(robot, target, q if seg.chained else q_seg)
            if not res.success:
                return PathFollow(False, -math.inf, q, (k, i, res))
            margin = min(margin, res.min_joint_margin_rad)
            q = res.q
    return PathFollow(True, margin if math.isfinite(margin) else math.nan, q, None)


def find_start(
    robot: RobotModel,
    start: Pose,
    segments: Sequence[PathSegment],
    *,
    seeds: Sequence[ArrayLike] = (),
    n_random: int = 32,
    seed: int = 0,
    refine: int = 3,
    min_gain_rad: float = math.radians(0.5),
    coverage: Callable[[Array], float] | None = None,
    tie_rad: float = math.radians(2.0),
) -> StartSearch:
    """The start configuration at ``start`` whose path keeps the largest smallest joint margin (module docstring).

    Args:
        robot: the arm with its tool.
        start: x0, the pose the start configuration must reach.
        segments: the path after x0 (each phase's plan).
        seeds: configurations to start the search from (rad), e.g. the task file's q0.
        n_random: further seeds drawn uniformly within the joint limits.
        seed: seed of the random draw.
        refine: how many of the best candidates are moved along their self-motion.
        min_gain_rad: a given seed's start is kept unless another start gains more margin than this
            (the file's q0 is not replaced by a different arm posture for a hundredth of a degree).
        coverage: how much of the task a start configuration reaches (0 to 1, e.g. the share of the
            sigma box reachable from it); among the starts whose margin is within ``tie_rad`` of the
            best, the one that covers most is taken (a margin tie used to pick a posture that reached
            79 % of a wiping box where another reached all of it). None: the margin alone.
    """
    rng = np.random.default_rng(seed)
    lo, hi = robot.q_lower, robot.q_upper
    tries = [np.asarray(s, float).reshape(robot.nq) for s in seeds]
    tries += [lo + (hi - lo) * rng.random(robot.nq) for _ in range(n_random)]
    scored: list[tuple[float, Array, bool]] = []  # (score, q, from a given seed)
    best_miss: tuple[float, Array] | None = None
    for k, q_seed in enumerate(tries):
        res = solve_ik(robot, start, q_seed)
        if not res.success:
            err = res.position_error_m + 0.2 * res.angle_error_rad
            if best_miss is None or err < best_miss[0]:
                best_miss = (err, res.q)
            continue
        scored.append((follow_path(robot, res.q, segments).min_margin_rad, res.q, k < len(seeds)))
    if not scored:
        q = best_miss[1] if best_miss is not None else np.clip(tries[0], lo, hi)
        return StartSearch(q, False, -math.inf, 0, len(tries))
    scored.sort(key=lambda c: c[0], reverse=True)
    found = [
        (*_climb_self_motion(robot, start, segments, q, score), given)
        if i < refine and score > -math.inf
        else (score, q, given)
        for i, (score, q, given) in enumerate(scored)
    ]
    best_score, best_q, _ = max(found, key=lambda c: c[0])
    if coverage is not None and best_score > -math.inf:
        tied = [c for c in found if c[0] >= best_score - tie_rad]
        covered = [(coverage(q), score, q) for score, q, _ in tied]
        top = max(cov for cov, _, _ in covered)
        best_score, best_q = max(((sc, q) for cov, sc, q in covered if cov >= top - 1e-12), key=lambda c: c[0])
    given = [c for c in found if c[2] and c[0] > -math.inf]
    if given:
        seed_score, seed_q, _ = max(given, key=lambda c: c[0])
        if seed_score >= best_score - min_gain_rad:
            best_score, best_q = seed_score, seed_q
    return StartSearch(best_q, best_score > -math.inf, best_score, len(scored), len(tries))


def _climb_self_motion(
    robot: RobotModel, start: Pose, segments: Sequence[PathSegment], q: Array, score: float
) -> tuple[float, Array]:
    """Pattern search along the self-motion at ``start``: a null-space step, IK back to x0, keep it if the score rises."""
    step = 0.2
    while step >= 0.0125:
        moved = False
        for sign in (1.0, -1.0):
            _, J = robot.kinematics(q)
            null = _null_direction(J)
            res = solve_ik(robot, start, q + sign * step * null, max_iterations=50)
            if not res.success:
                continue
            s = follow_path(robot, res.q, segments).min_margin_rad
            if s > score:
                score, q, moved = s, res.q, True
                break
        if not moved:
            step *= 0.5
    return score, q


def _null_direction(J: Array) -> Array:
    """Unit joint direction of least task motion (the null space of the 6 x 7 Jacobian)."""
    _, _, vt = np.linalg.svd(J)
    return vt[-1]
