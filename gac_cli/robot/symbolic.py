"""The robot's kinematics and gravity as CasADi expressions, from the same MJCF file (for C export).

pinocchio's CasADi bindings are not in the ``pin`` wheel, so the chain is
written out here from MuJoCo's compiled model of the file (``<default>``
classes and all): for each body from the base to the tool, the body's
placement in its parent (``body_pos``, ``body_quat``), then the rotation of
its hinge joint about ``jnt_axis`` through ``jnt_pos``. That gives, as
functions of q:

* the tool pose ``[p; Q]`` (the flange site, then the task's flange->tool
  transform; Q from the rotation matrix, sign as the formula gives it);
* the tool Jacobian ``[v; omega]`` in pinocchio's ``LOCAL_WORLD_ALIGNED``
  (origin at the tool point, world axes): the linear part by differentiating
  p, the angular part from the joints' world axes;
* the gravity torque ``g(q) = dV/dq``, ``V = -sum_b m_b g0 . c_b(q)`` (the
  bodies' masses and centres of mass, MuJoCo's gravity vector);
* the joint-space inertia ``M(q) = sum_b m_b Jc_b^T Jc_b + Jw_b^T R_b I_b R_b^T Jw_b
  + diag(armature)`` (``Jc_b`` the Jacobian of the body's centre of mass, ``Jw_b``
  its angular Jacobian, ``I_b`` its principal inertia in the frame ``body_iquat``,
  the armature MuJoCo's ``dof_armature``; pinocchio's ``crba`` adds the same).

``tests/test_symbolic_robot.py`` checks all four against pinocchio to 1e-12.
Only serial chains of hinge joints are supported (the LWR4+); anything else
raises GacError.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import mujoco
import numpy as np

from gac_cli import quaternion as qt
from gac_cli.errors import GacError
from gac_cli.pose import Pose

TOOL_SITE_BASE = "flange"  #: the tool frame is this site, then the task's flange->tool transform


def _rot(q: np.ndarray) -> ca.DM:
    return ca.DM(qt.to_matrix(q))


def _axis_angle(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rotation matrix about a constant unit ``axis`` by the symbolic ``angle`` (Rodrigues)."""
    k = ca.DM(axis / np.linalg.norm(axis))
    K = ca.vertcat(ca.horzcat(0, -k[2], k[1]), ca.horzcat(k[2], 0, -k[0]), ca.horzcat(-k[1], k[0], 0))
    return ca.DM.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * (K @ K)


class SymbolicChain:
    """Tool pose, Jacobian and gravity of a serial hinge-joint arm as CasADi SX in ``q`` (see the module docstring)."""

    def __init__(self, mjcf_path: str | Path, tool: Pose):
        model = mujoco.MjModel.from_xml_path(str(mjcf_path))
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE_BASE)
        if site < 0:
            raise GacError(f"{mjcf_path}: no site '{TOOL_SITE_BASE}'")
        chain = []
        b = int(model.site_bodyid[site])
        while b > 0:
            chain.append(b)
            b = int(model.body_parentid[b])
        chain.reverse()
        hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
        joints = [j for j in range(model.njnt) if int(model.jnt_bodyid[j]) in chain]
        if any(int(model.jnt_type[j]) != hinge for j in joints) or len(joints) != model.nv:
            raise GacError(f"{mjcf_path}: the symbolic chain supports a serial arm of hinge joints only")
        self.nq = model.nv
        self.joint_names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
        self.q = q = ca.SX.sym("q", self.nq)
        R: ca.SX = ca.SX.eye(3)
        p: ca.SX = ca.SX.zeros(3)
        axes_world, potential = [], 0
        inertia = ca.SX.zeros(self.nq, self.nq)
        g0 = ca.DM(np.asarray(model.opt.gravity, float))
        k = 0
        for body in chain:
            p = p + R @ ca.DM(model.body_pos[body])
            R = R @ _rot(model.body_quat[body])
            for j in (j for j in joints if int(model.jnt_bodyid[j]) == body):
                anchor = np.asarray(model.jnt_pos[j], float)
                axis = np.asarray(model.jnt_axis[j], float)
                Rj = _axis_angle(axis, q[k])
                p = p + R @ (ca.DM(anchor) - Rj @ ca.DM(anchor))
                R = R @ Rj
                axes_world.append((R @ ca.DM(axis / np.linalg.norm(axis)), k))
                k += 1
            com = p + R @ ca.DM(model.body_ipos[body])
            mass = float(model.body_mass[body])
            potential = potential - mass * ca.dot(g0, com)
            # this body's share of M(q): translation of its centre of mass, rotation about it
            jc = ca.jacobian(com, q)
            jw = ca.SX.zeros(3, self.nq)
            for axis_w, idx in axes_world:
                jw[:, idx] = axis_w
            Ri = R @ _rot(model.body_iquat[body])
            I_world = Ri @ ca.diag(ca.DM(model.body_inertia[body])) @ Ri.T
            inertia = inertia + mass * (jc.T @ jc) + jw.T @ I_world @ jw
        # the flange site in its body, then the task's tool transform
        p = p + R @ ca.DM(model.site_pos[site])
        R = R @ _rot(model.site_quat[site])
        p_tool = p + R @ ca.DM(np.asarray(tool.p, float))
        R_tool = R @ _rot(qt.qnormalize(tool.Q))
        self.position = p_tool
        self.rotation = R_tool
        self.quaternion = qt.ca_from_matrix(R_tool)
        omega_cols = [ca.SX.zeros(3, 1)] * self.nq
        for axis_w, idx in axes_world:
            omega_cols[idx] = axis_w
        self.jacobian = ca.vertcat(ca.jacobian(p_tool, q), ca.horzcat(*omega_cols))
        self.gravity = ca.gradient(potential, q)
        armature = np.array([model.dof_armature[int(model.jnt_dofadr[j])] for j in joints], float)
        self.mass_matrix = inertia + ca.diag(ca.DM(armature))

    def functions(self) -> dict[str, ca.Function]:
        """``fk(q) -> [p; Q]``, ``jacobian(q) -> J (6 x nq)``, ``gravity(q) -> g (nq)``, ``mass_matrix(q) -> M``."""
        return {
            "fk": ca.Function("fk", [self.q], [ca.vertcat(self.position, self.quaternion)]),
            "jacobian": ca.Function("jacobian", [self.q], [self.jacobian]),
            "gravity": ca.Function("gravity", [self.q], [self.gravity]),
            "mass_matrix": ca.Function("mass_matrix", [self.q], [self.mass_matrix]),
        }


__all__ = ["SymbolicChain"]
