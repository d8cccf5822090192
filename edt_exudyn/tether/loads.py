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

Implicit solvers (generalized-alpha) need the Jacobian of every force. exudyn differentiates a
GenericODE2 numerically (one force call per coordinate: 25 calls per step instead of 3.5 for
41 points, measured), so the object declares a zero Jacobian instead (``jacobianUserFunction``,
a sparse empty matrix): Newton then iterates with the elastic and gravity-connector Jacobian
only. The residual still holds these loads, so the converged step is the same; what is left
out of the iteration matrix is tiny (the J2 gravity gradient is ~1e-8 N/m per kg and the
Lorentz force's derivative ~1e-5 N/m, against axial stiffnesses EA/Le ~ 1e3 N/m).

Non-central gravity can be evaluated at every point (``gravity_expansion="exact"``) or from a
first-order Taylor expansion about the points' centre of mass (``"linear"``: the field and its
gradient by central differences, 7 evaluations whatever the number of points). The linear
form gives the exact total force on the centre of mass, and the gradient across a tether of
length L to a relative (L / r)^2 ~ 1e-7: for a 2 km tether the error is ~1e-9 m/s^2 at the
tips, against a J2 acceleration of ~1.5e-2 m/s^2 (tests/test_tether.py measures it).

Ctrl-C while exudyn runs reaches Python inside this object's user function, where an exception
would become an exudyn ``ModelError``. So the user function catches ``KeyboardInterrupt``,
finishes its evaluation, and sets ``LoadState.interrupted``; ``solve.simulate`` stops at the
next output step and returns what was computed.
"""
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import exudyn as exu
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
    tether_nodes : ndarray of int, shape (N+1,)
        Indices (into the points) of the tether's polyline, mother end to far end: the N
        segments are the chords between consecutive ones (lumped: every point, the bodies
        being the chain's ends; ANCF: the cable nodes).
    segment_receivers : ndarray of int, shape (N, 2)
        The two points that carry segment k's distributed load (lumped: its end nodes;
        ANCF: the element's two Gauss points).
    receiver_xi : ndarray, shape (2,)
        Their positions along the segment as fractions of its length ((0, 1) or the Gauss
        abscissae), so a load with a linear density can be split with its first moment.
    """
    node_numbers: tuple[int, ...]
    interpolation: np.ndarray
    reference_blocks_m: np.ndarray
    mass_kg: np.ndarray
    tether_length_m: np.ndarray
    tether_nodes: np.ndarray = None
    segment_receivers: np.ndarray = None
    receiver_xi: np.ndarray = None


@dataclass
class LoadState:
    """Mutable state of the load object: ``calls`` counts user-function evaluations and
    ``interrupted`` is set when a Ctrl-C arrived inside one (see the module docstring)."""
    calls: int = 0
    interrupted: bool = False
    extra: dict = field(default_factory=dict)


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
def _perturbing_accel(r, theta_rad, block):
    a = gravity_accel_eci(r, theta_rad, block)
    r2 = r[0] ** 2 + r[1] ** 2 + r[2] ** 2
    central = -block[1] / (r2 * np.sqrt(r2))
    for j in range(3):
        a[j] -= central * r[j]
    return a


GRADIENT_STEP_M = 100.0   # central-difference step of the linear expansion


@njit
def perturbing_gravity_forces_linear(r_m, theta_rad, mass_kg, block):
    """``perturbing_gravity_forces`` from a first-order expansion about the mass centre.

    a(r) = a(c) + G (r - c), G by central differences (step GRADIENT_STEP_M): 7 field
    evaluations for any number of points; exact total force, gradient to O((r - c)^2 / r^2).
    """
    n = r_m.shape[0]
    c = np.zeros(3)
    total = 0.0
    for i in range(n):
        total += mass_kg[i]
        for j in range(3):
            c[j] += mass_kg[i] * r_m[i, j]
    for j in range(3):
        c[j] /= total
    a0 = _perturbing_accel(c, theta_rad, block)
    grad = np.empty((3, 3))       # grad[i, j] = d a_i / d r_j
    h = GRADIENT_STEP_M
    for j in range(3):
        c[j] += h
        ap = _perturbing_accel(c, theta_rad, block)
        c[j] -= 2.0 * h
        am = _perturbing_accel(c, theta_rad, block)
        c[j] += h
        for i in range(3):
            grad[i, j] = (ap[i] - am[i]) / (2.0 * h)
    out = np.empty_like(r_m)
    for k in range(n):
        d0 = r_m[k, 0] - c[0]
        d1 = r_m[k, 1] - c[1]
        d2 = r_m[k, 2] - c[2]
        for i in range(3):
            out[k, i] = mass_kg[k] * (a0[i] + grad[i, 0] * d0 + grad[i, 1] * d1 + grad[i, 2] * d2)
    return out


@njit
def _apply(ptr, cols, vals, blocks_m, offset):
    """Sparse rows (CSR: ptr, cols, vals) times blocks (n_blocks, 3), plus offset blocks when given."""
    n = ptr.shape[0] - 1
    out = np.zeros((n, 3))
    for k in range(n):
        for e in range(ptr[k], ptr[k + 1]):
            b = cols[e]
            w = vals[e]
            for j in range(3):
                out[k, j] += w * (blocks_m[b, j] + offset[b, j])
    return out


