"""What the tool can touch: environment objects that push on the tool point.

Each object maps the tool pose and velocity to the wrench it exerts on the
robot, ``[f; m]`` at the tool point in world coordinates (the plant's
convention, :mod:`gac_cli.sim.plant`). :func:`objects_from_spec` builds them
from a task file's ``environment`` list.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from gac_cli.errors import GacError, UnknownNameError
from gac_cli.pose import Pose
from gac_cli.taskfile.schema import PlaneObject, SphereObject
from gac_cli.typing import Array

__all__ = ["OBJECT_KINDS", "EnvironmentObject", "Plane", "Sphere", "objects_from_spec"]


class EnvironmentObject(ABC):
    """Something the tool can touch: returns the wrench it exerts on the tool."""

    name: str = "object"

    @abstractmethod
    def wrench(self, pose: Pose, velocity: Array) -> Array:
        """Wrench on the tool, ``[f (N); m (Nm)]`` (6,) at the tool point, world frame.

        ``pose`` is the tool pose, ``velocity`` its ``[v (m/s); omega (rad/s)]``
        (world). Zeros when there is no contact; the plant adds up the
        objects' wrenches every step.
        """

    def inward(self, point: Array) -> Array | None:
        """The unit direction from ``point`` into the object (the way a tool presses into it), world frame;
        None when the object does not say (an object that defines only :meth:`wrench`)."""
        return None


class Sphere(EnvironmentObject):
    """A stiff sphere the tool point must stay outside of (VI.A, stiffness KS).

    While the point is inside (``|p - c| < r``) the force pushes it radially
    out: ``f = KS (r - |p - c|) (p - c) / |p - c|``; outside, nothing.
    """

    def __init__(self, center: ArrayLike, radius: float, stiffness: float, name: str = "sphere"):
        """``center`` [m] (3,), ``radius`` [m] > 0, ``stiffness`` KS [N/m] >= 0."""
        self.center = np.asarray(center, float).reshape(3)
        self.radius = float(radius)
        self.stiffness = float(stiffness)
        self.name = name
        if not (self.radius > 0 and self.stiffness >= 0):
            raise GacError(f"sphere '{name}': radius must be > 0 and stiffness >= 0")

    def wrench(self, pose: Pose, velocity: Array) -> Array:
        # on floats, for the bits: |p - c| via d @ d (BLAS) may fuse multiply-adds, a last-bit change that
        # the DC law's stick/slip amplified to 1 % in a whole run (and numpy is ~1 us slower here)
        px, py, pz = np.asarray(pose.p, float).tolist()
        cx, cy, cz = self.center.tolist()
        dx, dy, dz = px - cx, py - cy, pz - cz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        if not 1e-12 < dist < self.radius:  # outside; at the centre itself the direction is undefined
            return np.zeros(6)
        k = self.stiffness * (self.radius - dist) / dist
        return np.array((k * dx, k * dy, k * dz, 0.0, 0.0, 0.0))

    def inward(self, point: Array) -> Array:
        d = self.center - np.asarray(point, float)
        n = float(np.linalg.norm(d))
        return d / n if n > 1e-12 else np.array([0.0, 0.0, -1.0])

    def __repr__(self) -> str:
        return f"Sphere({self.name!r}, c={self.center.tolist()}, r={self.radius}, KS={self.stiffness})"


class Plane(EnvironmentObject):
    """A one-sided wall: pushes along +normal while the tool point is on the -normal side.

    ``f = max(0, k d - c vn) n`` with penetration ``d = (point - p) . n > 0``
    and ``vn = v . n``; it never pulls.
    """

    def __init__(
        self, point: ArrayLike, normal: ArrayLike, stiffness: float, damping: float = 0.0, name: str = "plane"
    ):
        """``point`` [m] on the wall, ``normal`` (any length, non-zero) pointing out of it,
        ``stiffness`` [N/m], ``damping`` [Ns/m]."""
        self.point = np.asarray(point, float).reshape(3)
        n = np.asarray(normal, float).reshape(3)
        nn = float(np.linalg.norm(n))
        if not nn >= 1e-12:
            raise GacError(f"plane '{name}': the normal must be non-zero and finite")
        self.normal = n / nn
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.name = name

    def wrench(self, pose: Pose, velocity: Array) -> Array:
        # on floats, summed in axis order (as the Sphere, for the bits): what the loop in C (sim/loop.c) computes
        px, py, pz = np.asarray(pose.p, float).tolist()
        ax, ay, az = self.point.tolist()
        nx, ny, nz = self.normal.tolist()
        w = np.zeros(6)
        depth = (ax - px) * nx + (ay - py) * ny + (az - pz) * nz
        if depth > 0.0:
            vx, vy, vz = np.asarray(velocity, float)[:3].tolist()
            fn = self.stiffness * depth - self.damping * (vx * nx + vy * ny + vz * nz)
            if fn > 0.0:
                w[:3] = (fn * nx, fn * ny, fn * nz)
        return w

    def inward(self, point: Array) -> Array:
        return -self.normal

    def __repr__(self) -> str:
        return f"Plane({self.name!r}, p={self.point.tolist()}, n={self.normal.tolist()}, k={self.stiffness})"


#: the kinds a task file's ``environment`` list may hold
OBJECT_KINDS = ("sphere", "plane")


def objects_from_spec(environment: Iterable[SphereObject | PlaneObject]) -> list[EnvironmentObject]:
    """Plant objects from a task file's ``environment`` list (``task.spec.environment``), in its order.

    Each item is a validated ``{sphere: ...}`` or ``{plane: ...}`` entry of
    the task file (:mod:`gac_cli.taskfile.schema`); anything else raises
    :class:`~gac_cli.errors.UnknownNameError` listing the valid kinds.
    """
    out: list[EnvironmentObject] = []
    for item in environment:
        if isinstance(item, SphereObject):
            s = item.sphere
            out.append(Sphere(s.center, s.radius, s.stiffness, name=s.name))
        elif isinstance(item, PlaneObject):
            p = item.plane
            out.append(Plane(p.point, p.normal, p.stiffness, p.damping, name=p.name))
        else:
            raise UnknownNameError("environment object kind", type(item).__name__, OBJECT_KINDS)
    return out
