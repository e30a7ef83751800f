"""The simulated plant: MuJoCo running the same MJCF file as the controller's model.

One :meth:`Plant.step` is one 1 kHz control period ``dt``: the commanded joint
torque (which, as on the real LWR4+, includes the gravity compensation) acts
:attr:`Plant.delay_cycles` periods after it was commanded (the actuation
delay of the FRI loop, :data:`FRI_DELAY_CYCLES`), clipped to
:attr:`Plant.tau_limit` and held for ``substeps`` MuJoCo steps (with the
``torque-filter`` fault, each command first goes through libfranka's
low-pass, :meth:`Plant.step`); the
operator's wrench and the environment objects' wrenches act at the tool
point. The plant gives back only what a real FRI loop would: q, qdot, the
tool pose/velocity from forward kinematics, and the measured external wrench
at the tool (``PlantState.wrench_ext`` = operator + environment; the
environment part alone is ``PlantState.wrench_env``).

Wrench convention everywhere: 6-vector ``[f; m]`` in world coordinates,
acting ON the robot, the moment taken about the tool point.

The environment objects live in :mod:`gac_cli.sim.environment`
(the plant sums their wrenches at the tool point every step).
"""

from __future__ import annotations

import operator
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from gac_cli.errors import GacError, NumericalError
from gac_cli.pose import Pose
from gac_cli.robot.model import FRI_DELAY_CYCLES, FRI_PERIOD_S, RobotModel  # the default arm's interface, declared once
from gac_cli.sim.environment import EnvironmentObject
from gac_cli.sim.faults import PlantFaults, TorqueDisturbance
from gac_cli.sim.native import ERRORS, OVER_SPEED, PAST_LIMIT, SATURATED, TORQUE_NOT_FINITE, NativeStep, native_plant
from gac_cli.typing import Array

__all__ = ["FRI_DELAY_CYCLES", "Plant", "PlantState"]

TOOL_SITE = "tool"
FLANGE_SITE = "flange"


@dataclass(slots=True)
class PlantState:
    """What the controller may read after a step (world frame throughout).

    Every array is fresh (the plant never writes to it again).
    """

    t: float
    q: Array
    qdot: Array
    tool: Pose
    tool_velocity: Array  # (6,) [v; omega] of the tool point, world
    wrench_env: Array  # (6,) [f; m] of the environment objects, at the tool point, world
    saturated: bool  # the last commanded torque was clipped
    wrench_ext: Array = field(default_factory=lambda: np.zeros(6))  # operator + environment (what FRI measures)
    tau: Array = field(default_factory=lambda: np.zeros(0))  # joint torque actually applied (after clipping)


