"""Distributed Python loads on the flexible tether: one ObjectGenericODE2, one call per RHS.

Every position-dependent load that exudyn does not compute in C++ (the non-central gravity: J2
or spherical harmonics; the Lorentz force and drag later, through ``extra_loads``) goes through
a single ``ObjectGenericODE2`` with a zero mass matrix whose ``forceUserFunction`` evaluates
all load points at once (numpy and numba), at every right-hand-side evaluation. One call per
node (``LoadForceVector`` user functions) is slower (docs/performance.md, "Flexible tether
loads"), and a force held constant over a step puts the orbit off by tens of metres
(docs/exudyn-notes.md). The compiled kernels
are in physics/kernels/tether_loads.py. An ``extra_loads`` object with a ``generalized(t, q, q_t, theta)``
method (physics/tether/model.py ``FlexibleLoads``) takes the whole evaluation, gravity included, in one
compiled call; a plain callable gets the load points and returns their forces.

Load points are linear combinations of node coordinates, so the same code serves both
discretisations: a mass point or rigid-body reference point is one coordinate block, and a
Gauss point of an ANCF cable is the cubic Hermite combination of its element's positions and
slopes. Generalized forces are the transpose of that map (virtual work), which is the
consistent load vector of the element.

Sign convention, checked in tests/test_tether.py: the vector returned by the
``forceUserFunction`` is added to the right-hand side, M q_tt = ... + f_user; its argument
``q`` holds the nodes' displacement coordinates (current minus reference), not positions.

Implicit solvers (generalized-alpha) need the Jacobian of every force. exudyn differentiates a
GenericODE2 numerically (one force call per coordinate: several times the calls per step,
docs/performance.md, "Flexible tether loads"), so the object declares a zero Jacobian instead (``jacobianUserFunction``,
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

Inside the run loop a signal only sets a flag (interrupt.stop_requests) and never raises here.
A ``KeyboardInterrupt`` raised inside this object's user function (a signal before the loop, in
the stepper's first evaluation; or in an abandonable block: the first run's compile, where numba
compiles the loads inside that call) is not evaluated again (that started the compile over, a
minute on a cold cache): the user function notes the signal's name in ``LoadState.interrupted``
and lets the exception through; exudyn turns it into its ``ModelError``, which the stepper turns
back into the ``KeyboardInterrupt`` (engine/flexible_solver.py, ``TetherStepper._interrupted``).
"""
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import exudyn as exu
import exudyn.itemInterface as eii

