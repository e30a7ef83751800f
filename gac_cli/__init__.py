"""gac: guided physical human-robot interaction for partially known tasks.

The package implements the passive GAC controller of "A passive pHRI
controller for assisting the user in partially known tasks", its task
language, nearest-pose solvers, a simulated KUKA LWR4+ with a simulated
operator, and the paper's experiments. The layers, lowest first:
``taskfile`` (YAML -> validated spec), ``task`` (symbolic xd(sigma)),
``codegen`` (CasADi -> C), ``nearest`` and ``robot``, ``controllers``,
``sim``, ``analysis``, ``app`` and ``cli`` (docs/design.md).

The names most programs need are importable from here::

    from gac_cli import load_task, simulate
    task = load_task("cutting")          # a library name or a task file
    result = simulate(task, "gac", 3)    # subject 3, as gac simulate --subject 3
    print(result.summary(), result.metrics.energy_J)

(docs/api.md).

They are loaded on first use, so ``import gac_cli`` itself stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: public name -> module that defines it
_EXPORTS = {
    "load_task": "gac_cli.task.model",
    "simulate": "gac_cli.sim.run",
    "GuidedRun": "gac_cli.sim.run",
    "SimulationResult": "gac_cli.sim.run",
    "make_controller": "gac_cli.controllers",
    "sample_population": "gac_cli.sim.human",
    "NearestPoseTracker": "gac_cli.nearest.tracker",
}

__all__ = [
    "GuidedRun",
    "NearestPoseTracker",
    "SimulationResult",
    "__version__",
    "load_task",
    "make_controller",
    "sample_population",
    "simulate",
]

if TYPE_CHECKING:
    from gac_cli.controllers import make_controller
    from gac_cli.nearest.tracker import NearestPoseTracker
    from gac_cli.sim.human import sample_population
    from gac_cli.sim.run import GuidedRun, SimulationResult, simulate
    from gac_cli.task.model import load_task


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'gac_cli' has no attribute '{name}'")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
