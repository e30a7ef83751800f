"""``gac drive``: a real person guides the simulated arm live, in MuJoCo's passive viewer (no command line in here).

The loop is the simulation's own: one :class:`~gac_cli.sim.run.GuidedRun`
(plant, controller, phase switches, completion test, log) whose operator is
a :class:`~gac_cli.app.drive_device.DeviceHand`, the hand spring-damper of the
simulated person anchored at where the person's device says the hand wants
the tool. The controllers therefore receive exactly what they receive from a
simulated person (q, qdot and the measured external wrench), and the plant
receives only the hand's wrench.

:class:`DriveSession` runs it against the wall clock:

* **pacing**: once per displayed frame (60 Hz) the run is stepped, cycle by
  cycle at the arm's period, until its time has caught up with the wall clock
  (less the time paused). When a frame's physics cannot catch up (the loop is
  slower than real time) the clock is re-based instead: the run slows down
  and no cycle is ever dropped; the screen says ``SLOW`` and the session log
  records each slow stretch with its real-time ratio.
* **display**: the viewer's render thread is held at the viewer's lock while
  the physics runs, and let through once per frame: one render per frame at
  60 Hz, leaving the rest of the CPU to the loop (the scene is rendered on
  the CPU under Xvfb or Mesa's llvmpipe).
* **keys** (read by the viewer's key callback, acted on between frames):
  Enter switches the controller live (the next of ``controllers``), Backspace
  resets to q0 (a new run), Space pauses, End ends the session (closing the
  window too). The key handling MuJoCo's viewer has of its own stays.
* **recording**: every stretch of a session with one controller from one
  start is an ordinary run, written when the session ends under the record
  folder as ``NN_<controller>/``: ``run.npz`` (the log of ``gac simulate``),
  ``metrics.json`` (the metrics, margins, safety figures and passivity check
  of ``gac simulate``'s summary, computed the same way), ``states.csv`` (what
  the controller read and commanded, for ``gac export``'s example) and
  ``hand.npz`` (the hand's target per cycle and the phase anchors, for the
  replay); ``session.json`` and ``session.log`` describe the session.
  :func:`replay` renders a recorded run to a video (``gac drive --replay``).

A controller switched live starts on the current phase, at its anchor, from
the current sigma*; the stored energy of one controller is not another's, so
each controller's stretch is its own run with its own passivity check.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, fields, replace
from datetime import datetime
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from gac_cli.analysis.metrics import PASSIVITY_TOLERANCE_J, compute_metrics, compute_safety, is_passive
from gac_cli.analysis.render import View
from gac_cli.app.drive_device import (
    DEVICES,
    DeviceHand,
    HandDevice,
    MouseDevice,
    SpaceMouseDevice,
    hand_impedance,
    open_spacemouse,
)
from gac_cli.app.output import dump_json, write_atomic
from gac_cli.controllers import CONTROLLERS
from gac_cli.controllers.base import Controller
from gac_cli.errors import GacError
from gac_cli.export.controller import make_backend_controller, resolve_backend
from gac_cli.export.record import RecordedStates, StateRecorder, write_states_csv
from gac_cli.pose import Pose
from gac_cli.robot.arm import interface_of, task_robot
from gac_cli.sim.hooks import RunHook
from gac_cli.sim.log import RunLog
from gac_cli.sim.run import Cycle, GuidedRun, SimulationResult
from gac_cli.task.model import TaskModel
from gac_cli.taskfile.schema import viewing_summary
from gac_cli.typing import Array

__all__ = [
    "DEFAULT_CONTROLLERS",
    "DRIVE_DIR",
    "DriveConfig",
    "DriveSession",
    "NoDisplay",
    "SessionReport",
    "default_record_dir",
    "drive",
    "replay",
]

#: where ``gac drive`` records by default: ``gac_out/drive/<time>``
DRIVE_DIR = Path("gac_out") / "drive"
#: the controllers Enter cycles through, after the one the session starts with
DEFAULT_CONTROLLERS = ("gac", "gc", "dc")
DISPLAY_HZ = 60.0
#: the viewer's camera at the start: the view of a run's video (toward the plan's end, from above)
DRIVE_VIEW = View("drive", 30.0, -32.0, True)
#: a run longer than this is ended as ``time limit`` (a session may hold many runs), s
DEFAULT_DURATION_S = 600.0
#: the share of a frame the physics may take before the frame is drawn (the rest: drawing, the viewer, sleep)
PHYSICS_SHARE = 0.8
#: the run may lag the wall clock by this much (caught up in the next frames); beyond it the run slows down, s
MAX_LAG_S = 0.2
#: the loop counts as slow in a second of wall time in which the run fell behind the clock by more than this, s
SLOW_LOST_S = 0.01
#: the slowest display: every this many frames (60 / 12 = 5 Hz)
MAX_DISPLAY_EVERY = 12
#: the display is drawn more often again when the physics could run this much faster than real time
RAISE_CAPACITY = 1.8
#: a recorded stretch shorter than this is not written (a key pressed twice), s
MIN_RUN_S = 0.05
#: how long each frame lets the viewer's render thread take its lock (to poll events and copy the scene), s
RENDER_WINDOW_S = 0.002
#: spacing of the overlay's lines, a fraction of the window's half height
LINE_STEP = 0.075
#: the hand force arrow, m per N (as in videos)
ARROW_M_PER_N = 0.01

#: the on-screen help: the keys (bottom line), and what the colours mean (the overlay's last line)
HELP_LINE = "Ctrl+right drag: move the tool   Ctrl+left drag: turn it   Enter: controller   Backspace: reset   Space: pause   End: save"
COLOURS_LINE = "tube: allowed (sigma purple to yellow)  magenta: your hand  red: hand force  yellow: nearest pose"


class NoDisplay(GacError):
    """No display to open the viewer on (``gac drive`` exits 2 and says what to do instead)."""


def default_record_dir(now: datetime | None = None) -> Path:
    """``gac_out/drive/<YYYYmmdd-HHMMSS>``."""
    return DRIVE_DIR / (now or datetime.now()).strftime("%Y%m%d-%H%M%S")


@dataclass
class DriveConfig:
    """What a session runs: the controllers, the device, the hand, and where it records."""

    controller: str = "gac"  #: the controller the session starts with
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS  #: what Enter cycles through (the first added when missing)
    device: str = "mouse"
    record: Path | None = None  #: the record folder (None: nothing is written)
    hand_stiffness: float | None = None  #: N/m (default: subject 0's)
    hand_damping: float | None = None  #: Ns/m (default: subject 0's)
    duration_s: float = DEFAULT_DURATION_S  #: time limit of one run, s
    realtime: bool = True  #: pace to the wall clock (False: as fast as it goes, for tests and benchmarks)
    states_csv: bool = True
    task_source: str = ""  #: the task as given (a library name or a file), recorded for the replay
    max_wall_s: float | None = None  #: end the session after this much wall time (None: when the person ends it)
    #: where the controllers run: auto (the task's exported C library where it can, said once), c or python
    backend: str = "auto"

    def cycle(self) -> list[str]:
        names = [self.controller, *[c for c in self.controllers if c != self.controller]]
        for n in names:
            if n not in CONTROLLERS:
                raise GacError(f"unknown controller '{n}': valid are {', '.join(CONTROLLERS)}")
        return names


class Display(Protocol):
    """What the session draws on: MuJoCo's viewer, or nothing (a headless session)."""

    def running(self) -> bool: ...

    def physics(self) -> contextlib.AbstractContextManager[Any]: ...

    def draw(self, session: DriveSession) -> None: ...

    def show(self, session: DriveSession) -> None: ...

    def close(self) -> None: ...


