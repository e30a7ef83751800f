"""Pictures of tasks: the sampled geometry, the projection against what MuJoCo draws, the backends, `gac show`."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from helpers import library_task
from PIL import Image
from typer.testing import CliRunner

from gac_cli.analysis import gl
from gac_cli.analysis.geometry import phase_geometry, task_geometry
from gac_cli.analysis.render import View, frame_camera, parse_size, project, render_task, task_scene
from gac_cli.cli import app
from gac_cli.errors import GacError
from gac_cli.pose import Pose
from gac_cli.robot.model import RobotModel

runner = CliRunner()


def _start(task):
    return RobotModel.load(task.spec.robot.model, task.tool).fk(np.radians(task.spec.robot.q0_deg))


# ---------------------------------------------------------------- geometry


def test_cutting_tube_is_the_arc_of_27(cutting):
    g = task_geometry(cutting, _start(cutting))[0]
    assert g.kind == "tube" and g.rm == 0.01 and math.isclose(g.theta_m, math.radians(5.0))
    # (27): pd = pc + r (v1 cos 2 pi s + v2 sin 2 pi s), written out independently of the task file's parser
    pc, r = np.array([0.0, 0.5585, -0.0869]), 0.2
    v1, v2 = np.array([0.0, 0.0, 1.0]), np.array([0.5736, -0.8192, 0.0])
    s = g.curve_sigma
    expected = pc + r * (np.outer(np.cos(2 * np.pi * s), v1) + np.outer(np.sin(2 * np.pi * s), v2))
    assert s[0] == 0.0 and s[-1] == 0.125
    assert np.max(np.abs(g.curve - expected)) < 1e-12
    # the frames lie on the plan (here the whole arc), unit quaternions, the first one is the start pose
    assert len(g.frames) == 5 and g.anchor_known
    assert all(abs(np.linalg.norm(f.Q) - 1) < 1e-12 for f in g.frames)
    assert np.linalg.norm(g.frames[0].p - _start(cutting).p) < 1e-3  # x0 = xd(0) of the paper, to 0.1 mm


def test_folding_phases_plane_patch_and_contact_line(folding):
    contact, fold = task_geometry(folding, _start(folding))
    # phase 1: the plane p0 + s1 v + s2 lambda, drawn near the plan only (the box is 2 m x 1.2 m)
    assert contact.kind == "surface" and len(contact.surfaces) == 1 and contact.clipped > 0
    p0, v, lam = np.array([-0.294, 0.6308, 0.167]), np.array([0.0, -0.34, 0.93]), np.array([1.0, 0.0, 0.0])
    n = np.cross(v, lam) / np.linalg.norm(np.cross(v, lam))
    verts = contact.surfaces[0].vertices
    assert np.max(np.abs((verts - p0) @ n)) < 1e-12
    assert np.max(np.linalg.norm(verts - contact.plan.mean(axis=0), axis=1)) < 1.0  # not the whole 2 m box
    # phase 2: the arc about the contact line (p_lambda, lambda), anchored where the plan of phase 1 ends
    assert fold.kind == "tube" and not fold.anchor_known
    assert fold.axis is not None
    assert np.allclose(fold.axis.point, [0.0, 0.69, 0.005]) and np.allclose(fold.axis.direction, lam)
    assert np.allclose(fold.anchor.p, contact.plan[-1])
    radial = fold.curve - fold.axis.point
    radial -= np.outer(radial @ lam, lam)
    dist = np.linalg.norm(radial, axis=1)
    assert np.ptp(dist) < 1e-12  # a circle about the line
    assert np.ptp(fold.curve @ lam) < 1e-12  # in one plane normal to it


def test_region_and_free_orientation():
    peg = task_geometry(library_task("peg_in_hole"), _start(library_task("peg_in_hole")))[0]
    assert peg.kind == "region" and len(peg.surfaces) == 6 and peg.frames
    free_task = library_task("region_above_surface")
    free = task_geometry(free_task, _start(free_task))[0]
    assert free.kind == "region" and free.orientation_free and free.frames == []


def test_recorded_anchors_replace_the_predicted_ones(folding):
    start = _start(folding)
    other = Pose(np.array([0.05, 0.62, 0.17]), _start(folding).Q)
    g = task_geometry(folding, start, [start, other])
    assert g[1].anchor_known and np.allclose(g[1].anchor.p, other.p)
    assert np.allclose(g[1].curve[np.argmin(np.abs(g[1].curve_sigma))], other.p, atol=0.06)
    assert phase_geometry(folding, 1, other).plan[0] == pytest.approx(other.p)


# -------------------------------------------------------------- projection


def _render_task_alone(task, w, h, parts, azimuth=-70.0, elevation=-55.0):
    """Segmentation and colour images of phase 0's ``parts`` alone, the camera, the ids drawn, the scene."""
    scene = task_scene(task, max_size=(w, h))
    scene.show(["0"])  # the task alone: arm, tool, sphere and floor hidden
    drawn = [i for p in parts for i in scene.geom_ids("0", p)]
    scene.model.geom_rgba[sorted(set(scene.groups["0"]) - set(drawn)), 3] = 0.0
    g = scene.geometry[0]
    fovy = float(scene.model.vis.global_.fovy)
    cam = frame_camera(g.curve, View("test", 0.0, elevation, True), w, h, fovy, azimuth=azimuth, min_distance=0.3)
    with gl.OffscreenRenderer(scene.model, w, h) as r:
        color = r.render(scene.data, cam)
        objid, _ = r.objects(r.render(scene.data, cam, segmentation=True))
    return np.isin(objid, drawn), color, cam, scene