from edt_exudyn.constants import OMEGA_EARTH_RAD_S
from edt_exudyn.physics.kernels.gravity_sh import KIND_KEPLER
from edt_exudyn.physics.kernels.layout import GRAVITY_KIND
from edt_exudyn.physics.kernels.tether_loads import (GRADIENT_STEP_M, GRAVITY_EXACT, GRAVITY_LINEAR, GRAVITY_NONE,  # noqa: F401
                                    perturbing_gravity_forces, perturbing_gravity_forces_linear, gravity_load,
                                    scatter)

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
    ``interrupted`` is the name of the signal ("SIGINT", "SIGTERM") whose KeyboardInterrupt was
    raised inside one, "" when none (see the module docstring)."""
    calls: int = 0
    interrupted: str = ""
    same_step: bool = False        # implicit solver: later calls at one t may reuse the first's electrics
    extra: dict = field(default_factory=dict)


GRAVITY_EXPANSIONS = ("exact", "linear")


def _csr(interpolation):
    """(ptr, cols, vals): the interpolation matrix in compressed sparse rows (row-major order)."""
    interpolation = np.asarray(interpolation, dtype=float)
    rows, cols = np.nonzero(interpolation)
    ptr = np.searchsorted(rows, np.arange(interpolation.shape[0] + 1)).astype(np.int64)
    return ptr, cols.astype(np.int64), np.ascontiguousarray(interpolation[rows, cols])


def _empty_sparse(n):
    matrix = exu.MatrixContainer()
    matrix.SetWithSparseMatrixCSR(n, n, np.zeros((0, 3)), useDenseMatrix=False)
    return matrix


def add_distributed_loads(mbs, points, *, gravity_block=None, earth_angle_rad=0.0, extra_loads=None,
                          gravity_expansion="exact", state=None):
    """Add the one GenericODE2 that carries the non-central gravity and ``extra_loads``.

    ``gravity_block`` comes from ``edt_exudyn.physics.gravity.gravity_block`` (None or "kepler": no
    Python gravity); the Earth angle at simulation time t is earth_angle_rad + omega_E t (used
    by the harmonics only). ``gravity_expansion``: "exact" (every point) or "linear" (see the
    module docstring). ``state``: a ``LoadState`` to count calls and note a Ctrl-C. Returns the
    object number, or None (adding nothing) when there is no load to carry, so that a
    central-gravity run keeps exudyn's all-C++ speed.
    """
    if gravity_expansion not in GRAVITY_EXPANSIONS:
        raise ValueError(f"`gravity_expansion` must be one of {GRAVITY_EXPANSIONS}, got {gravity_expansion!r}")
    has_gravity = gravity_block is not None and int(gravity_block[GRAVITY_KIND]) != KIND_KEPLER
    if not has_gravity and extra_loads is None:
        return None
    mode = GRAVITY_NONE if not has_gravity else (GRAVITY_EXACT if gravity_expansion == "exact" else GRAVITY_LINEAR)
    block = np.ascontiguousarray(gravity_block if has_gravity else np.zeros(5), dtype=float)
    ptr, cols, vals = _csr(points.interpolation)
    reference = np.ascontiguousarray(points.reference_blocks_m, dtype=float)
    mass = np.ascontiguousarray(points.mass_kg, dtype=float)
    n_coordinates = reference.size
    state = LoadState() if state is None else state

    with_velocity = extra_loads is not None
    no_rates = np.zeros(0)
    fused = hasattr(extra_loads, "generalized")
    if fused:
        extra_loads.bind(ptr, cols, vals, reference, mass, block, mode)

    def evaluate(t, q, q_t):
        # exudyn passes q and q_t as lists (fromiter is the fastest conversion); q_t is converted
        # only when a load needs velocities
        theta = earth_angle_rad + OMEGA_EARTH_RAD_S * t
        q = np.fromiter(q, float, n_coordinates)
        q_t = np.fromiter(q_t, float, n_coordinates) if with_velocity else no_rates
        if fused:
            return extra_loads.generalized(t, q, q_t, theta, state.same_step)
        x, velocities, generalized = gravity_load(q, q_t, ptr, cols, vals, reference, mass, theta, block, mode,
                                                  with_velocity)
        if extra_loads is not None:
            scatter(ptr, cols, vals, np.ascontiguousarray(extra_loads(t, x, velocities)), generalized)
        return generalized.reshape(-1)

    def force(mbs, t, item_number, q, q_t):
        state.calls += 1
        try:
            return evaluate(t, q, q_t)
        except KeyboardInterrupt as exc:
            # interrupt.raise_interrupt's argument is the signal's name: kept for the exit code
            state.interrupted = str(exc.args[0]) if exc.args else "SIGINT"
            raise

    zero = _empty_sparse(n_coordinates)
    # a load object may declare Jacobian terms (triplets of q, f_ODE2, f_ODE2_t) that Newton needs at long
    # steps (a relative system's: relative_frame.py); none: the zero Jacobian of the module docstring
    terms = extra_loads.jacobian_terms() if hasattr(extra_loads, "jacobian_terms") else None
    if terms is not None:
        def jacobian(mbs, t, item_number, q, q_t, f_ode2, f_ode2_t):
            matrix = exu.MatrixContainer()
            matrix.SetWithSparseMatrixCSR(n_coordinates, n_coordinates,
                                          terms(np.fromiter(q, float, n_coordinates), f_ode2, f_ode2_t),
                                          useDenseMatrix=False)
            return matrix
    else:
        def jacobian(mbs, t, item_number, q, q_t, f_ode2, f_ode2_t):
            return zero

    return mbs.AddObject(eii.ObjectGenericODE2(
        nodeNumbers=list(points.node_numbers),
        massMatrix=_empty_sparse(n_coordinates),
        forceUserFunction=force, jacobianUserFunction=jacobian))
