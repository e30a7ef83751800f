"""``gac export``: the controller of a task as a self-contained C99 library (docs/export.md).

* :mod:`.generate`: the sources (CasADi-generated task functions and robot
  chain, gac's Newton per phase, the hand-written driver ``templates/driver.c``);
* :mod:`.binding`: compile them (cached) and call them through ctypes, one
  call per cycle over preallocated buffers;
* :mod:`.controller`: :class:`~.controller.CController`, the library behind
  the :class:`~gac_cli.controllers.base.Controller` interface, so that
  ``simulate`` runs the exported code in the closed loop (``--backend c``);
* :mod:`.record`: a run hook that records what the controller read each
  cycle (``states.csv``, and the recorded sequences the tests replay).
"""

from __future__ import annotations