@pytest.mark.parametrize("azimuth, elevation", [(-70.0, -55.0), (20.0, -25.0)])
def test_task_pixels_are_where_the_camera_projection_says(cutting, azimuth, elevation):
    """Draw the arc's centre line alone: its pixels are where the pinhole projection of (27) puts them, only there."""
    w, h = 240, 180
    mine, color, cam, scene = _render_task_alone(cutting, w, h, ["curve"], azimuth, elevation)
    g = scene.geometry[0]
    fovy = float(scene.model.vis.global_.fovy)
    assert mine.sum() > 150  # not blank: the line covers a few hundred pixels
    uvz = project(g.curve, cam, w, h, fovy)
    assert np.all(uvz[:, 2] > 0)
    cols, rows = np.floor(uvz[:, 0]).astype(int), np.floor(uvz[:, 1]).astype(int)
    assert np.all((cols >= 0) & (cols < w) & (rows >= 0) & (rows < h))  # framed: the whole arc is in view
    # (a) each sampled point of the arc is drawn at its projected pixel (or a neighbour: the line is ~2 px wide)
    near = np.zeros_like(mine)
    for dr, dc in np.ndindex(3, 3):
        near |= np.roll(np.roll(mine, 1 - dr, axis=0), 1 - dc, axis=1)
    assert near[rows, cols].all()
    # (b) every pixel of it is within the line's projected radius (+ 1.5 px) of the projected arc
    f = 0.5 * h / math.tan(math.radians(fovy) / 2)
    tolerance = f * scene.style.line_radius / uvz[:, 2].min() + 1.5
    yy, xx = np.nonzero(mine)
    centres = np.column_stack((xx + 0.5, yy + 0.5))
    d = np.min(np.linalg.norm(centres[:, None, :] - uvz[None, :, :2], axis=2), axis=1)
    assert d.max() <= tolerance, (d.max(), tolerance)
    # the colour image shows it there: the line's pixels differ from the background
    assert color.std() > 5
    assert np.abs(color[mine].astype(int).mean(axis=0) - color[~mine].astype(int).mean(axis=0)).max() > 20


