"""The fast path by default: ``--backend auto`` runs the task's exported C library wherever it can run the
configuration, falls back to Python where it cannot (said once, with the reason), and a run says which ran.

The C library computes J, M and g from the arm's own model file, so a controller model made wrong on purpose
(``--fault gravity=``) cannot run in it: before this check, ``--backend c`` ran such a run with the right model,
silently (a better result than the fault allows, and a failed passivity check).
"""

from __future__ import annotations

import json
import logging

import pytest
from helpers import library_task, run_gac

from gac_cli.codegen import compiler
from gac_cli.errors import GacError
from gac_cli.export import controller as export_controller
from gac_cli.export.controller import CController, c_refusal, make_backend_controller, resolve_backend
from gac_cli.robot.arm import task_robot
from gac_cli.sim.faults import parse_faults

needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler: the c backend cannot be built")


@needs_cc
def test_auto_is_c_where_the_library_can_run_it():
    task = library_task("cutting")
    robot = task_robot(task)
    assert c_refusal(robot, 1e-3) is None
    assert resolve_backend("auto", task, robot) == "c"
    assert isinstance(make_backend_controller(task, "gac", "auto", robot), CController)
    assert resolve_backend("python", task, robot) == "python"  # the reference, when asked for


def test_auto_falls_back_once_with_the_reason(caplog, monkeypatch):
    task = library_task("cutting")
    wrong = parse_faults(["gravity=1.2"]).model.apply(task_robot(task))
    monkeypatch.setattr(export_controller, "_said", set())
    with caplog.at_level(logging.WARNING, logger="gac.export"):
        assert resolve_backend("auto", task, wrong) == "python"
        assert resolve_backend("auto", task, wrong) == "python"
        ctrl = make_backend_controller(task, "gac", "auto", wrong)
    assert not isinstance(ctrl, CController)
    said = [r.getMessage() for r in caplog.records if "runs in Python" in r.getMessage()]
    assert len(said) == 1 and "gravity x1.2" in said[0], said
    for why in (c_refusal(task_robot(task), 2e-3), c_refusal(wrong, 1e-3)):
        assert why  # another period, a wrong model: each refused in words


def test_no_compiler_falls_back_to_python(monkeypatch):
    task = library_task("cutting")
    monkeypatch.setattr("gac_cli.codegen.compiler", lambda: None)
    monkeypatch.setattr(export_controller, "_said", set())
    assert c_refusal(task_robot(task), 1e-3) == "no C compiler (cc, gcc or $CC) is installed"
    assert resolve_backend("auto", task) == "python"


def test_explicit_c_refuses_a_wrong_controller_model():
    task = library_task("cutting")
    wrong = parse_faults(["inertia=0.8"]).model.apply(task_robot(task))
    with pytest.raises(GacError, match=r"--backend c cannot run this: .*inertia x0\.8.*use --backend python"):
        make_backend_controller(task, "gac", "c", wrong)


def test_unknown_backend_lists_the_valid_ones():
    with pytest.raises(GacError, match=r"auto, python, c"):
        resolve_backend("fortran", library_task("cutting"))


@needs_cc
def test_cli_default_runs_c_and_says_so(tmp_path):
    r = run_gac("simulate", "cutting", "--duration", "0.3", "--out", str(tmp_path / "a"), "--json")
    assert r.code == 0, r.stderr
    assert json.loads(r.stdout)["backend"] == "c"
    r = run_gac(
        "simulate", "cutting", "--duration", "0.3", "--out", str(tmp_path / "b"), "--json", "--fault", "gravity=1.1"
    )
    assert r.code in (0, 1), r.stderr
    assert json.loads(r.stdout)["backend"] == "python"
    assert r.stderr.count("the controller runs in Python") == 1 and "gravity x1.1" in r.stderr
    r = run_gac("simulate", "cutting", "--backend", "c", "--fault", "gravity=1.1", "--out", str(tmp_path / "c"))
    assert r.code != 0 and "--backend c cannot run this" in r.stderr and "Traceback" not in r.stderr


@needs_cc
def test_compare_and_stress_report_the_backend(tmp_path):
    r = run_gac("compare", "gac", "gc", "--subjects", "2", "--duration", "0.3", "--out", str(tmp_path), "--json")
    assert r.code == 0, r.stderr
    assert json.loads(r.stdout)["backends"] == {"gac": "c", "gc": "c"}
    r = run_gac("stress", "--case", "spike", "--case", "gravity+10", "--no-search", "-c", "gac", "--json")
    data = json.loads(r.stdout)
    ran = {c["case"]: c["results"][0]["backend"] for c in data["cases"]}
    assert ran == {"spike": "c", "gravity+10": "python"}, ran
