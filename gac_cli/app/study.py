"""A study turned into runs: its cells, the setup of each cell, and one run (no executor, no output in here).

A *cell* is one combination of axis values (:mod:`gac_cli.taskfile.study`).
Its setup is the world's task (with the parameter overrides), the
controller's model (the world, then the model-only constants and the rigid
model error), DC's parameters, the subjects' trait overrides and the start
joints. A *run* is one cell x seed x subject x controller x operator model;
:func:`execute` runs one and returns its row for the results table. It is a
top-level function of plain data (the study's and the task's file TEXT
travel with it), so any executor can ship it: a process pool, or a Dask
worker on another machine that has only ``pip install gac[cluster]``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gac_cli.analysis.metrics import compute_metrics
from gac_cli.controllers import CONTROLLERS
from gac_cli.controllers.dissipative import DC_VARIANTS, DEFAULT_DC_VARIANT, DCParameters
from gac_cli.errors import GacError, Location, Problem, TaskFileError, UnknownNameError
from gac_cli.pose import Pose
from gac_cli.robot.arm import interface_of, task_robot
from gac_cli.robot.ik import solve_ik
from gac_cli.sim.human import DEFAULT_OPERATOR, OPERATORS, SubjectParams, sample_population
from gac_cli.sim.operator_native import make_operator as make_native_operator
from gac_cli.sim.run import simulate
from gac_cli.task.model import TaskModel, build_task
from gac_cli.task.transform import PHASE_FIELDS, RigidTransform, constant_value, transform_task, with_overrides
from gac_cli.taskfile.library import resolve_task
from gac_cli.taskfile.loader import load_task_text, read_file_text
from gac_cli.taskfile.study import ModelConstant, ModelRotation, ModelTranslation, Parameter, StudyFile, load_study_text

BASE = "base"  #: the ``varied`` value of the cell where no axis is changed


@dataclass(frozen=True)
class Cell:
    """One combination of axis values; ``values[name]`` is None where the axis keeps its base."""

    index: int
    values: dict[str, Any]
    varied: str  #: the axis changed (one-at-a-time), ``base``, or ``grid``


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs, as plain data (picklable, self-contained)."""

    run_id: str
    study_text: str
    study_file: str
    task_text: str
    task_file: str
    cell: int
    seed: int
    subject: int
    controller: str
    operator: str
    #: where the controller runs: auto (c where the exported library can run the cell), c or python (docs/export.md)
    backend: str = "auto"
    #: the form of DC's law when ``controller`` is ``dc`` (``DC_VARIANTS``; ``gac compare --dc-variant``)
    dc_variant: str = DEFAULT_DC_VARIANT


@dataclass
class Study:
    """A loaded study: the validated file, its task, and the texts that travel with its runs."""

    spec: StudyFile
    file: str
    text: str
    task: TaskModel
    task_file: str
    task_text: str

    @property
    def key(self) -> str:
        """A hash of the study and task texts: the identity of a study's results."""
        return text_key(self.text, self.task_text)

    def cells(self) -> list[Cell]:
        """The study's cells (see :func:`cells_of`)."""
        return cells_of(self.spec)

    def runs(self) -> list[RunSpec]:
        """Every run, in the canonical order of the results table (cell, seed, operator, subject, controller)."""
        out = []
        for cell in self.cells():
            for seed in self.spec.seeds:
                for op in self.spec.operators:
                    for subj in self.spec.subject_indices:
                        for ctrl in self.spec.controllers:
                            run_id = f"c{cell.index:03d}-s{seed}-{op}-i{subj:03d}-{ctrl}"
                            out.append(RunSpec(run_id, self.text, self.file, self.task_text, self.task_file,
                                               cell.index, seed, subj, ctrl, op))  # fmt: skip
        return out


def text_key(*texts: str) -> str:
    """A short hash of some texts."""
    return hashlib.sha256("\0".join(texts).encode()).hexdigest()[:16]


def cells_of(spec: StudyFile) -> list[Cell]:
    """The cells: one ``base`` cell plus each axis value alone (``one-at-a-time``), or every combination (``grid``).

    With no axes there is one cell, the base (``gac compare``).
    """
    axes = spec.axes
    base = dict.fromkeys((a.name for a in axes), None)
    if not axes:
        return [Cell(0, {}, BASE)]
    if spec.combine == "grid":
        combos = itertools.product(*[a.values for a in axes])
        return [Cell(i, dict(zip(base, combo, strict=True)), "grid") for i, combo in enumerate(combos)]
    cells = [Cell(0, dict(base), BASE)]
    for a in axes:
        for v in a.values:
            cells.append(Cell(len(cells), {**base, a.name: v}, a.name))
    return cells