class Plant:
    """MuJoCo simulation of the robot at the control rate ``dt``.

    :meth:`step` is the 1 kHz hot path. Its speed comes from structure: four
    sensors added to the model (see :func:`_load_model`) give the tool point,
    the last link's CoM and the tool velocity in one contiguous slice that
    MuJoCo fills in ``mj_step1``, so no extra MuJoCo call is needed per step;
    the MjData arrays it reads and writes are looked up once (views: MjData
    arrays never move); the kinetic energy is MuJoCo's own (``mjENBL_ENERGY``).

    Torque limits have one source, :attr:`tau_limit`: the plant clips to it
    and MuJoCo's own actuator clamps (``ctrlrange``/``forcerange`` of the
    file) are switched off, so what ``PlantState.tau`` reports is what acts.

    With ``substeps = 1`` the step runs in C where it can be built
    (:mod:`gac_cli.sim.native`, ``plant_step.c``): the same operations as
    the Python step, bit for bit, in one call. ``native``: None uses it when
    available (:attr:`native_reason` says why not), False never, True
    requires it (a :class:`~gac_cli.errors.GacError` when it cannot be used).

    ``faults`` (:class:`~gac_cli.sim.faults.PlantFaults`) makes the arm differ
    from its model file: a payload body at the tool, other joint friction,
    noise and ripple on the acting torque (their work in
    :attr:`disturbance_work`), a random extra delay per command (jitter),
    libfranka's low-pass on the commanded torque (``torque_filter_hz``).
    ``delay_cycles`` is the whole actuation delay (the run adds the faults'
    ``extra_delay_cycles`` to the delay the controller was told).
    """

    def __init__(
        self,
        robot: RobotModel,
        environment: Sequence[EnvironmentObject] = (),
        dt: float = FRI_PERIOD_S,
        substeps: int = 1,
        delay_cycles: int = FRI_DELAY_CYCLES,
        native: bool | None = None,
        faults: PlantFaults | None = None,
    ):
        if substeps < 1 or not dt > 0:
            raise GacError(f"plant: need dt > 0 and substeps >= 1 (got dt={dt}, substeps={substeps})")
        if not (isinstance(delay_cycles, int) and delay_cycles >= 0):
            raise GacError(f"plant: delay_cycles must be an integer >= 0 (got {delay_cycles!r})")
        self.robot = robot
        self.environment = environment  # the setter takes any sequence (stored as a list)
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.delay_cycles = delay_cycles  #: cycles between a command and the period in which it acts
        self._queue: deque[Array] = deque()  # commanded torques not yet acting (oldest first)
        self.faults = faults if faults is not None else PlantFaults()
        self.model = _load_model(robot, self.faults, robot.tool)
        if self.faults.friction_scale != 1.0 or self.faults.coulomb_Nm:
            self.model.dof_damping[:] *= self.faults.friction_scale
            self.model.dof_frictionloss[:] = self.faults.coulomb_Nm
        #: the drives' noise and ripple (None: the torque acts as commanded)
        self._disturbance = TorqueDisturbance(self.faults, robot.nq) if self.faults.torque_disturbance else None
        self._jitter = self.faults.jitter_cycles
        self._jitter_rng = np.random.default_rng([self.faults.seed, 3])
        self._pending: list[tuple[int, int, Array]] = []  # with jitter: (arrival step, sequence, torque)
        self._acting: Array = np.zeros(robot.nq)  # with jitter: the torque that acts until a newer one arrives
        # libfranka's low-pass on the commanded torque: y = a x + b y_prev (None: no filter, gain 1)
        gain = self.faults.torque_filter_gain(self.dt)
        self._lowpass: tuple[float, float] | None = (gain, 1.0 - gain) if gain != 1.0 else None
        self._lp_y: Array = np.zeros(robot.nq)  # its state: the last filtered command (Python step)
        self.model.opt.timestep = self.dt / self.substeps
        # MuJoCo then computes the kinetic energy in each step (data.energy[1]): the passivity check reads it
        self.model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
        if self.model.nu != robot.nq or self.model.nv != robot.nq:
            raise GacError(f"{robot.mjcf_path}: MuJoCo has nv={self.model.nv}, nu={self.model.nu}, robot nq={robot.nq}")
        _check_joint_torque_motors(self.model, robot.mjcf_path)
        # the plant clips to tau_limit; MuJoCo must not clamp a second time to the file's ranges
        self.model.actuator_ctrllimited[:] = 0
        self.model.actuator_forcelimited[:] = 0
        self.model.jnt_actfrclimited[:] = 0
        self.data = mujoco.MjData(self.model)
        self.tool_site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)
        self.flange_site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, FLANGE_SITE)
        if self.tool_site < 0 or self.flange_site < 0:
            raise GacError(f"{robot.mjcf_path}: sites '{TOOL_SITE}' and '{FLANGE_SITE}' are required")
        self.body = int(self.model.site_bodyid[self.tool_site])  # last link: where the wrenches act
        self.tau_limit = robot.tau_limit
        self.qdot_limit = robot.qdot_limit
        self._q_lo, self._q_hi = robot.q_lower.tolist(), robot.q_upper.tolist()  # position ranges, rad
        self.saturated_steps = 0
        self.velocity_limit_steps = 0
        self.position_limit_steps = 0  #: steps that ended with a joint outside its position range
        self.max_position_excess_rad = 0.0  #: the largest distance past a position limit, rad
        self.steps = 0
        # views of the MjData arrays used every step (each attribute access of MjData makes a new view)
        d = self.data
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl
        a = _sensor_address(self.model, robot.mjcf_path)
        self._tool_p = d.sensordata[a : a + 3]  # tool point (== site_xpos)
        self._tool_com_p = d.sensordata[a : a + 6]  # tool point and CoM of the last link (== xipos)
        self._tool_v = d.sensordata[a + 6 : a + 12]  # [v; omega] of the tool point (== mj_objectVelocity)
        self._tool_xmat = d.site_xmat[self.tool_site]
        self._xfrc = d.xfrc_applied[self.body]
        self._energy = d.energy  # [potential, kinetic], J
        self._zero6 = np.zeros(6)  # the operator wrench None stands for (never written)
        self._zero6.flags.writeable = False
        self._w_env = np.zeros(6)  # environment wrench of the current state (replaced, never written)
        self._native, self.native_reason = self._compiled_step(native, a)  # native_reason: why Python ("" in C)
        if native and self._native is None:
            raise GacError(f"plant: the compiled step cannot be used: {self.native_reason}")
        self._reset_lowpass(self._lp_y)
        self._sync_limits()
        self.sync_tool()

    # -------------------------------------------------------------- setup

    @property
    def environment(self) -> list[EnvironmentObject]:
        """The objects the tool can touch (change the list in place, or assign a new one)."""
        return self._environment

    @environment.setter
    def environment(self, objects: Sequence[EnvironmentObject]) -> None:
        self._environment = objects if isinstance(objects, list) else list(objects)

    @property
    def tau_limit(self) -> Array:
        """Joint torque limits, Nm: the only torque limit that acts (read-only array: assign a new one)."""
        return self._tau_limit

    @tau_limit.setter
    def tau_limit(self, limit: ArrayLike) -> None:
        self._tau_limit = _limit_array(limit, self.robot.nq, "tau_limit (Nm)")
        self._tau_max = self._tau_limit.tolist()
        self._sync_limits()

    @property
    def qdot_limit(self) -> Array:
        """Joint speed limits, rad/s, counted in ``velocity_limit_steps`` (read-only array: assign a new one)."""
        return self._qdot_limit

    @qdot_limit.setter
    def qdot_limit(self, limit: ArrayLike) -> None:
        self._qdot_limit = _limit_array(limit, self.robot.nq, "qdot_limit (rad/s)")
        self._qdot_max = self._qdot_limit.tolist()
        self._sync_limits()

    @property
    def backend(self) -> str:
        """Where :meth:`step` runs: ``compiled`` (plant_step.c) or ``python`` (:attr:`native_reason` says why)."""
        return "compiled" if self._native is not None else "python"

    def _compiled_step(self, native: bool | None, sensor: int) -> tuple[NativeStep | None, str]:
        """(the C step, '') when ``native`` allows it and it can be used, else (None, why not)."""
        if native is False:
            return None, "native=False"
        if self.substeps != 1:
            return None, "substeps > 1 run in Python"
        why = native_plant()
        if why:
            return None, why
        try:
            return NativeStep(self.model, self.data, self.robot.nq, self.tool_site, self.body, sensor), ""
        except RuntimeError as exc:
            return None, str(exc)

    def _sync_limits(self) -> None:
        """Give the compiled step the current limits (they change only through the setters)."""
        native: NativeStep | None = getattr(self, "_native", None)  # None too while __init__ sets the limits
        if native is not None:
            native.set_limits(self._tau_max, self._qdot_max, self._q_lo, self._q_hi)

    def sync_tool(self) -> None:
        """Move the MuJoCo tool site to the robot model's flange->tool transform."""
        m = self.model
        fpos = m.site_pos[self.flange_site].copy()
        fquat = m.site_quat[self.flange_site].copy()
        tp = np.asarray(self.robot.tool.p, float)
        tq = np.asarray(self.robot.tool.Q, float)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, fquat)
        m.site_pos[self.tool_site] = fpos + rot.reshape(3, 3) @ tp
        out = np.zeros(4)
        mujoco.mju_mulQuat(out, fquat, tq)
        m.site_quat[self.tool_site] = out
        # MuJoCo skips site_pos/site_quat for sites compiled as "same frame as the body"
        m.site_sameframe[self.tool_site] = 0
        mujoco.mj_forward(m, self.data)

    @property
    def disturbance_work(self) -> float:
        """Work of the drives' noise and ripple on the arm since :meth:`reset`, J (0 without them)."""
        return self._disturbance.work if self._disturbance is not None else 0.0

    @property
    def potential(self) -> float:
        """Gravitational potential energy of the current state, J, as MuJoCo computed it (payload included)."""
        return float(self._energy[0])

    @property
    def sim_time(self) -> float:
        return float(self.data.time)

    def reset(self, q0: ArrayLike, qdot0: ArrayLike | None = None) -> PlantState:
        """Put the robot at ``q0`` (rad), ``qdot0`` (rad/s, default zero), time 0, counters 0."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        self.sync_tool()
        d.qpos[:] = np.asarray(q0, float)
        d.qvel[:] = 0.0 if qdot0 is None else np.asarray(qdot0, float)
        self.saturated_steps = 0
        self.velocity_limit_steps = 0
        self.position_limit_steps = 0
        self.max_position_excess_rad = 0.0
        self.steps = 0
        mujoco.mj_forward(self.model, d)
        # until the first command arrives the arm is held by gravity compensation (the KRC's own, on the LWR4+)
        hold = self.robot.gravity(d.qpos)
        self._queue = deque(hold.copy() for _ in range(self.delay_cycles))
        self._pending, self._acting = [], hold.copy()
        self._reset_lowpass(hold)  # the filter too has been passing the hold (libfranka: the last tau_J_d)
        self._jitter_rng = np.random.default_rng([self.faults.seed, 3])
        if self._disturbance is not None:
            self._disturbance.reset()
        pose, vel = self._tool_state()
        self._w_env = self._environment_wrench(pose, vel)
        w_env = self._w_env.copy()
        return PlantState(d.time, d.qpos.copy(), d.qvel.copy(), pose, vel, w_env, False, w_env.copy(), d.ctrl.copy())

    # --------------------------------------------------------------- step

    def step(self, tau_cmd: ArrayLike, wrench_operator: ArrayLike | None = None) -> PlantState:
        """Advance one control period: command joint torque ``tau_cmd`` [Nm]; the operator's wrench acts now.

        The torque that acts in this period is the one commanded
        :attr:`delay_cycles` steps ago (this step's command itself when the
        delay is 0; gravity compensation of the reset pose before the first
        commands arrive). ``wrench_operator``: 6-vector ``[f; m]`` at the tool
        point, world frame (None = zero). The acting torque is clipped to
        :attr:`tau_limit` (counted in ``saturated_steps``); after the step a
        joint speed above :attr:`qdot_limit` is counted in
        ``velocity_limit_steps``, a joint outside its position range in
        ``position_limit_steps`` (the largest excursion in
        ``max_position_excess_rad``). Raises
        :class:`~gac_cli.errors.NumericalError` for a non-finite torque or state.

        With ``faults.torque_filter_hz`` each command first goes through
        libfranka's low-pass (:meth:`_low_pass`), where libfranka applies it:
        on the controller's side, before the command travels (the delay
        queue, the jitter) and before the arm's torque limits (the clip) and
        the drives' noise and ripple. Its state starts at the hold of
        :meth:`reset`.
        """
        tau = self._own_copy(tau_cmd)
        if self._lowpass is not None:
            tau = self._low_pass(tau)
        if self._jitter:
            tau = self._arrived(tau)
        elif self.delay_cycles:  # the queue holds the plant's own copies: the one that acts now needs no other
            self._queue.append(tau)
            tau = self._queue.popleft()
        w_op = self._zero6 if wrench_operator is None else np.asarray(wrench_operator, float)
        if self._disturbance is not None:
            return self._disturbed_step(tau, w_op)
        if self._native is not None:
            return self._step_native(self._native, tau, w_op)
        return self._python_step(tau, w_op)

    def _low_pass(self, tau: Array) -> Array:
        """libfranka's ``lowpassFilter`` on a command: ``y = a tau + (1 - a) y_prev`` per joint (a fresh array).

        The compiled step's ``gac_plant_lowpass`` when the plant runs in C
        (the same two products and one sum per joint: bit for bit), numpy
        otherwise. The filter's state is its own last output (libfranka's
        ``y_last`` is the robot's ``tau_J_d``, the last command it received:
        the same with its one cycle of delay and no lost packets).
        """
        if self._native is not None:
            return self._native.lowpass(tau)
        assert self._lowpass is not None
        a, b = self._lowpass
        self._lp_y = a * tau + b * self._lp_y
        return self._lp_y.copy()  # the plant clips what acts in place: the state stays its own

    def _reset_lowpass(self, y: Array) -> None:
        """Set the torque low-pass's state to ``y`` (Nm; nothing without the filter)."""
        if self._lowpass is None:
            return
        self._lp_y = np.array(y, dtype=float)
        if self._native is not None:
            self._native.set_lowpass(*self._lowpass, self._lp_y)

    def _disturbed_step(self, tau: Array, w_op: Array) -> PlantState:
        """A step with the drives' noise and ripple on the (clipped) torque; their work goes to :attr:`disturbance_work`."""
        assert self._disturbance is not None
        saturated = self._clip_torque(tau)
        q_before = self._qpos.copy()
        added = self._disturbance.apply(tau, q_before, self._tau_limit)
        state = self._step_native(self._native, tau, w_op) if self._native is not None else self._python_step(tau, w_op)
        self._disturbance.work += float(added @ (state.q - q_before))
        state.saturated = state.saturated or saturated
        return state

    def _arrived(self, tau: Array) -> Array:
        """With jitter: queue ``tau`` to arrive ``delay_cycles`` + U{0..jitter} steps from now; the newest arrived acts.

        A command that arrives after a newer one is dropped (the interface
        applies the newest reply it has); while nothing new has arrived the
        last one is held.
        """
        k = self.steps
        lag = self.delay_cycles + int(self._jitter_rng.integers(0, self._jitter + 1))
        self._pending.append((k + lag, k, tau))
        arrived = [p for p in self._pending if p[0] <= k]
        if arrived:
            newest = max(arrived, key=lambda p: p[1])
            self._acting = newest[2]
            self._pending = [p for p in self._pending if p[1] > newest[1]]
        return self._acting.copy()

    def _python_step(self, tau: Array, w_op: Array) -> PlantState:
        """:meth:`step` after the delay queue, in Python (the reference of the compiled step)."""
        d = self.data
        saturated = self._clip_torque(tau)
        self._ctrl[:] = tau
        for _ in range(self.substeps):
            # invariant: d holds mj_step1 (positions, velocities, sensors) of the current state
            self._apply_at_tool(w_op, self._w_env)
            mujoco.mj_step2(self.model, d)
            mujoco.mj_step1(self.model, d)
            pose, vel = self._tool_state()
            self._w_env = self._environment_wrench(pose, vel)
        self.steps += 1
        self._count_limits()
        w_env = self._w_env  # a fresh array each step, never written again
        return PlantState(d.time, self._qpos.copy(), self._qvel.copy(), pose, vel, w_env, saturated, w_op + w_env, tau)

    def _step_native(self, c: NativeStep, tau: Array, w_op: Array) -> PlantState:
        """:meth:`step` after the delay queue, in C (``c``): the same steps as the Python loop body, one substep."""
        c.tau[:] = tau
        c.w_op[:] = w_op
        c.w_env[:] = self._w_env
        flags = c.run()
        if flags & TORQUE_NOT_FINITE:
            raise NumericalError(f"plant: non-finite commanded torque at t={self.data.time:.4f} s: {tau.tolist()}")
        saturated = bool(flags & SATURATED)
        if saturated:
            tau[:] = c.tau  # clipped: what acts is what PlantState.tau reports
            self.saturated_steps += 1
        self.steps += 1
        if flags & ERRORS:
            raise NumericalError(f"plant: simulation diverged at t={self.data.time:.4f} s")
        q, qdot, p, Q, vel = c.state()  # fresh: views of one new array
        pose = Pose(p, Q)
        self._w_env = w_env = self._environment_wrench(pose, vel)
        if flags & OVER_SPEED:
            self.velocity_limit_steps += 1
        if flags & PAST_LIMIT:
            self.position_limit_steps += 1
            self.max_position_excess_rad = max(self.max_position_excess_rad, c.excess)
        return PlantState(self.data.time, q, qdot, pose, vel, w_env, saturated, w_op + w_env, tau)

    # ---------------------------------------------------------- internals

    def _own_copy(self, tau_cmd: ArrayLike) -> Array:
        """A fresh (nq,) float array of the commanded torque (PlantState.tau; the caller may reuse its own)."""
        tau = np.array(tau_cmd, dtype=float)
        if tau.shape != (self.robot.nq,):
            tau = np.broadcast_to(tau, (self.robot.nq,)).copy()
        return tau

    def _clip_torque(self, tau: Array) -> bool:
        """Clip the plant's own torque array ``tau`` to the limits, in place; whether it was clipped."""
        if _within(tau, self._tau_max):
            return False
        if not np.isfinite(tau).all():
            raise NumericalError(f"plant: non-finite commanded torque at t={self.data.time:.4f} s: {tau.tolist()}")
        np.clip(tau, -self._tau_limit, self._tau_limit, out=tau)
        self.saturated_steps += 1
        return True

    def _apply_at_tool(self, w_op: Array, w_env: Array) -> None:
        """Apply the sum of the hand's and the environment's ``[f; m]`` at the tool point to the last link.

        MuJoCo's ``xfrc_applied`` acts at the body's CoM (world axes), so the
        moment is shifted there: ``m_com = m + (p_tool - p_com) x f``. The
        cross product is written out: ``np.cross`` costs ~20 us a call.
        """
        fx, fy, fz, mx, my, mz = map(operator.add, w_op.tolist(), w_env.tolist())
        tx, ty, tz, cx, cy, cz = self._tool_com_p.tolist()
        rx, ry, rz = tx - cx, ty - cy, tz - cz
        self._xfrc[:] = (fx, fy, fz, mx + ry * fz - rz * fy, my + rz * fx - rx * fz, mz + rx * fy - ry * fx)

    def _tool_state(self) -> tuple[Pose, Array]:
        """Tool pose and ``[v; omega]`` of the current state (valid after mj_step1/mj_forward); fresh arrays."""
        Q = np.empty(4)
        mujoco.mju_mat2Quat(Q, self._tool_xmat)
        return Pose(self._tool_p.copy(), Q), self._tool_v.copy()

    def _environment_wrench(self, pose: Pose, velocity: Array) -> Array:
        """Sum of the environment objects' wrenches at the tool point (a new array)."""
        total = None
        for obj in self._environment:
            w = obj.wrench(pose, velocity)
            total = w if total is None else total + w
        return np.zeros(6) if total is None else np.asarray(total, dtype=float)

    def _count_limits(self) -> None:
        qvel = self._qvel
        if not _within(qvel, self._qdot_max):
            if not np.isfinite(qvel).all():
                raise NumericalError(f"plant: simulation diverged at t={self.data.time:.4f} s")
            self.velocity_limit_steps += 1
        qs = self._qpos.tolist()
        # every joint within its range (the usual case) needs no per-joint excess; NaN takes the slow branch
        if all(map(operator.le, self._q_lo, qs)) and all(map(operator.le, qs, self._q_hi)):
            return
        excess = max(max(lo - q, q - hi) for q, lo, hi in zip(qs, self._q_lo, self._q_hi))
        if excess > 0.0:
            self.position_limit_steps += 1
            self.max_position_excess_rad = max(self.max_position_excess_rad, excess)

    # ------------------------------------------------------------- energy

    @property
    def kinetic(self) -> float:
        """Kinetic energy of the current state, J, as MuJoCo computed it in the last step (armature included)."""
        return float(self._energy[1])

    def kinetic_energy(self) -> float:
        """0.5 qdot^T M qdot of the current state (MuJoCo's mass matrix, armature included)."""
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, M)
        v = self.data.qvel
        return 0.5 * float(v @ M @ v)


