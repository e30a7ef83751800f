"""The CasADi chain of the LWR4+ (gac_cli/robot/symbolic.py) against pinocchio, to 1e-12."""

from __future__ import annotations

import numpy as np
import pytest

from gac_cli import quaternion as qt
from gac_cli.pose import Pose
from gac_cli.robot.model import RobotModel
from gac_cli.robot.symbolic import SymbolicChain

TOOLS = [
    Pose(np.array([0.0, 0.0, 0.1265]), np.array([1.0, 0.0, 0.0, 0.0])),  # the cutting tool
    Pose(np.array([0.03, -0.02, 0.09]), qt.qnormalize([0.9, 0.1, -0.3, 0.2])),  # an arbitrary one
]


@pytest.mark.parametrize("tool", TOOLS, ids=["cutting", "oblique"])
def test_fk_jacobian_gravity_equal_pinocchio(tool):
    robot = RobotModel.load("lwr4", tool)
    f = SymbolicChain(robot.mjcf_path, tool).functions()
    rng = np.random.default_rng(1)
    for _ in range(25):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        x = np.array(f["fk"](q)).ravel()
        pose = robot.fk(q)
        np.testing.assert_allclose(x[:3], pose.p, atol=1e-12)
        assert abs(abs(float(x[3:] @ pose.Q)) - 1.0) < 1e-12  # the same rotation (up to the sign of Q)
        np.testing.assert_allclose(np.array(f["jacobian"](q)), robot.jacobian(q), atol=1e-12)
        np.testing.assert_allclose(np.array(f["gravity"](q)).ravel(), robot.gravity(q), atol=1e-11)
        np.testing.assert_allclose(np.array(f["mass_matrix"](q)), robot.mass_matrix(q), rtol=0, atol=1e-12)


def test_mass_matrix_is_the_plants():
    """M(q) of the chain against MuJoCo's own (the plant's) mass matrix, armature included."""
    import mujoco

    robot = RobotModel.load("lwr4", TOOLS[0])
    f = SymbolicChain(robot.mjcf_path, TOOLS[0]).functions()
    mj = mujoco.MjModel.from_xml_path(str(robot.mjcf_path))
    data = mujoco.MjData(mj)
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        data.qpos[:] = q
        mujoco.mj_forward(mj, data)
        M = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, data, M)
        np.testing.assert_allclose(np.array(f["mass_matrix"](q)), M, rtol=0, atol=1e-12)
        assert np.min(np.linalg.eigvalsh(M)) > 0.004  # armature keeps it well away from singular


def test_gravity_is_not_trivially_zero():
    robot = RobotModel.load("lwr4", TOOLS[0])
    f = SymbolicChain(robot.mjcf_path, TOOLS[0]).functions()
    q = np.radians([90, -45, 0, 90, 0, -45, -35])
    g = np.array(f["gravity"](q)).ravel()
    assert np.linalg.norm(g) > 10.0  # tens of Nm hold the arm out
