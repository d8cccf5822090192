"""Distributed Python loads on the flexible tether: one ObjectGenericODE2, one call per RHS.

Every position-dependent load that exudyn does not compute in C++ (J2 now; Lorentz force and
drag later, through ``extra_loads``) goes through a single ``ObjectGenericODE2`` with a zero
mass matrix whose ``forceUserFunction`` evaluates all load points at once with numpy, at every
right-hand-side evaluation. One call per node (``LoadForceVector`` user functions) is about
4x slower, and a force held constant over a step puts the orbit off by tens of metres
(shared/exudyn-notes.md).

Load points are linear combinations of node coordinates, so the same code serves both
discretisations: a mass point or rigid-body reference point is one coordinate block, and a
Gauss point of an ANCF cable is the cubic Hermite combination of its element's positions and
slopes. Generalized forces are the transpose of that map (virtual work), which is the
consistent load vector of the element.

Sign convention, checked in tests/test_tether.py: the vector returned by the
``forceUserFunction`` is added to the right-hand side, M q_tt = ... + f_user; its argument
``q`` holds the nodes' displacement coordinates (current minus reference), not positions.
"""
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import exudyn.itemInterface as eii

from ..constants import J2_EGM96, MU_EARTH_M3_S2, R_EARTH_M

ExtraLoads = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""``extra_loads(t_s, positions_m (n, 3), velocities_m_s (n, 3)) -> forces_N (n, 3)``.

Called at every right-hand-side evaluation with all load points of ``LoadPoints`` (same order)
in the inertial frame; returns the force on each point. ``t_s`` is the simulation time.
"""


@dataclass(frozen=True)
class LoadPoints:
    """Points where the distributed loads act, ordered from the mother satellite to the end mass.

    Attributes
    ----------
    interpolation : ndarray, shape (n_points, n_blocks)
        Point k is ``sum_b interpolation[k, b] * block_b``, where the blocks are the
        consecutive 3-vectors of the coordinates of ``node_numbers`` (a point node has one
        block, an ANCF node or a rigid-body node two: position and slope / rotation).
    mass_kg : ndarray, shape (n_points,)
        Mass each point stands for (gravity-like loads such as J2 scale with it).
    tether_length_m : ndarray, shape (n_points,)
        Length of tether each point stands for (per-length loads such as the Lorentz force
        scale with it); zero for a body that is not also a tether point.
    """
    node_numbers: tuple[int, ...]
    interpolation: np.ndarray
    reference_blocks_m: np.ndarray
    mass_kg: np.ndarray
    tether_length_m: np.ndarray

    def positions(self, q):
        """Positions (n_points, 3) from the displacement coordinates ``q`` (n_blocks * 3,)."""
        return self.interpolation @ (self.reference_blocks_m + np.reshape(q, (-1, 3)))

    def velocities(self, q_t):
        """Velocities (n_points, 3) from the coordinate velocities ``q_t`` (n_blocks * 3,)."""
        return self.interpolation @ np.reshape(q_t, (-1, 3))


def j2_acceleration(r_m, mu=MU_EARTH_M3_S2, radius_m=R_EARTH_M, j2=J2_EGM96):
    """J2 acceleration (m/s^2), shape (n, 3), at inertial positions ``r_m`` (n, 3).

    Zonal term only, Earth axis along inertial z (precession neglected, physics.md):
    a = -3/2 J2 mu R^2 / r^5 [x (1 - 5 z^2/r^2), y (1 - 5 z^2/r^2), z (3 - 5 z^2/r^2)]
    (Vallado, Fundamentals of Astrodynamics, eq. 8-31).
    """
    r2 = np.einsum("ij,ij->i", r_m, r_m)
    z2_r2 = r_m[:, 2] ** 2 / r2
    factor = -1.5 * j2 * mu * radius_m ** 2 / (r2 ** 2.5)
    a = r_m * (factor * (1.0 - 5.0 * z2_r2))[:, None]
    a[:, 2] += factor * 2.0 * r_m[:, 2]
    return a


def add_distributed_loads(mbs, points, *, j2=True, extra_loads=None):
    """Add the one GenericODE2 that carries J2 and ``extra_loads``; returns its object number.

    Returns None (and adds nothing) when there is no load to carry, so that a central-gravity
    run keeps exudyn's all-C++ speed.
    """
    if not j2 and extra_loads is None:
        return None
    interpolation = points.interpolation
    transpose = np.ascontiguousarray(interpolation.T)
    reference = points.reference_blocks_m
    mass = points.mass_kg[:, None]
    n_coordinates = reference.size

    def force(mbs, t, item_number, q, q_t):
        x = interpolation @ (reference + np.reshape(q, (-1, 3)))
        f = mass * j2_acceleration(x) if j2 else np.zeros_like(x)
        if extra_loads is not None:
            f += extra_loads(t, x, interpolation @ np.reshape(q_t, (-1, 3)))
        return (transpose @ f).ravel()

    return mbs.AddObject(eii.ObjectGenericODE2(
        nodeNumbers=list(points.node_numbers),
        massMatrix=np.zeros((n_coordinates, n_coordinates)),
        forceUserFunction=force))