def _within(values: Array, limits: list[float]) -> bool:
    """``|values| <= limits`` on every joint (False also for NaN).

    ``map`` over the 7 floats: ~0.6 us less than numpy's abs/compare/all and
    ~1 us less than a generator expression, twice a step (torque and speed):
    ~3 % of a 50 us cycle (bench/simulate.py).
    """
    return all(map(operator.le, map(abs, values.tolist()), limits))


def _limit_array(limit: ArrayLike, n: int, what: str) -> Array:
    """A read-only (n,) array of finite limits >= 0."""
    lim = np.array(limit, float)
    if lim.size == 1:
        lim = np.full(n, float(lim.reshape(-1)[0]))
    if lim.shape != (n,) or not np.all(np.isfinite(lim) & (lim >= 0)):
        raise GacError(f"plant: {what} must be {n} finite values >= 0 (or one for all joints), got {lim.tolist()}")
    lim.flags.writeable = False
    return lim


def _check_joint_torque_motors(model: mujoco.MjModel, path: object) -> None:
    """Actuator i must put ``ctrl[i]`` as torque on dof i: a gain-1 joint motor, no dynamics, no bias."""
    for a in range(model.nu):
        j = int(model.actuator_trnid[a, 0])
        ok = (
            model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.jnt_dofadr[j] == a
            and model.actuator_gear[a, 0] == 1.0
            and model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
            and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
            and model.actuator_gainprm[a, 0] == 1.0
            and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
        )
        if not ok:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
            raise GacError(
                f"{path}: actuator {a} ({name}) must be a <motor> with gear 1 on joint {a} (in joint order), "
                "so that ctrl is the joint torque"
            )