def load_study(path: str | Path) -> Study:
    """Read a study file and its task; TaskFileError (located) or UnknownNameError for what is wrong."""
    text = read_file_text(path)
    return study_from_text(text, str(path))


def study_from_text(text: str, file: str, task_text: str | None = None, task_file: str | None = None) -> Study:
    """The study of ``text``; its task is read from disk unless its text is given (a worker's case)."""
    spec, smap = load_study_text(text, file)
    if task_text is None:
        task_file = str(_task_path(spec.task, file))
        task_text = read_file_text(task_file)
    task_spec, task_smap = load_task_text(task_text, task_file or spec.task)
    task = build_task(task_spec, task_smap)
    problems = _check_names(spec, task, smap)
    if problems:
        raise TaskFileError(problems)
    return Study(spec, file, text, task, task_file or spec.task, task_text)


def _task_path(task: str, study_file: str) -> Path:
    """A task named in a study: a path relative to the study file, else a library name."""
    rel = Path(study_file).parent / task
    if task.endswith((".yaml", ".yml")) and rel.is_file():
        return rel
    return resolve_task(task)


def controller_and_variant(name: str) -> tuple[str, str | None]:
    """``"dc:dissipative"`` -> ``("dc", "dissipative")``: a study compares DC's variants as controllers of their own
    (docs/studies.md); a plain name has no variant (None)."""
    head, sep, tail = name.partition(":")
    return (head, tail) if sep else (name, None)


def _check_names(spec: StudyFile, task: TaskModel, smap: Any) -> list[Problem]:
    """Located problems for unknown controllers, operator models, constants and parameter targets."""
    problems = []

    def bad(path: tuple[Any, ...], exc: GacError) -> None:
        problems.append(Problem(str(exc), smap.locate(path)))

    for i, c in enumerate(spec.controllers):
        name, variant = controller_and_variant(c)
        if name not in CONTROLLERS:
            bad(
                ("controllers", i), UnknownNameError("controller", c, [*CONTROLLERS, *(f"dc:{v}" for v in DC_VARIANTS)])
            )
        elif variant is not None and (name != "dc" or variant not in DC_VARIANTS):
            valid = [f"dc:{v}" for v in DC_VARIANTS]
            bad(("controllers", i), UnknownNameError("controller with a DC variant", c, valid))
    for i, o in enumerate(spec.operators):
        if o != "default" and o not in OPERATORS:
            bad(("operators", i), UnknownNameError("operator model", o, ["default", *OPERATORS]))
    for i, axis in enumerate(spec.axes):
        try:
            if isinstance(axis, ModelRotation):
                constant_value(task, axis.axis)
                constant_value(task, axis.point)
            elif isinstance(axis, ModelConstant):
                if axis.constant not in task.spec.constants:
                    raise UnknownNameError("constant", axis.constant, task.spec.constants, f"of task '{task.name}'")
            elif isinstance(axis, Parameter):
                split_target(axis.target, task)
        except GacError as exc:
            bad(("axes", i), exc)
    return problems


def split_target(target: str, task: TaskModel) -> tuple[str, str]:
    """``(group, key)`` of a parameter target: group ``phase``, ``dc``, ``operator`` or ``environment``.

    Raises UnknownNameError listing what would be valid.
    """
    head, _, rest = target.partition(".")
    phase_names = [p.name for p in task.phases]
    if target in PHASE_FIELDS:
        return "phase", target
    if head in phase_names and rest in PHASE_FIELDS:
        return "phase", target
    if head == "dc":
        fields = [f.name for f in dataclasses.fields(DCParameters) if f.name != "variant"]  # the numbers
        if rest not in fields:
            raise UnknownNameError("DC parameter", rest, fields)
        return "dc", rest
    if head == "operator":
        traits = [f.name for f in dataclasses.fields(SubjectParams) if f.name not in ("index", "seed")]
        if rest not in traits:
            raise UnknownNameError("operator trait", rest, traits)
        return "operator", rest
    if head == "environment":
        obj, _, fld = rest.partition(".")
        objects = {next(iter(item.model_dump().values()))["name"] for item in task.spec.environment}
        if obj not in objects or not fld:
            raise UnknownNameError("environment object (environment.OBJECT.FIELD)", obj, sorted(objects))
        return "environment", rest
    valid = [
        *PHASE_FIELDS,
        *(f"{p}.gains.k" for p in phase_names),
        "dc.FIELD",
        "operator.TRAIT",
        "environment.OBJECT.FIELD",
    ]
    # a known field under the wrong group (gains.rm for bounds.rm): suggest by the last part, not by spelling
    leaf = target.rsplit(".", 1)[-1]
    same = [v for v in PHASE_FIELDS if v.rsplit(".", 1)[-1] == leaf]
    raise UnknownNameError("parameter target", target, valid, suggestion=same[0] if same else None)