def test_a_wrong_projection_fails_the_check(cutting):
    """The check above can fail: with a field of view off by 5 % the drawn line is not where it says."""
    w, h = 240, 180
    mine, _, cam, scene = _render_task_alone(cutting, w, h, ["curve"])
    fovy = float(scene.model.vis.global_.fovy)
    uvz = project(scene.geometry[0].curve, cam, w, h, 1.05 * fovy)
    yy, xx = np.nonzero(mine)
    d = np.min(np.linalg.norm(np.column_stack((xx + 0.5, yy + 0.5))[:, None, :] - uvz[None, :, :2], axis=2), axis=1)
    f = 0.5 * h / math.tan(math.radians(fovy) / 2)
    assert d.max() > f * scene.style.line_radius / uvz[:, 2].min() + 1.5


def test_the_tube_covers_the_projected_tube(cutting):
    """The translucent tube of radius rm: its pixels lie within rm (projected) of the arc."""
    w, h = 200, 150
    mine, _, cam, scene = _render_task_alone(cutting, w, h, ["tube"])
    g = scene.geometry[0]
    fovy = float(scene.model.vis.global_.fovy)
    uvz = project(g.curve, cam, w, h, fovy)
    f = 0.5 * h / math.tan(math.radians(fovy) / 2)
    yy, xx = np.nonzero(mine)
    d = np.min(np.linalg.norm(np.column_stack((xx + 0.5, yy + 0.5))[:, None, :] - uvz[None, :, :2], axis=2), axis=1)
    assert mine.sum() > 1000
    assert d.max() <= f * g.rm / uvz[:, 2].min() + 1.5
    assert d.max() >= 0.5 * f * g.rm / uvz[:, 2].max()  # and it is as wide as rm, not a line


def test_projection_of_the_robot_base_and_tool(cutting):
    """The tool point at q0 projects onto a pixel of the tool's geoms."""
    w, h = 240, 180
    scene = task_scene(cutting, max_size=(w, h))
    scene.show(["tool"])
    fovy = float(scene.model.vis.global_.fovy)
    tip = scene.tool_pose().p
    cam = frame_camera(tip + 0.05 * np.eye(3), View("t", 0.0, -30.0, True), w, h, fovy, azimuth=-120.0)
    with gl.OffscreenRenderer(scene.model, w, h) as r:
        objid, _ = r.objects(r.render(scene.data, cam, segmentation=True))
    u, v, _ = project(tip, cam, w, h, fovy)[0]
    assert objid[int(v), int(u)] in scene.groups["tool"]


# ------------------------------------------------------------------ picture


def test_render_task_tiles_views_with_a_legend(folding):
    pic = render_task(folding, "fold", views=2, size=(160, 120))
    assert pic.view_names == ["front", "side"]
    assert pic.image.shape[1] == 320 and pic.image.shape[0] > 120
    assert "phase 'fold'" in pic.legend[0]
    assert any("drawn within 25 cm of the plan" in line for line in pic.legend)  # the 2 m plane of phase 1
    assert any("rm = 5 mm" in line and "theta_m = 3 deg" in line for line in pic.legend)
    for v in pic.views:
        assert v.shape == (120, 160, 3) and v.std() > 5


@pytest.mark.parametrize("text, expected", [("640x480", (640, 480)), ("32X16", (32, 16))])
def test_parse_size(text, expected):
    assert parse_size(text) == expected


@pytest.mark.parametrize("text", ["640", "axb", "8x8", "5000x10"])
def test_parse_size_rejects(text):
    with pytest.raises(GacError, match="WIDTHxHEIGHT|between 16"):
        parse_size(text)


# ----------------------------------------------------------------- backends


class _Fake:
    def __init__(self, w, h):
        pass

    def make_current(self):
        pass

    def free(self):
        pass


def test_backend_falls_back_from_egl_to_osmesa():
    tried = []

    def importer(name):
        tried.append(name)
        if name == "egl":
            raise OSError("libEGL.so.1: cannot open shared object file")
        return _Fake

    assert gl.gl_context_class(("egl", "osmesa"), importer) == ("osmesa", _Fake)
    assert tried == ["egl", "osmesa"]


def test_no_backend_names_what_was_tried_and_the_packages():
    def importer(name):
        raise ImportError(f"no {name} here")

    with pytest.raises(gl.RenderingUnavailable) as exc:
        gl.gl_context_class(("egl", "osmesa"), importer)
    msg = str(exc.value)
    assert "egl: ImportError: no egl here" in msg and "osmesa: ImportError: no osmesa here" in msg
    assert "libegl1" in msg and "libosmesa6" in msg and "MUJOCO_GL" in msg