_SENSORS = ("_gac_tool_pos", "_gac_com_pos", "_gac_tool_linvel", "_gac_tool_angvel")


def _sensor_address(model: mujoco.MjModel, path: object) -> int:
    """Start of the 12 numbers [tool p; link CoM; tool v; tool omega] in sensordata (checked contiguous)."""
    adr = [int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, n)]) for n in _SENSORS]
    if adr != [adr[0] + 3 * i for i in range(4)]:
        raise GacError(f"{path}: unexpected sensor layout {adr}")
    return adr[0]


#: radius of the solid sphere whose inertia a payload gets, m
PAYLOAD_RADIUS_M = 0.03


def _load_model(robot: RobotModel, faults: PlantFaults | None = None, tool: Pose | None = None) -> mujoco.MjModel:
    """The robot's MJCF model, at its base (:meth:`RobotModel.mujoco_spec`), plus four sensors that MuJoCo fills in
    mj_step1 (appended: contiguous).

    ``framepos`` of the tool site and of the last link's inertial frame are
    copies of ``site_xpos`` and ``xipos``; ``framelinvel``/``frameangvel`` of
    the site are ``mj_objectVelocity`` (world), bit for bit. Sensors do not
    act on the dynamics. Needs ``mujoco.MjSpec`` (MuJoCo >= 3.2).

    A payload of ``faults`` becomes a body without geoms on the last link, at
    its centre in the tool frame (``tool``: the flange->tool transform), with
    the inertia of a solid sphere of :data:`PAYLOAD_RADIUS_M`.
    """
    if not hasattr(mujoco, "MjSpec"):
        raise GacError(f"the plant needs MuJoCo >= 3.2 (mujoco.MjSpec); this is {mujoco.__version__}")
    path = robot.mjcf_path
    spec = robot.mujoco_spec()
    plain = spec.compile()  # to find the tool site's body
    site = mujoco.mj_name2id(plain, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)
    if site < 0:
        raise GacError(f"{path}: sites '{TOOL_SITE}' and '{FLANGE_SITE}' are required")
    body = mujoco.mj_id2name(plain, mujoco.mjtObj.mjOBJ_BODY, int(plain.site_bodyid[site]))
    if not body:
        raise GacError(f"{path}: the body of site '{TOOL_SITE}' needs a name")
    sen, obj = mujoco.mjtSensor, mujoco.mjtObj
    for name, typ, objtype, objname in zip(
        _SENSORS,
        (sen.mjSENS_FRAMEPOS, sen.mjSENS_FRAMEPOS, sen.mjSENS_FRAMELINVEL, sen.mjSENS_FRAMEANGVEL),
        (obj.mjOBJ_SITE, obj.mjOBJ_BODY, obj.mjOBJ_SITE, obj.mjOBJ_SITE),
        (TOOL_SITE, body, TOOL_SITE, TOOL_SITE),
    ):
        sensor = spec.add_sensor()
        sensor.name, sensor.type, sensor.objtype, sensor.objname = name, typ, objtype, objname
    if faults is not None and faults.payload_kg > 0.0:
        _add_payload(spec, plain, body, faults, tool)
    return spec.compile()


