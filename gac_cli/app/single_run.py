"""``gac simulate``: one guided run, its summary, log and figures (no command line in here)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gac_cli.analysis.metrics import PASSIVITY_TOLERANCE_J, Metrics, compute_metrics, compute_safety, is_passive
from gac_cli.app.output import dump_json, write_atomic
from gac_cli.controllers.dissipative import DEFAULT_DC_VARIANT, DCParameters
from gac_cli.export.controller import make_backend_controller, resolve_backend
from gac_cli.export.record import StateRecorder, write_states_csv
from gac_cli.robot.arm import task_robot
from gac_cli.sim.faults import Faults
from gac_cli.sim.human import DEFAULT_OPERATOR, SubjectParams
from gac_cli.sim.run import SimulationResult, simulate
from gac_cli.task.model import TaskModel
from gac_cli.taskfile.schema import viewing_summary


@dataclass
class RunReport:
    """A finished run: its result, metrics, and the files written."""

    result: SimulationResult
    metrics: Metrics
    summary: dict[str, Any]  #: the JSON shape of ``gac simulate --json`` (docs/cli.md)
    files: list[Path]

    @property
    def diverged(self) -> bool:
        """The run stopped on numerical trouble."""
        return self.result.status.startswith("diverged")


def run_single(
    task: TaskModel,
    controller: str,
    subject: SubjectParams,
    *,
    seed: int = 0,
    duration: float | None = None,
    solver: str | None = None,
    out: Path | None = None,
    plot: bool = False,
    progress: Callable[[float], None] | None = None,
    video: Path | None = None,
    video_size: tuple[int, int] = (640, 480),
    operator: str = DEFAULT_OPERATOR,
    backend: str = "auto",
    states_csv: bool = False,
    faults: Faults | None = None,
    dc_variant: str = DEFAULT_DC_VARIANT,
    delay_cycles: int | None = None,
) -> RunReport:
    """Simulate ``controller`` on ``task`` with ``subject`` as the operator model ``operator``.

    Writes ``out/run.npz``, ``summary.json`` (and figures); nothing is written when ``out`` is None.
    ``backend``: ``auto`` (``c`` where the task's library can run it, else ``python``, said once), ``python``
    (gac_cli.controllers, the reference) or ``c`` (the task's exported library, docs/export.md); the summary's
    ``backend`` is the one that ran;
    ``states_csv``: also write ``out/states.csv``, what the controller read and commanded each cycle
    (the input of an exported library's ``example``). ``faults``: the loop's conditions
    (:class:`~gac_cli.sim.faults.Faults`; the controller's model errors are applied to its robot model).
    ``delay_cycles``: the actuation delay the controller is told, cycles (None: the arm's interface's; the plant
    delays as much plus ``faults.plant.extra_delay_cycles``). ``dc_variant``: the form of DC's law when
    ``controller`` is ``dc`` (a name of ``DC_VARIANTS``, docs/dc_baseline.md; UnknownNameError for another name).
    ``video`` (.mp4 or .gif) renders the run offscreen afterwards at ``video_size`` (needs the
    ``video`` extra, checked before the run: :func:`gac_cli.analysis.video.require_video`).
    """
    recorder = None
    if video is not None:
        from gac_cli.analysis.video import FrameRecorder, require_video

        require_video(video, video_size)
        recorder = FrameRecorder(label=f"{task.name} / {controller.upper()} / subject {subject.index}")
    faults = faults if faults is not None else Faults()
    robot = faults.model.apply(task_robot(task))
    dc = DCParameters(variant=dc_variant) if controller == "dc" and dc_variant != DEFAULT_DC_VARIANT else None
    backend = resolve_backend(backend, task, robot, dt=faults.plant.period_s, solver=solver)  # auto: c where it can
    ctrl = make_backend_controller(
        task, controller, backend, robot, solver=solver, dt=faults.plant.period_s, dc=dc, delay_cycles=delay_cycles
    )
    hooks: list[Any] = [recorder] if recorder is not None else []
    states = StateRecorder() if states_csv and out is not None else None
    if states is not None:
        hooks.append(states)
    result = simulate(
        task,
        ctrl,
        subject,
        operator=operator,
        seed=seed,
        duration=duration,
        progress=progress,
        hooks=hooks,
        faults=faults,
        delay_cycles=delay_cycles,
    )
    metrics = compute_metrics(result)
    safety = compute_safety(result)
    summary: dict[str, Any] = {
        "task": task.name,
        "controller": ctrl.name,
        "subject": subject.index,
        "seed": seed,
        "operator": operator,
        "viewing": viewing_summary(task.spec.viewing),  # how the person saw the task (docs/viewing.md)
        "backend": backend,
        "loop": result.loop,  # where the cycles ran: c (sim/loop.c) or python (the same log)
        **({"dc_variant": dc_variant} if controller == "dc" else {}),
        "completed": result.completed,
        "status": result.status,
        # the person's own account: when they believed they were done, whether they said so, why they gave up
        "person": None if result.person is None else result.person.as_dict(),
        "switch_times_s": result.switch_times,
        "metrics": metrics.as_dict(),
        # None: no data (fewer than two cycles); False too when the storage is undefined in some cycle
        "passive": is_passive(metrics, safety.storage_undefined_cycles),
        "passivity_tolerance_J": PASSIVITY_TOLERANCE_J,
        "safety": safety.as_dict(),  # docs/safety.md
        "faults": list(faults.specs),
        "start_psi": result.start_psi,  # >= 1: the start is outside the tube (gac validate rejects the task)
        "start_outside": not result.start_psi < 1.0,
        "wall_time_s": result.wall_time_s,
        "log": None,
        "figures": [],
    }
    files: list[Path] = []
    if video is not None and recorder is not None:
        from gac_cli.analysis.video import render_video

        rendered = render_video(task, [recorder.frames()], video, video_size)
        summary["video"] = rendered.as_dict()
        files.append(rendered.path)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        log_path = out / "run.npz"
        result.log.save(
            str(log_path),
            task=task.name,
            controller=ctrl.name,
            subject=subject.index,
            seed=seed,
            status=result.status,
            switch_times_s=result.switch_times,
            phases=result.phase_names,
        )
        summary["log"] = str(log_path)
        files.append(log_path)
        if states is not None and states.rows:
            csv_path = write_states_csv(out / "states.csv", states.states(), robot)
            summary["states_csv"] = str(csv_path)
            files.append(csv_path)
        if plot:
            from gac_cli.analysis.plots import plot_run

            figures = plot_run(task, result, out)
            summary["figures"] = [str(p) for p in figures]
            files.extend(figures)
        summary_path = out / "summary.json"
        write_atomic(summary_path, dump_json(summary))
        files.append(summary_path)
    return RunReport(result, metrics, summary, files)
