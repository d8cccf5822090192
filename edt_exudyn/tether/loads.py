"""Distributed Python loads on the flexible tether: one ObjectGenericODE2, one call per RHS.

Every position-dependent load that exudyn does not compute in C++ (the non-central gravity: J2
or spherical harmonics; the Lorentz force and drag later, through ``extra_loads``) goes through
a single ``ObjectGenericODE2`` with a zero mass matrix whose ``forceUserFunction`` evaluates
all load points at once (numpy and numba), at every right-hand-side evaluation. One call per
node (``LoadForceVector`` user functions) is about 4x slower, and a force held constant over a
step puts the orbit off by tens of metres (shared/exudyn-notes.md). The kernels here could move
to ``kernels/`` (they are compiled with its decorator).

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

from ..constants import OMEGA_EARTH_RAD_S
from ..kernels.gravity_sh import KIND_KEPLER, gravity_accel_eci
from ..kernels.jit import njit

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
    node_numbers : tuple of int
        The exudyn nodes whose coordinates the GenericODE2 takes, in this order.
    interpolation : ndarray, shape (n_points, n_blocks)
        Point k is ``sum_b interpolation[k, b] * block_b``, where the blocks are the
        consecutive 3-vectors of the coordinates of ``node_numbers`` (a point node has one
        block, an ANCF node or a rigid-body node two: position and slope / rotation).
    reference_blocks_m : ndarray, shape (n_blocks, 3)
        The nodes' reference coordinates as blocks (exudyn's q are displacements from them).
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


@njit
def perturbing_gravity_forces(r_m, theta_rad, mass_kg, block):
    """Gravity of ``block`` minus its central term, times mass: forces (N), shape (n, 3).

    r_m (n, 3) inertial positions (m), theta_rad Earth rotation angle (rad), mass_kg (n,).
    exudyn computes the central term -mu m r / r^3 in C++ (ObjectConnectorGravity), so only the
    rest (J2 or the harmonics) is evaluated here, with the same kernel as the point-mass
    propagator (kernels/gravity_sh.py), so the two paths cannot drift.
    """
    mu = block[1]
    out = np.empty_like(r_m)
    for i in range(r_m.shape[0]):
        a = gravity_accel_eci(r_m[i], theta_rad, block)
        r2 = r_m[i, 0] ** 2 + r_m[i, 1] ** 2 + r_m[i, 2] ** 2
        central = -mu / (r2 * np.sqrt(r2))
        for j in range(3):
            out[i, j] = (a[j] - central * r_m[i, j]) * mass_kg[i]
    return out


@njit
def _gravity_load(q, interpolation, transpose, reference, mass_kg, theta_rad, block, with_gravity):
    """Load-point positions (n, 3) and generalized non-central gravity forces (3 n_blocks,).

    One compiled call per right-hand side: numpy's per-operation overhead was most of the cost.
    """
    x = interpolation @ (reference + q.reshape((-1, 3)))
    if with_gravity:
        generalized = transpose @ perturbing_gravity_forces(x, theta_rad, mass_kg, block)
    else:
        generalized = np.zeros_like(reference)
    return x, generalized.reshape(-1)


def add_distributed_loads(mbs, points, *, gravity_block=None, earth_angle_rad=0.0, extra_loads=None):
    """Add the one GenericODE2 that carries the non-central gravity and ``extra_loads``.

    ``gravity_block`` comes from ``edt_exudyn.gravity.gravity_block`` (None or "kepler": no
    Python gravity); the Earth angle at simulation time t is earth_angle_rad + omega_E t (used
    by the harmonics only). Returns the object number, or None (adding nothing) when there is
    no load to carry, so that a central-gravity run keeps exudyn's all-C++ speed.
    """
    has_gravity = gravity_block is not None and int(gravity_block[0]) != KIND_KEPLER
    if not has_gravity and extra_loads is None:
        return None
    block = np.ascontiguousarray(gravity_block if has_gravity else np.zeros(5), dtype=float)
    interpolation = np.ascontiguousarray(points.interpolation, dtype=float)
    transpose = np.ascontiguousarray(interpolation.T)
    reference = np.ascontiguousarray(points.reference_blocks_m, dtype=float)
    mass = np.ascontiguousarray(points.mass_kg, dtype=float)
    n_coordinates = reference.size

    def force(mbs, t, item_number, q, q_t):
        # exudyn passes q and q_t as lists (fromiter is the fastest conversion); q_t is converted
        # only when a load needs velocities
        theta = earth_angle_rad + OMEGA_EARTH_RAD_S * t
        x, generalized = _gravity_load(np.fromiter(q, float, n_coordinates), interpolation, transpose,
                                       reference, mass, theta, block, has_gravity)
        if extra_loads is not None:
            velocities = interpolation @ np.fromiter(q_t, float, n_coordinates).reshape(-1, 3)
            generalized += (transpose @ extra_loads(t, x, velocities)).reshape(-1)
        return generalized

    return mbs.AddObject(eii.ObjectGenericODE2(
        nodeNumbers=list(points.node_numbers),
        massMatrix=np.zeros((n_coordinates, n_coordinates)),
        forceUserFunction=force))