def _add_payload(spec: mujoco.MjSpec, plain: mujoco.MjModel, body: str, faults: PlantFaults, tool: Pose | None) -> None:
    """A point-like payload body on ``body`` at ``faults.payload_com_m`` in the tool frame (see :func:`_load_model`)."""
    flange = mujoco.mj_name2id(plain, mujoco.mjtObj.mjOBJ_SITE, FLANGE_SITE)
    if flange < 0:
        raise GacError(f"sites '{TOOL_SITE}' and '{FLANGE_SITE}' are required")
    f_pos, f_quat = plain.site_pos[flange].copy(), plain.site_quat[flange].copy()
    t_p = np.zeros(3) if tool is None else np.asarray(tool.p, float)
    t_q = np.array([1.0, 0.0, 0.0, 0.0]) if tool is None else np.asarray(tool.Q, float)
    r_f, r_t = np.zeros(9), np.zeros(9)
    mujoco.mju_quat2Mat(r_f, f_quat)
    mujoco.mju_quat2Mat(r_t, t_q)
    pos = f_pos + r_f.reshape(3, 3) @ (t_p + r_t.reshape(3, 3) @ np.asarray(faults.payload_com_m, float))
    m = float(faults.payload_kg)
    inertia = 0.4 * m * PAYLOAD_RADIUS_M**2
    payload = spec.body(body).add_body(name="_gac_payload", pos=pos.tolist())
    payload.explicitinertial = True
    payload.mass = m
    payload.ipos = [0.0, 0.0, 0.0]
    payload.inertia = [inertia] * 3
