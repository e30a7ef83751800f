"""The metrics of a run (Section VI), defined with the run in :mod:`gac_cli.sim.metrics` and imported here too.

``SimulationResult.metrics`` computes them for a result; this module is
where the analysis code (statistics, figures, studies) takes them from.
"""

from gac_cli.sim.metrics import (
    PASSIVITY_TOLERANCE_J,
    UNITS,
    Metrics,
    SafetyMetrics,
    compute_metrics,
    compute_safety,
    excursions,
    is_passive,
    passivity_residual,
    undefined_storage_cycles,
)

__all__ = [
    "PASSIVITY_TOLERANCE_J",
    "UNITS",
    "Metrics",
    "SafetyMetrics",
    "compute_metrics",
    "compute_safety",
    "excursions",
    "is_passive",
    "passivity_residual",
    "undefined_storage_cycles",
]