@njit
def _scatter(ptr, cols, vals, forces, generalized):
    """generalized (n_blocks, 3) += interpolation^T forces (n_points, 3): virtual work."""
    for k in range(ptr.shape[0] - 1):
        for e in range(ptr[k], ptr[k + 1]):
            b = cols[e]
            w = vals[e]
            for j in range(3):
                generalized[b, j] += w * forces[k, j]


@njit
def _gravity_load(q, q_t, ptr, cols, vals, reference, mass_kg, theta_rad, block, mode, with_velocity):
    """Load-point positions and velocities (n, 3) and generalized non-central gravity (n_blocks, 3).

    mode 0: no gravity, 1: exact at every point, 2: linear expansion about the mass centre.
    The interpolation is sparse (CSR). One compiled call per right-hand side: numpy's
    per-operation overhead was most of the cost.
    """
    blocks_q = q.reshape((-1, 3))
    x = _apply(ptr, cols, vals, reference, blocks_q)
    if with_velocity:
        v = _apply(ptr, cols, vals, q_t.reshape((-1, 3)), np.zeros_like(reference))
    else:
        v = np.zeros((0, 3))
    generalized = np.zeros_like(reference)
    if mode == 1:
        _scatter(ptr, cols, vals, perturbing_gravity_forces(x, theta_rad, mass_kg, block), generalized)
    elif mode == 2:
        _scatter(ptr, cols, vals, perturbing_gravity_forces_linear(x, theta_rad, mass_kg, block), generalized)
    return x, v, generalized


@njit
def _add_scattered(ptr, cols, vals, forces, generalized):
    """generalized += interpolation^T forces, returned flat (3 n_blocks,)."""
    _scatter(ptr, cols, vals, np.ascontiguousarray(forces), generalized)
    return generalized.reshape(-1)


GRAVITY_EXPANSIONS = ("exact", "linear")


def _empty_sparse(n):
    matrix = exu.MatrixContainer()
    matrix.SetWithSparseMatrixCSR(n, n, np.zeros((0, 3)), useDenseMatrix=False)
    return matrix


def add_distributed_loads(mbs, points, *, gravity_block=None, earth_angle_rad=0.0, extra_loads=None,
                          gravity_expansion="exact", state=None):
    """Add the one GenericODE2 that carries the non-central gravity and ``extra_loads``.

    ``gravity_block`` comes from ``edt_exudyn.gravity.gravity_block`` (None or "kepler": no
    Python gravity); the Earth angle at simulation time t is earth_angle_rad + omega_E t (used
    by the harmonics only). ``gravity_expansion``: "exact" (every point) or "linear" (see the
    module docstring). ``state``: a ``LoadState`` to count calls and note a Ctrl-C. Returns the
    object number, or None (adding nothing) when there is no load to carry, so that a
    central-gravity run keeps exudyn's all-C++ speed.
    """
    if gravity_expansion not in GRAVITY_EXPANSIONS:
        raise ValueError(f"`gravity_expansion` must be one of {GRAVITY_EXPANSIONS}, got {gravity_expansion!r}")
    has_gravity = gravity_block is not None and int(gravity_block[0]) != KIND_KEPLER
    if not has_gravity and extra_loads is None:
        return None
    mode = 0 if not has_gravity else (1 if gravity_expansion == "exact" else 2)
    block = np.ascontiguousarray(gravity_block if has_gravity else np.zeros(5), dtype=float)
    interpolation = np.asarray(points.interpolation, dtype=float)
    rows, cols_ = np.nonzero(interpolation)        # CSR of the interpolation (row-major order)
    ptr = np.searchsorted(rows, np.arange(interpolation.shape[0] + 1)).astype(np.int64)
    cols = cols_.astype(np.int64)
    vals = np.ascontiguousarray(interpolation[rows, cols_])
    reference = np.ascontiguousarray(points.reference_blocks_m, dtype=float)
    mass = np.ascontiguousarray(points.mass_kg, dtype=float)
    n_coordinates = reference.size
    state = LoadState() if state is None else state

    with_velocity = extra_loads is not None
    no_rates = np.zeros(0)

    def evaluate(t, q, q_t):
        # exudyn passes q and q_t as lists (fromiter is the fastest conversion); q_t is converted
        # only when a load needs velocities
        theta = earth_angle_rad + OMEGA_EARTH_RAD_S * t
        x, velocities, generalized = _gravity_load(
            np.fromiter(q, float, n_coordinates), np.fromiter(q_t, float, n_coordinates) if with_velocity else no_rates,
            ptr, cols, vals, reference, mass, theta, block, mode, with_velocity)
        if extra_loads is None:
            return generalized.reshape(-1)
        return _add_scattered(ptr, cols, vals, extra_loads(t, x, velocities), generalized)

    def force(mbs, t, item_number, q, q_t):
        state.calls += 1
        try:
            return evaluate(t, q, q_t)
        except KeyboardInterrupt:
            state.interrupted = True     # simulate() stops at the next output step
            return evaluate(t, q, q_t)

    zero = _empty_sparse(n_coordinates)

    def jacobian(mbs, t, item_number, q, q_t, f_ode2, f_ode2_t):
        return zero

    return mbs.AddObject(eii.ObjectGenericODE2(
        nodeNumbers=list(points.node_numbers),
        massMatrix=_empty_sparse(n_coordinates),
        forceUserFunction=force, jacobianUserFunction=jacobian))