# ----------------------------------------------------------------- a cell


@dataclass
class CellSetup:
    """What one cell changes: the world, the controller's model, DC, the subjects, the start."""

    world: TaskModel
    model: TaskModel
    dc: dict[str, float]
    traits: dict[str, float]
    q0: np.ndarray | None  #: start joints (None: the task's q0)
    start_error: str = ""  #: why the model's start pose is out of reach (the cell's runs report it)


def setup_cell(study: Study, cell: Cell) -> CellSetup:
    """Apply the cell's axis values to the study's task (see the module docstring)."""
    task = study.task
    phases: dict[str, Any] = {}
    environment: dict[str, Any] = {}
    dc: dict[str, float] = {}
    traits: dict[str, float] = {}
    constants: dict[str, Any] = {}
    transforms: list[RigidTransform] = []
    for axis in study.spec.axes:
        v = cell.values.get(axis.name)
        if v is None:
            continue
        if isinstance(axis, ModelTranslation):
            d = np.asarray(axis.direction, float)
            transforms.append(RigidTransform(translation=tuple((float(v) * d / np.linalg.norm(d)).tolist())))
        elif isinstance(axis, ModelRotation):
            ax = constant_value(task, axis.axis)
            transforms.append(RigidTransform(axis=tuple(ax.tolist()), angle_rad=math.radians(float(v)),
                                             point=tuple(constant_value(task, axis.point).tolist())))  # fmt: skip
        elif isinstance(axis, ModelConstant):
            constants[axis.constant] = v
        else:
            group, key = split_target(axis.target, task)
            if group == "phase":
                head, _, rest = key.partition(".")
                if key in PHASE_FIELDS:
                    phases[key] = v
                else:
                    phases.setdefault(head, {})[rest] = v
            elif group == "dc":
                dc[key] = float(v)
            elif group == "operator":
                traits[key] = float(v)
            else:
                environment[key] = v
    world = with_overrides(task, phases=phases, environment=environment) if (phases or environment) else task
    model = with_overrides(world, constants=constants, name=f"{task.name} (model)") if constants else world
    if transforms:
        model = transform_task(model, _compose(transforms), name=f"{task.name} (model)")
    q0, why = None, ""
    if model is not world and study.spec.start == "model":
        q0, why = model_start(world, model)
    return CellSetup(world, model, dc, traits, q0, why)


def _compose(transforms: Sequence[RigidTransform]) -> Any:
    from gac_cli.task.transform import ComposedTransform

    return transforms[0] if len(transforms) == 1 else ComposedTransform(tuple(transforms))


def model_start(world: TaskModel, model: TaskModel) -> tuple[np.ndarray | None, str]:
    """Joints at the model's xd(sigma0), by IK from the task's q0; (None, why) when out of reach."""
    robot = task_robot(world)
    q_task = np.radians(world.spec.robot.q0_deg)
    x = robot.fk(q_task)
    ph = model.phases[0]
    target = ph.desired(ph.sigma0, np.concatenate((x.p, x.Q)))
    ik = solve_ik(robot, Pose(target.p, target.Q / np.linalg.norm(target.Q)), q_task)
    if not ik.success:
        return None, f"the model's start pose xd(sigma0) is out of reach (IK error {ik.position_error_m:.2e} m)"
    return ik.q, ""


# ----------------------------------------------------------------- a run

_STUDIES: dict[str, Study] = {}
_CELLS: dict[tuple[str, int], CellSetup] = {}


def _study_of(spec: RunSpec) -> Study:
    key = text_key(spec.study_text, spec.task_text)
    if key not in _STUDIES:
        _STUDIES[key] = study_from_text(spec.study_text, spec.study_file, spec.task_text, spec.task_file)
    return _STUDIES[key]


def cell_setup(study: Study, index: int) -> CellSetup:
    """The setup of cell ``index``, built once per process."""
    key = (study.key, index)
    if key not in _CELLS:
        _CELLS[key] = setup_cell(study, study.cells()[index])
    return _CELLS[key]