def test_a_context_that_cannot_be_made_current_is_not_chosen():
    class Broken(_Fake):
        def make_current(self):
            raise RuntimeError("eglMakeCurrent failed")

    assert gl.gl_context_class(("egl", "osmesa"), lambda n: Broken if n == "egl" else _Fake)[0] == "osmesa"


# ---------------------------------------------------------------------- CLI


def test_gac_show_writes_a_small_png(tmp_path):
    out = tmp_path / "cut.png"
    res = runner.invoke(app, ["show", "cutting", "--out", str(out), "--size", "160x120", "--views", "3"])
    assert res.exit_code == 0, res.output
    assert "wrote" in res.stdout and "rm = 10 mm" in res.stdout
    img = Image.open(out)
    assert img.size[0] == 480 and img.size[1] > 120
    assert out.stat().st_size < 300_000


def test_gac_show_json_and_errors(tmp_path):
    out = tmp_path / "e.png"
    res = runner.invoke(app, ["show", "engraving", "--out", str(out), "--size", "96x72", "--views", "1", "--json"])
    assert res.exit_code == 0, res.output
    assert '"image"' in res.stdout and out.exists()
    bad = runner.invoke(app, ["show", "folding", "--phase", "nope", "--out", str(tmp_path / "x.png")])
    assert bad.exit_code == 2 and "contact, fold" in bad.output
    assert runner.invoke(app, ["show", "cutting", "--views", "9", "--out", str(tmp_path / "x.png")]).exit_code == 1
    assert runner.invoke(app, ["show", "cutting", "--out", str(tmp_path / "x.jpg")]).exit_code == 1
    assert runner.invoke(app, ["show", "cutting", "--size", "10"]).exit_code == 2


def test_gac_show_interactive_without_display_says_so(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    res = runner.invoke(app, ["show", "cutting", "--interactive"])
    assert res.exit_code == 1
    assert "needs a display" in res.output and "DISPLAY" in res.output


def test_gac_validate_show_writes_the_picture(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["validate", "cutting", "--show"])
    assert res.exit_code == 0, res.output
    assert "image: gac_out/show/cutting.png" in res.output.replace(os.sep, "/")
    assert (tmp_path / "gac_out" / "show" / "cutting.png").stat().st_size > 10_000


def _short_second_phase(tmp_path):
    """Cutting split at s = 0.1249 with a second phase of 3 cm (s 0.125 to 0.15)."""
    from helpers import two_phase_cut

    from gac_cli.task import load_task

    return load_task(two_phase_cut(tmp_path, 0.1249, end=0.15, name="short"))


def test_a_short_phase_fills_the_close_view_and_the_others_are_grey(tmp_path):
    """gac show --phase on a 3 cm phase: in the close view its curve spans more than 15 % of the picture, its
    frames the rest (it spanned 6 %: the view stayed 45 cm away, behind a 5 cm margin); the other phase is
    drawn grey and faint."""
    task = _short_second_phase(tmp_path)
    w, h = 320, 240
    pic = render_task(task, "insert", views=3, size=(w, h))
    cam = pic.cameras[2]  # top-oblique, a close view
    scene = task_scene(task, max_size=(w, h))
    curve = next(g for g in scene.geometry if g.index == 1).curve
    uv = project(curve, cam, w, h, float(scene.model.vis.global_.fovy))
    span = float(np.max(np.ptp(uv, axis=0)) / w)
    assert span > 0.15, span
    scene.emphasise(1)
    faint = scene.geom_ids("0")
    assert faint and np.allclose(scene.model.geom_rgba[faint, :3], scene.style.inactive_rgb)
    assert np.all(scene.model.geom_rgba[faint, 3] <= scene.style.inactive_alpha * scene.rgba[faint, 3] + 1e-12)
    assert any(line.startswith("approach (faint, grey)") and "coloured" not in line for line in pic.legend)