class NullDisplay:
    """No window: the session runs until it is ended (a device or a test drives it)."""

    def running(self) -> bool:
        return True

    def physics(self) -> contextlib.AbstractContextManager[Any]:
        return contextlib.nullcontext()

    def draw(self, session: DriveSession) -> None:
        pass

    def show(self, session: DriveSession) -> None:
        pass

    def close(self) -> None:
        pass


class HandRecorder(RunHook):
    """Run hook keeping the hand's target position per cycle (NaN: the hand was off the tool)."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float, float]] = []

    def on_reset(self, run: GuidedRun) -> None:
        self.rows = []

    def on_cycle(self, run: GuidedRun, cycle: Cycle) -> None:
        hand = getattr(run.operator, "hand", None)
        self.rows.append(tuple(hand.p) if hand is not None else (math.nan, math.nan, math.nan))

    def array(self) -> Array:
        return np.array(self.rows, float).reshape(-1, 3)


@dataclass
class Segment:
    """A stretch of a run with one controller: from cycle ``start`` of the run."""

    start: int
    controller: Controller
    speed0: int = 0
    position0: int = 0
    excess0: float = 0.0
    status: str = ""  #: why it ended (set when it does)


@dataclass
class Trial:
    """One run of the session, from a reset to the next reset, a run's end or the session's end."""

    index: int
    result: SimulationResult
    states: RecordedStates | None
    hand: Array
    anchors: list[Array]
    segments: list[Segment]
    speed_end: int
    position_end: int
    excess_end: float


@dataclass
class RecordedRun:
    """A run a session wrote: its folder, controller and what ``gac simulate`` would report of it."""

    path: Path
    controller: str
    status: str
    duration_s: float
    max_psi: float
    passive: bool | None
    path_length_m: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "path": str(self.path),
            "controller": self.controller,
            "status": self.status,
            "duration_s": self.duration_s,
            "max_psi": self.max_psi,
            "passive": self.passive,
            "path_length_m": self.path_length_m,
        }


@dataclass
class SessionReport:
    """What a session did: its runs, its real-time figures and where it wrote them."""

    task: str
    device: str
    record: Path | None
    runs: list[RecordedRun]
    wall_s: float
    simulated_s: float
    realtime_ratio: float  #: simulated time over the loop's wall time (not paused, no run ended), whole session
    min_window_ratio: float  #: the slowest second (simulated s per wall s), NaN: no full second
    capacity: float  #: simulated time over the wall time the physics took: how much faster than real time it could run
    slow_s: float  #: wall time the run fell behind the clock and was slowed down by (0: always real time), s
    events: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "device": self.device,
            "record": None if self.record is None else str(self.record),
            "runs": [r.as_dict() for r in self.runs],
            "wall_s": self.wall_s,
            "simulated_s": self.simulated_s,
            "realtime_ratio": self.realtime_ratio,
            "min_window_ratio": self.min_window_ratio,
            "capacity": self.capacity,
            "slow_s": self.slow_s,
            "events": self.events,
        }


class DriveSession:
    """A live session: the run, the person's hand and device, the pacing, the keys, the recording.

    ``device`` builds the :class:`~gac_cli.app.drive_device.HandDevice` once
    the display exists (it is given the session); None builds
    ``config.device`` (the viewer's mouse, or a SpaceMouse). ``display``:
    None is a headless session (:class:`NullDisplay`). ``on_frame(session)``
    is called once per frame holding the viewer's lock, before the physics
    (scripted input: the tests set the viewer's perturbation there).
    """

    def __init__(
        self,
        task: TaskModel,
        config: DriveConfig,
        *,
        device: Callable[[DriveSession], HandDevice] | None = None,
        display: Callable[[DriveSession], Display] | None = None,
        on_frame: Callable[[DriveSession], None] | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ):
        self.task = task
        self.config = config
        self.names = config.cycle()
        if config.device not in DEVICES:
            raise GacError(f"unknown device '{config.device}': valid are {', '.join(DEVICES)}")
        self.robot = task_robot(task)
        self.interface = interface_of(task)
        #: where the controllers run (auto resolved once: c, the task's library, or python)
        self.backend = resolve_backend(config.backend, task, self.robot, dt=self.interface.period_s)
        self.hand = DeviceHand(hand_impedance(stiffness=config.hand_stiffness, damping=config.hand_damping))
        self.states = StateRecorder() if config.states_csv else None
        self.hands = HandRecorder()
        hooks: list[RunHook] = [self.hands, *([self.states] if self.states is not None else [])]
        self.controller_name = self.names[0]
        self.run = GuidedRun(
            task,
            self._controller(self.controller_name),
            self.hand,  # the operator protocol, structurally
            duration=config.duration_s,
            hooks=hooks,
            dt=self.interface.period_s,
            delay_cycles=self.interface.delay_cycles,
        )
        self.clock = clock
        self.commands: deque[str] = deque()
        self.trials: list[Trial] = []
        self.segments: list[Segment] = []
        self.events: list[str] = []
        self.paused = False
        self.ended = False
        self.slow = False
        self.window_ratio = math.nan  #: simulated s per wall s over the last second
        self.capacity = math.nan  #: simulated s per second of physics over the last second
        self.frames = 0
        self.display_every = 1  #: the window is drawn every this many frames of the loop (1: at 60 Hz)
        self._fast_windows = 0
        self._on_frame = on_frame
        self._display_factory = display
        self._device_factory = device
        self.display: Display = NullDisplay()
        self.device: HandDevice | None = None
        self._log_file: Any = None
        self._busy = 0.0
        self._lost_s = 0.0  # wall time the run fell behind and did not catch up (the slow-downs), s
        self._idle_s = 0.0  # wall time paused or with the run ended, s
        self._loop_start: float | None = None
        self._loop_end: float | None = None
        self._window_ratios: list[float] = []
        self._trial_index = 0

    # ------------------------------------------------------------ keys and events

    def request(self, command: str) -> None:
        """Queue ``next``, ``controller:<name>``, ``reset``, ``pause`` or ``end`` (acted on before the next frame)."""
        self.commands.append(command)

    def log(self, message: str) -> None:
        """A session event: kept for ``session.json``/``session.log`` and printed to stderr."""
        line = f"[{self.run.t:8.3f} s] {message}"
        self.events.append(line)
        if self._log_file is not None:
            self._log_file.write(line + "\n")
            self._log_file.flush()
        import sys

        print(f"gac drive: {line}", file=sys.stderr, flush=True)

    # ------------------------------------------------------------ controllers

    def _controller(self, name: str) -> Controller:
        return make_backend_controller(
            self.task,
            name,
            self.backend,
            self.robot,
            delay_cycles=self.interface.delay_cycles,
            dt=self.interface.period_s,
        )

    def _new_segment(self) -> None:
        p = self.run.plant
        k = int(round(self.run.t / self.run.dt))
        self.segments.append(
            Segment(k, self.run.controller, p.velocity_limit_steps, p.position_limit_steps, p.max_position_excess_rad)
        )

    def switch_controller(self, name: str) -> None:
        """Go on with controller ``name`` from the current state: the current phase, its anchor, the current sigma*."""
        if name == self.controller_name:
            return
        run = self.run
        old = run.controller
        new = self._controller(name)
        anchor = getattr(old, "phase_anchor", None)  # where the phase began (Controller, CController)
        if anchor is None:
            anchor = np.concatenate((run.state.tool.p, run.state.tool.Q))
        sigma = None
        info = getattr(old, "info", None)
        ph = run.phase
        if info is not None and np.all(np.isfinite(info.sigma)) and len(info.sigma) == ph.m:
            sigma = np.clip(np.asarray(info.sigma, float), ph.lower, ph.upper)
        new.start_phase(ph, anchor, sigma0=sigma)
        if self.segments:
            self.segments[-1].status = f"switched to {name}"
        run.controller = new
        self.controller_name = name
        self._new_segment()
        self.log(f"controller {name} (live switch)")

    # ------------------------------------------------------------ runs

    def _start_trial(self) -> None:
        self.run.reset()
        self.segments = []
        self._new_segment()
        self._trial_index += 1
        self.log(f"run {self._trial_index}: {self.task.name} with {self.controller_name}, from q0")

    def _finish_trial(self, why: str) -> None:
        run = self.run
        if not self.segments:
            return
        if run.done:
            why = run.status
        self.segments[-1].status = why
        n = int(round(run.t / run.dt))
        if n > 0:
            result = run.result()
            result.status = why
            states = self.states.states() if self.states is not None and self.states.rows else None
            anchors = [a.copy() for a in self.states.anchors] if self.states is not None else []
            p = run.plant
            self.trials.append(
                Trial(
                    self._trial_index,
                    result,
                    states,
                    self.hands.array(),
                    anchors,
                    list(self.segments),
                    p.velocity_limit_steps,
                    p.position_limit_steps,
                    p.max_position_excess_rad,
                )
            )
        self.segments = []

    def _process(self, command: str) -> None:
        if command == "end":
            self.ended = True
        elif command == "pause":
            self.paused = not self.paused
            self.log("paused" if self.paused else "resumed")
        elif command == "reset":
            self._finish_trial("reset by the person")
            self.run.controller = self._controller(self.controller_name)
            self._start_trial()
        elif command == "next":
            names = self.names
            self.switch_controller(names[(names.index(self.controller_name) + 1) % len(names)])
        elif command.startswith("controller:"):
            name = command.split(":", 1)[1]
            if name not in CONTROLLERS:
                raise GacError(f"unknown controller '{name}'")
            if self.run.done:
                self.controller_name = name
            else:
                self.switch_controller(name)

    def on_key(self, key: int) -> None:
        """The viewer's key callback (its render thread): queue what the key asks for."""
        command = KEYS.get(int(key))
        if command is not None:
            self.request(command)

    # ------------------------------------------------------------ the loop

    def run_session(self) -> SessionReport:
        """Open the display and the device, run until ended, record; the report of the session."""
        cfg = self.config
        if cfg.record is not None:
            cfg.record.mkdir(parents=True, exist_ok=True)
            self._log_file = open(cfg.record / "session.log", "w", encoding="utf-8")
        wall0 = self.clock()
        try:
            if self._display_factory is not None:
                self.display = self._display_factory(self)
            self.device = self._make_device()
            self._start_trial()
            self._loop()
        finally:
            self._loop_end = self.clock()
            self._finish_trial("ended by the person" if not self.run.done else self.run.status)
            if self.device is not None:
                self.device.close()
            self.display.close()
            wall = self.clock() - wall0
            report = self._write(wall)
            if self._log_file is not None:
                self._log_file.close()
        return report

    def _make_device(self) -> HandDevice:
        if self._device_factory is not None:
            return self._device_factory(self)
        if self.config.device == "spacemouse":
            return SpaceMouseDevice(open_spacemouse(), clock=lambda: self.run.t, frame=self._camera_frame)
        handle = getattr(self.display, "handle", None)
        scene = getattr(self.display, "scene", None)
        if handle is None or scene is None:
            raise GacError("--device mouse needs MuJoCo's viewer (a display)")
        return MouseDevice(handle, scene.data, int(scene.model.site_bodyid[scene.tool_site]), scene.tool_site)

    def _camera_frame(self) -> Array:
        """The axes a SpaceMouse moves along: the viewer camera's right, its horizontal forward, and up."""
        cam = getattr(getattr(self.display, "handle", None), "cam", None)
        az = math.radians(float(cam.azimuth)) if cam is not None else 0.0
        forward = np.array([math.cos(az), math.sin(az), 0.0])
        right = np.cross(forward, [0.0, 0.0, 1.0])
        return np.column_stack((right, forward, [0.0, 0.0, 1.0]))

    def _loop(self) -> None:
        cfg, run = self.config, self.run
        frame = 1.0 / DISPLAY_HZ
        cycles_per_frame = max(1, int(round(frame / run.dt)))
        now = self.clock()
        base_wall, base_sim = now, run.t  # the run's time should be base_sim + (wall - base_wall)
        next_frame = now
        win_wall, win_sim, win_busy, win_lost = now, run.t, 0.0, 0.0
        start = self._loop_start = now
        while not self.ended and self.display.running():
            if cfg.max_wall_s is not None and self.clock() - start > cfg.max_wall_s:
                break
            with self.display.physics():  # the viewer does not render while the arm moves
                while self.commands:
                    trial = self._trial_index
                    self._process(self.commands.popleft())
                    if self._trial_index != trial:  # a new run starts at time 0
                        base_wall, base_sim = self.clock(), run.t
                if self._on_frame is not None:
                    self._on_frame(self)
                if self.device is not None:
                    self.hand.set_target(self.device.poll(run.state.tool))
                now = self.clock()
                if self.paused or run.done:
                    self._idle_s += now - base_wall - (run.t - base_sim) if cfg.realtime else 0.0
                    base_wall, base_sim = now, run.t
                else:
                    t0 = time.perf_counter()
                    if cfg.realtime:
                        goal = base_sim + (now - base_wall)
                        deadline = now + PHYSICS_SHARE * frame
                        while run.t < goal - 1e-9 and not run.done:
                            run.step()
                            if self.clock() > deadline:
                                break
                        if goal - run.t > MAX_LAG_S and not run.done:  # too far behind: slow down, drop nothing
                            now2 = self.clock()
                            lost = base_sim + (now2 - base_wall) - run.t
                            self._lost_s += lost
                            win_lost += lost
                            base_wall, base_sim = now2, run.t
                    else:
                        for _ in range(cycles_per_frame):
                            if run.step():
                                break
                    busy = time.perf_counter() - t0
                    self._busy += busy
                    win_busy += busy
                    if run.done:
                        self.segments[-1].status = run.status
                        self.log(f"run {self._trial_index} ended: {run.status} (Backspace: again, End: finish)")
                drawn = self.frames % self.display_every == 0
                if drawn:
                    self.display.draw(self)
            if drawn:  # between drawn frames the viewer's render thread waits at the lock (no CPU)
                self.display.show(self)
            self.frames += 1
            now = self.clock()
            if now - win_wall >= 1.0:
                if not self.paused and not run.done and run.t > win_sim:
                    self.window_ratio = (run.t - win_sim) / (now - win_wall)
                    self.capacity = (run.t - win_sim) / win_busy if win_busy > 0 else math.inf
                    self._window_ratios.append(self.window_ratio)
                    slow = cfg.realtime and win_lost > SLOW_LOST_S  # the run fell behind and was slowed down
                    if slow and not self.slow:
                        self.log(
                            f"SLOW: the loop runs at {self.window_ratio:.2f}x real time (it could run at "
                            f"{self.capacity:.2f}x; the display and the rest of the machine take the remainder); "
                            "the run slows down, no cycle is dropped"
                        )
                    elif self.slow and not slow:
                        self.log(f"real time again ({self.window_ratio:.2f}x)")
                    self.slow = slow
                    self._adapt_display(slow)
                win_wall, win_sim, win_busy, win_lost = now, run.t, 0.0, 0.0
            if cfg.realtime:
                next_frame += frame
                delay = next_frame - self.clock()
                if delay > 0:
                    time.sleep(delay)
                else:
                    next_frame = self.clock()

    def _adapt_display(self, slow: bool) -> None:
        """Draw less often when the arm cannot keep real time (the arm first, the picture second), more when it can."""
        every = self.display_every
        if slow:
            self._fast_windows = 0
            every = min(MAX_DISPLAY_EVERY, every + 1)
        elif self.capacity > RAISE_CAPACITY:
            self._fast_windows += 1
            if self._fast_windows >= 3:
                every, self._fast_windows = max(1, every - 1), 0
        if every != self.display_every:
            self.display_every = every
            self.log(f"display at {self.display_hz:.0f} Hz (the arm's loop keeps its period first)")

    @property
    def display_hz(self) -> float:
        """How often the window is drawn, Hz."""
        return DISPLAY_HZ / self.display_every

    # ------------------------------------------------------------ recording

    def _write(self, wall: float) -> SessionReport:
        cfg = self.config
        runs: list[RecordedRun] = []
        simulated = sum(len(t.result.log) * t.result.log.dt for t in self.trials)
        if cfg.record is not None:
            k = 0
            for trial in self.trials:
                for i, seg in enumerate(trial.segments):
                    end = trial.segments[i + 1].start if i + 1 < len(trial.segments) else len(trial.result.log)
                    if (end - seg.start) * trial.result.log.dt < MIN_RUN_S:
                        continue
                    k += 1
                    path = cfg.record / f"{k:02d}_{seg.controller.name}"
                    runs.append(self._write_run(path, trial, i, end))
        ratios = self._window_ratios
        stop = self._loop_end if self._loop_end is not None else self.clock()
        active = (stop - self._loop_start - self._idle_s) if self._loop_start is not None else 0.0
        report = SessionReport(
            self.task.name,
            cfg.device,
            cfg.record,
            runs,
            wall,
            simulated,
            simulated / active if active > 0 else math.nan,
            min(ratios) if ratios else math.nan,
            simulated / self._busy if self._busy > 0 else math.nan,
            self._lost_s,
            list(self.events),
        )
        if cfg.record is not None:
            summary = report.as_dict()
            summary.update(
                {
                    "task_source": cfg.task_source,
                    "controllers": self.names,
                    "hand": _hand_dict(self.hand),
                    "realtime": cfg.realtime,
                    "period_s": self.run.dt,
                }
            )
            write_atomic(cfg.record / "session.json", dump_json(summary))
        return report

    def _write_run(self, path: Path, trial: Trial, i: int, end: int) -> RecordedRun:
        seg = trial.segments[i]
        res = trial.result
        k0 = seg.start
        log = slice_log(res.log, k0, end)
        t0 = k0 * res.log.dt
        last = i + 1 == len(trial.segments)
        ctrl = seg.controller
        nxt = trial.segments[i + 1] if not last else None
        speed_end = nxt.speed0 if nxt is not None else trial.speed_end
        position_end = nxt.position0 if nxt is not None else trial.position_end
        excess_end = nxt.excess0 if nxt is not None else trial.excess_end
        status = seg.status or res.status
        result = replace(
            res,
            controller=ctrl.name,
            subject=None,
            completed=bool(res.completed and last),
            status=status,
            log=log,
            switch_times=[s - t0 for s in res.switch_times if t0 < s <= end * res.log.dt],
            saturated_steps=int(log.saturated.sum()),
            speed_limit_steps=speed_end - seg.speed0,
            position_limit_steps=position_end - seg.position0,
            max_position_excess_rad=excess_end if excess_end > seg.excess0 else 0.0,
            controller_errors=int(ctrl.errors),
            rejected_samples=int(ctrl.guard.rejected),
            start_psi=res.start_psi if k0 == 0 else float(log.psi[0]),
            person=None,
        )
        metrics = compute_metrics(result)
        safety = compute_safety(result)
        passive = is_passive(metrics, safety.storage_undefined_cycles)
        cfg = self.config
        path.mkdir(parents=True, exist_ok=True)
        log.save(
            str(path / "run.npz"),
            task=self.task.name,
            controller=ctrl.name,
            subject="person",
            seed=0,
            status=status,
            switch_times_s=result.switch_times,
            phases=result.phase_names,
            device=cfg.device,
        )
        phases_reached = int(log.phase.max()) + 1 if len(log) else 1
        anchors = np.array(trial.anchors[:phases_reached] or [np.zeros(7)], float)
        hand = trial.hand[k0:end]
        np.savez_compressed(path / "hand.npz", hand=hand, anchors=anchors)
        files = ["run.npz", "hand.npz", "metrics.json"]
        if trial.states is not None:
            states = slice_states(trial.states, k0, end, anchors)
            write_states_csv(path / "states.csv", states, ctrl.robot)
            files.append("states.csv")
        summary: dict[str, Any] = {
            "task": self.task.name,
            "task_source": cfg.task_source,
            "controller": ctrl.name,
            "subject": None,
            "operator": f"person ({cfg.device})",
            "device": cfg.device,
            "hand": _hand_dict(self.hand),
            "viewing": viewing_summary(self.task.spec.viewing),
            "backend": self.backend,
            "run_of_session": trial.index,
            "start_s": t0,  #: where this stretch began in its run (0: at q0; later: a live controller switch)
            "completed": result.completed,
            "status": status,
            "person": None,
            "switch_times_s": result.switch_times,
            "metrics": metrics.as_dict(),
            "passive": passive,
            "passivity_tolerance_J": PASSIVITY_TOLERANCE_J,
            "safety": safety.as_dict(),
            "faults": [],
            "start_psi": result.start_psi,
            "start_outside": not result.start_psi < 1.0,
            "log": str(path / "run.npz"),
            "files": files,
            "figures": [],
        }
        write_atomic(path / "metrics.json", dump_json(summary))
        return RecordedRun(path, ctrl.name, status, metrics.duration_s, metrics.max_psi, passive, metrics.path_length_m)


def _hand_dict(hand: DeviceHand) -> dict[str, float]:
    imp = hand.impedance
    return {
        "stiffness_N_m": imp.stiffness_t,
        "damping_Ns_m": imp.damping_t,
        "stiffness_r_Nm_rad": imp.stiffness_r,
        "damping_r_Nms_rad": imp.damping_r,
        "force_limit_N": imp.force_limit,
        "torque_limit_Nm": imp.torque_limit,
    }


def slice_log(log: RunLog, start: int, end: int) -> RunLog:
    """Cycles ``start:end`` of ``log`` as a log of their own: time from 0, disturbance work from 0."""
    out: dict[str, Any] = {}
    for f in fields(log):
        v = getattr(log, f.name)
        if f.name == "dt":
            out["dt"] = v
        elif isinstance(v, np.ndarray) and len(v) == len(log):
            out[f.name] = np.array(v[start:end])
        else:
            out[f.name] = v
    out["t"] = out["t"] - log.t[start] if end > start else out["t"]
    dw = out.get("disturbance_work")
    if isinstance(dw, np.ndarray) and len(dw) == end - start and len(dw):
        out["disturbance_work"] = dw - dw[0]
    return RunLog(**out)


def slice_states(states: RecordedStates, start: int, end: int, anchors: Array) -> RecordedStates:
    """Rows ``start:end`` of recorded states, time from 0."""
    cut: dict[str, Any] = {n: np.array(getattr(states, n)[start:end]) for n in RecordedStates._fields[:-1]}
    cut["t"] = cut["t"] - states.t[start]
    return RecordedStates(**cut, anchors=[a.copy() for a in anchors])


# ------------------------------------------------------------------ the viewer


def _keys() -> dict[int, str]:
    """glfw key codes -> session commands (keys MuJoCo's viewer leaves free; Backspace is its own reset, of its copy)."""
    return {257: "next", 335: "next", 259: "reset", 32: "pause", 269: "end"}  # Enter, keypad Enter, Backspace, ...


KEYS = _keys()


def display_problem() -> str | None:
    """Why no window can open here (None: a display seems to exist)."""
    from gac_cli.app.show import display_problem as problem

    return problem()


class ViewerDisplay:
    """MuJoCo's passive viewer on the task's scene, with the live overlays and the help line.

    The render thread is let through once per frame (:meth:`physics` holds the
    viewer's lock while the session steps the run), so the window is drawn at
    the session's 60 Hz and not as fast as the CPU allows.
    """

    def __init__(self, session: DriveSession, size: tuple[int, int] | None = None):
        problem = display_problem()
        if problem is not None:
            raise NoDisplay(problem)
        os.environ.setdefault("LP_NUM_THREADS", "1")  # Mesa's CPU renderer: one thread, the loop needs the other core
        try:
            import glfw

            if not glfw.init():
                raise NoDisplay(f"GLFW cannot open the display {os.environ.get('DISPLAY', '')!r}")
            import mujoco
            import mujoco.viewer
        except ImportError as exc:
            raise NoDisplay(f"MuJoCo's viewer is not available ({exc})") from exc
        from gac_cli.analysis.render import frame_camera, task_scene, view_azimuth

        self._mujoco = mujoco
        task = session.task
        self.scene = task_scene(task)
        self.scene.model.vis.quality.shadowsize = 0  # shadows double the cost of a frame on a CPU renderer
        self.scene.model.light_castshadow[:] = 0
        self.scene.emphasise(0)
        self._phase = 0
        self._full_sync = True
        self._lock: Any = None
        before = set(threading.enumerate())
        self.handle = mujoco.viewer.launch_passive(
            self.scene.model, self.scene.data, key_callback=session.on_key, show_left_ui=False, show_right_ui=False
        )
        #: the viewer's own thread: joined on close (glfw's atexit terminate must not run under its teardown)
        self._threads = [t for t in threading.enumerate() if t not in before]
        pts = np.vstack([g.plan for g in self.scene.geometry] + [self.scene.tool_pose().p[None, :]])
        c = pts.mean(axis=0)
        pts = np.vstack((pts, c + 0.06 * np.eye(3), c - 0.06 * np.eye(3)))
        viewport = size or (1280, 800)  # the window's aspect (MuJoCo opens it at 2/3 of the screen)
        fovy = float(self.scene.model.vis.global_.fovy)
        plans = np.vstack([g.plan for g in self.scene.geometry])
        az = view_azimuth(DRIVE_VIEW, pts, plans[0], plans[-1], self.scene.data.xpos[1])  # as a run's video
        cam = frame_camera(pts, DRIVE_VIEW, viewport[0], viewport[1], fovy, margin=1.3, azimuth=az, min_distance=0.5)
        with self.handle.lock():
            for flag in ("mjVIS_PERTFORCE", "mjVIS_PERTOBJ", "mjVIS_SELECT"):  # the hand is drawn by gac instead
                self.handle.opt.flags[int(getattr(mujoco.mjtVisFlag, flag))] = 0
            h = self.handle.cam
            h.type = mujoco.mjtCamera.mjCAMERA_FREE
            h.lookat[:] = cam.lookat
            h.distance, h.azimuth, h.elevation = cam.distance, cam.azimuth, cam.elevation
        self._help_shown = False

    def running(self) -> bool:
        return bool(self.handle.is_running())

    @contextlib.contextmanager
    def physics(self) -> Iterator[None]:
        if self._lock is None:  # held across the physics cycles; released in show(), after the frame is drawn
            self._lock = self.handle.lock()
            self._lock.__enter__()
        yield

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.__exit__(None, None, None)
            self._lock = None

    def draw(self, session: DriveSession) -> None:
        """Holding the lock: the plant's joints into the scene, the overlays into the viewer's user scene."""
        mj = self._mujoco
        run = session.run
        st = run.state
        if run.phase_index != self._phase:
            self._phase = run.phase_index
            self.scene.emphasise(self._phase)
            self._full_sync = True
        d = self.scene.data
        d.qpos[:] = st.q
        d.qvel[:] = 0.0
        mj.mj_kinematics(self.scene.model, d)
        d.xfrc_applied[:] = 0.0  # MuJoCo's perturbation force goes here, in the viewer's copy, never to the plant
        scn = self.handle.user_scn
        scn.ngeom = 0
        tool = np.asarray(st.tool.p, float)
        info = getattr(run.controller, "info", None)
        tracker = getattr(run.controller, "tracker", None)
        if info is not None and tracker is not None and np.all(np.isfinite(info.sigma)):
            try:
                pose = run.phase.desired(np.asarray(info.sigma, float), tracker.anchor)
                R = _rot(np.asarray(pose.Q, float) / np.linalg.norm(pose.Q))
                _sphere(scn, pose.p, 0.009, (1.0, 0.85, 0.1, 1.0))
                for k, c in enumerate(((0.9, 0.1, 0.1, 1), (0.1, 0.75, 0.1, 1), (0.15, 0.3, 1.0, 1))):
                    _line(scn, pose.p, pose.p + 0.03 * R[:, k], 0.0015, c)
            except Exception:  # an overlay only: a pose that cannot be drawn this frame is left out, the run goes on
                pass
        hand = session.hand.hand
        if hand is not None:
            _sphere(scn, hand.p, 0.007, (0.85, 0.1, 0.75, 1.0))
            _line(scn, hand.p, tool, 0.002, (0.85, 0.1, 0.75, 1.0))
        f = session.hand.last_wrench[:3]
        n = float(np.linalg.norm(f))
        if n > 0.05:
            _line(scn, tool, tool + min(n * ARROW_M_PER_N, 0.25) * f / n, 0.005, (1.0, 0.15, 0.05, 1.0), arrow=True)
        self._labels(scn, overlay_lines(session))

    def _labels(self, scn: Any, lines: list[str]) -> None:
        """``lines`` at the top left of the window: label geoms just in front of the camera (no waiting on the
        render thread, unlike the viewer's text overlays)."""
        from gac_cli.analysis.render import camera_axes

        mj = self._mujoco
        cam = self.handle.cam
        ax = camera_axes(cam)
        eye = np.asarray(cam.lookat, float) - float(cam.distance) * ax.forward
        vp = self.handle.viewport
        aspect = vp.width / vp.height if vp is not None and vp.height > 0 else 1.6
        ty = math.tan(math.radians(float(self.scene.model.vis.global_.fovy)) / 2)
        depth = 0.5 * float(cam.distance)
        for i, text in enumerate(lines):
            if scn.ngeom >= scn.maxgeom:
                return
            sx, sy = -0.97, 0.93 - LINE_STEP * i
            p = eye + depth * (ax.forward + sx * ty * aspect * ax.right + sy * ty * ax.up)
            g = scn.geoms[scn.ngeom]
            mj.mjv_initGeom(g, mj.mjtGeom.mjGEOM_LABEL, np.zeros(3), p, np.eye(3).ravel(),
                            np.array([1, 1, 1, 1], np.float32))  # fmt: skip
            g.label = text[:99]
            scn.ngeom += 1

    def show(self, session: DriveSession) -> None:
        """Release the render thread for one frame: sync the scene and the texts."""
        self._release()
        self.handle.sync(state_only=not self._full_sync)
        self._full_sync = False
        if not self._help_shown:  # set_texts waits for the render thread: the static help line only, once
            self.handle.set_texts(_help_texts(self._mujoco))
            self._help_shown = True
        time.sleep(RENDER_WINDOW_S)  # the render thread takes the lock: it polls the events and copies the scene
        self._lock = self.handle.lock()  # then renders unlocked, and waits at the lock until the next frame
        self._lock.__enter__()

    def close(self) -> None:
        self._release()
        with contextlib.suppress(Exception):
            self.handle.close()
        for t in self._threads:  # the window is destroyed in that thread: wait for it
            t.join(timeout=10.0)


def _rot(Q: Array) -> Array:
    import mujoco

    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(Q, float))
    return m.reshape(3, 3)


def _sphere(scn: Any, p: Array, r: float, rgba: tuple[float, ...]) -> None:
    import mujoco

    if scn.ngeom >= scn.maxgeom or not np.all(np.isfinite(p)):
        return
    mujoco.mjv_initGeom(
        scn.geoms[scn.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.array([r, 0, 0]), np.asarray(p, float),
        np.eye(3).ravel(), np.asarray(rgba, np.float32),
    )  # fmt: skip
    scn.ngeom += 1


def _line(scn: Any, a: Array, b: Array, r: float, rgba: tuple[float, ...], arrow: bool = False) -> None:
    import mujoco

    if scn.ngeom >= scn.maxgeom or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return
    if float(np.linalg.norm(np.asarray(b) - np.asarray(a))) < 1e-6:
        return
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                        np.asarray(rgba, np.float32))  # fmt: skip
    kind = mujoco.mjtGeom.mjGEOM_ARROW if arrow else mujoco.mjtGeom.mjGEOM_CAPSULE
    mujoco.mjv_connector(g, kind, r, np.asarray(a, float), np.asarray(b, float))
    scn.ngeom += 1


def overlay_lines(session: DriveSession) -> list[str]:
    """The live overlay: controller, phase, sigma*, psi*, the hand force, time, real-time ratio, state (one a line)."""
    run = session.run
    info = getattr(run.controller, "info", None)
    psi = float(info.psi) if info is not None else math.nan
    sigma = ", ".join(f"{s:.3f}" for s in np.asarray(info.sigma, float)) if info is not None else "-"
    force = float(np.linalg.norm(session.hand.last_wrench[:3]))
    where = "inside the tube" if psi < 1.0 else "OUTSIDE the tube" if math.isfinite(psi) else ""
    rt = session.window_ratio
    lines = [
        f"controller  {session.controller_name.upper()}   (Enter: {' > '.join(session.names)})",
        f"phase  {run.phase.name} ({run.phase_index + 1}/{len(run.world.phases)})   sigma*  {sigma}",
        f"psi*  {psi:.3f}  {where}",
        f"hand force  {force:.1f} N   t = {run.t:.2f} s   display {session.display_hz:.0f} Hz",
        "real time  -"
        if not math.isfinite(rt)
        else f"real time  {rt:.2f}x   (the loop could run at {session.capacity:.1f}x)",
    ]
    lines.append(COLOURS_LINE)
    if session.slow:
        lines.append(f"SLOW: {rt:.2f}x real time, the loop cannot keep up (the run slows down)")
    if session.paused:
        lines.append("PAUSED (Space: resume)")
    elif run.done:
        lines.append(f"run ended: {run.status}   (Backspace: again, End: finish and save)")
    return lines


def _help_texts(mujoco: Any) -> list[tuple[int, int, str, str]]:
    return [(int(mujoco.mjtFontScale.mjFONTSCALE_100), int(mujoco.mjtGridPos.mjGRID_BOTTOMLEFT), HELP_LINE, "")]


# ------------------------------------------------------------------ entry points


def drive(
    task: TaskModel,
    config: DriveConfig,
    *,
    on_frame: Callable[[DriveSession], None] | None = None,
    device: Callable[[DriveSession], HandDevice] | None = None,
    headless: bool = False,
) -> SessionReport:
    """Run a live session on ``task`` in MuJoCo's viewer (``headless``: without a window, a device drives it).

    Raises :class:`NoDisplay` when no window can open (``gac drive`` exits 2),
    GacError for a missing SpaceMouse driver or an unknown controller.
    """
    if not headless:
        problem = display_problem()
        if problem is not None:
            raise NoDisplay(problem)
    session = DriveSession(task, config, device=device, display=None if headless else ViewerDisplay, on_frame=on_frame)
    return session.run_session()


def replay(run_dir: Path, video: Path, size: tuple[int, int] = (640, 480)) -> tuple[Path, Any]:
    """Render a recorded run (a folder with ``run.npz``, or a session folder: its runs side by side) to ``video``."""
    from gac_cli.analysis.video import FPS, RunFrames, render_video, require_video
    from gac_cli.task import load_task
    from gac_cli.taskfile.library import resolve_task

    out = require_video(video, size)
    run_dir = Path(run_dir)
    if (run_dir / "run.npz").exists():
        dirs = [run_dir]
    elif (run_dir / "session.json").exists():
        session = json.loads((run_dir / "session.json").read_text(encoding="utf-8"))
        dirs = [Path(r["path"]) for r in session.get("runs", [])]
        dirs = [d if d.is_absolute() or d.exists() else run_dir / d.name for d in dirs]
        if not dirs:
            raise GacError(f"{run_dir}: the session recorded no run")
    else:
        raise GacError(f"{run_dir}: neither a recorded run (run.npz) nor a recorded session (session.json)")
    frames, task = [], None
    for d in dirs:
        meta = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
        if task is None:
            source = meta.get("task_source") or meta["task"]
            task = load_task(resolve_task(source))
        with np.load(d / "run.npz") as z:
            t, q, ph, sig, psi, x, w = (
                np.array(z[k]) for k in ("t", "q", "phase", "sigma", "psi", "x", "wrench_operator")
            )
            dt = float(z["dt"])
        with np.load(d / "hand.npz") as z:
            hand, anchors = np.array(z["hand"]), np.array(z["anchors"])
        n = len(t)
        if n == 0:
            continue
        idx = np.unique(np.searchsorted(t, np.arange(0.0, n * dt, 1.0 / FPS) - 1e-9).clip(0, n - 1))
        label = f"{meta['task']} / {meta['controller'].upper()} / {meta.get('operator', 'person')}"
        frames.append(
            RunFrames(
                float(FPS), t[idx], q[idx], ph[idx].astype(np.int64), sig[idx], psi[idx], x[idx], w[idx], hand[idx],
                [Pose(a[:3].copy(), a[3:].copy()) for a in anchors], n * dt, str(meta.get("status", "")), label,
            )
        )  # fmt: skip
    if task is None or not frames:
        raise GacError(f"{run_dir}: nothing to render")
    report = render_video(task, frames, out, size)
    return out, report