def execute(spec: RunSpec, keep_path: bool = False) -> dict[str, Any]:
    """Run one run and return its row (never raises for a run that fails: the row's status says why).

    ``keep_path``: also return the tool pose every 10 ms (``path_x``, ``path_phase``) and the
    phase switch times (``switch_times``), for ``gac compare``'s figures (not part of the table).
    """
    t0 = time.perf_counter()
    study = _study_of(spec)
    cell = study.cells()[spec.cell]
    law, own_variant = controller_and_variant(spec.controller)  # "dc:VARIANT" names a DC variant in a study
    variant = own_variant if own_variant is not None else spec.dc_variant
    row: dict[str, Any] = {
        "run_id": spec.run_id,
        "cell": cell.index,
        "varied": cell.varied,
        **{name: _plain(v) for name, v in cell.values.items()},
        "seed": spec.seed,
        "subject": spec.subject,
        "controller": spec.controller,
        "operator": spec.operator,
        "backend": spec.backend,
        **({"dc_variant": variant} if law == "dc" else {}),
    }
    try:
        setup = cell_setup(study, spec.cell)
        if setup.start_error:
            return {**row, "status": f"error: {setup.start_error}", "completed": False, "wall_time_s": 0.0}
        subject = sample_population(spec.subject + 1, spec.seed)[spec.subject]
        if setup.traits:
            subject = dataclasses.replace(subject, **setup.traits)  # type: ignore[arg-type]  # float traits
        robot = task_robot(setup.model)
        own_dc = law == "dc" and (bool(setup.dc) or variant != DEFAULT_DC_VARIANT)
        dc = DCParameters(**setup.dc, variant=variant) if own_dc else None
        # the model's controller (for the c backend its exported library; the world's objects are its contact sensor)
        from gac_cli.export.controller import make_backend_controller, resolve_backend
        from gac_cli.sim.environment import objects_from_spec

        contacts = {o.name: o for o in objects_from_spec(setup.world.spec.environment)}
        backend = resolve_backend(spec.backend, setup.model, robot)  # auto: c where the library can run the cell
        row["backend"] = backend
        ctrl: Any = make_backend_controller(setup.model, law, backend, robot, contacts=contacts, dc=dc)
        op_name = DEFAULT_OPERATOR if spec.operator == "default" else spec.operator
        operator = make_native_operator(op_name, subject, dt=interface_of(setup.world).period_s)  # C where it can
        model = None if setup.model is setup.world else setup.model
        duration = study.spec.duration_s
        result = simulate(setup.world, ctrl, subject, model=model, operator=operator, seed=spec.seed,
                          duration=duration, q0=setup.q0)  # fmt: skip
        metrics = compute_metrics(result).as_dict()
        row.update(status=result.status, completed=result.completed, **metrics)
        row.update(person_fields(result.person))
        if keep_path:
            row.update(path_x=result.log.x[::10].copy(), path_phase=result.log.phase[::10].copy(),
                       switch_times=list(result.switch_times))  # fmt: skip
    except (GacError, ValueError, RuntimeError, FloatingPointError) as exc:  # a run that cannot run is a row
        row.update(status=f"error: {type(exc).__name__}: {exc}", completed=False)
    row["wall_time_s"] = time.perf_counter() - t0
    return row


#: The person's own account of a run's end in a study row (docs/operator.md, "Done, and giving up"): when they
#: first believed they were done (s, NaN: never), whether they said so, why they gave up ("" if they did not)
PERSON_COLUMNS = ["believed_done_s", "declared_done", "abandon_reason"]


def person_fields(person: Any) -> dict[str, Any]:
    """The :data:`PERSON_COLUMNS` of a run's :class:`~gac_cli.sim.run.PersonReport` (None: an operator that keeps none)."""
    if person is None:
        return {"believed_done_s": float("nan"), "declared_done": False, "abandon_reason": ""}
    done = person.believed_done_s
    return {
        "believed_done_s": float("nan") if done is None else float(done),
        "declared_done": bool(person.declared_done),
        "abandon_reason": person.abandon_reason or "",
    }


def _plain(v: Any) -> Any:
    """An axis value as a table cell: a number, a string for vectors, None for the base."""
    if v is None or isinstance(v, (int, float)):
        return v
    return str(v)


def location_of(study_file: str, message: str) -> TaskFileError:
    """A study-level problem without a line (e.g. a folder that holds another study's results)."""
    return TaskFileError([Problem(message, Location(study_file, 0, 0, ""))])


__all__ = [
    "BASE",
    "Cell",
    "CellSetup",
    "RunSpec",
    "Study",
    "cell_setup",
    "cells_of",
    "execute",
    "load_study",
    "model_start",
    "setup_cell",
    "split_target",
    "study_from_text",
]
