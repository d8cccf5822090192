"""Run a built tether system with exudyn, quietly, and return arrays sampled at a fixed step.

Explicit solvers (``"verlet"``, ``"rk44"``) are bounded by the fastest axial wave: the step is
picked from the highest axial frequency of the straight tether between its two bodies (an
exact small eigenproblem, see ``max_axial_frequency_rad_s``), times a safety factor.
``"generalized_alpha"`` is implicit and steps over the axial waves (numerically damped); its
default step of 0.5 s keeps the centre-of-mass orbit error near a metre over two orbits
(docs/exudyn-notes.md). With it, the tension-only chain is a set of linear springs switched
on and off by an active set after every step's Newton solve (tension.ActiveSet; any spring user
function removes exudyn's analytic Jacobian and Newton fails at orbital coordinates).
In inertial coordinates it computes one Jacobian per step and reuses it over that step's Newton iterations
(exudyn's modified Newton with ``modifiedNewtonJacUpdatePerStep``; exudyn switches to full Newton
when the iteration contracts badly). On the 10-element ANCF tether of EM1-tape this needs half the
Jacobians of full Newton (2066 against 4388 over 2000 steps, 2.2 iterations per step either way)
and gives the same run: over 1000 s both end 0.26 m (centre of mass), 0.20 m (shape) off the RK44
reference. The inertial chain needs one iteration per step, so there it changes nothing; the chain in the
centre-of-mass frame takes a Jacobian at every iteration (``newton_jacobian_of``). exudyn's modified
Newton proper (``newton_jacobian = "kept"``: the Jacobian kept across steps) was measured to go silently
wrong on the ANCF tether (2 km, 10 elements, 1500 s): at 0.125 s the centre of mass ended 46 m
off an RK44 reference with every step reported converged, while full Newton stayed within 2 cm,
and at 0.0625 s modified Newton with relative tolerance 1e-8 or 1e-9 drifted by 24 m to 2 km
(Newton's residual cannot get much below ~1e-9 relative at coordinates of 7e6 m). The later
iterations of a step reuse the first one's OML solution (model.FlexibleLoads). Steps below ~0.1 s with
generalized-alpha are not advised; use an explicit solver there. Its spectral radius at infinity
is 0.6 for the chain (exudyn's default 0.9): on EM1-tape's uncontrolled 41-point chain at 0.5 s, 0.9
let Newton need 50-115 iterations per step from t = 10 h on (the run slowed 40-fold), 0.6 kept 4
load calls per step; the orbit, libration and string modes (omega h < 0.01) are not damped by
either. ANCF takes 1.0 in inertial coordinates (no numerical damping): at 0.6 the 20-element EM1-tape tether's centre of
mass took ~0.2 m/s kicks with every step converged, 240 m off the chain after 600 s (0.9: 78 m,
1.0: 0.06 m; docs/flexible-convergence.md). The active set cannot carry a slack chain (a 1 kg end
mass on EM1-tape: a spurious 4e4 N snap at its first slack): with ``slack_solver`` the stepper
checks the chain after every generalized-alpha step and keeps its rollback at every step's start (the
grid points); a step that ends slack (``TetherStepper.slack_step_stop``; at the frame's 20 s steps a
chain slack between 600 s rows, carried to the row, had broken on a spurious 428 N), or that failed
with a slack element, is taken again on that explicit solver from its start, at its stable step shortened
to divide the implicit step (``TetherStepper._switch_to_explicit``); the run goes back to
generalized-alpha at the first grid point once no explicit step has started slack for the taut hold
(``TetherStepper._taut_hold_s``: 5 axial periods, doubled for an episode that follows a switch back
within its hold). Before, retaken from the last row and held for 3 rows, an episode of PER1-flexible cost
>= 1,800 s of RK44 (docs/flexible-convergence.md, "Slack episodes"). Any failure inside a step (exudyn's error, a load or hook
that raised, a non-finite state) is a named stop with the rows so far kept (``TetherStepper._step_error``).
With a centre-of-mass frame (``handles.frame``, physics/tether/relative_frame.py) exudyn's coordinates
are relative: generalized-alpha's default step is ``RELATIVE_STEP_S`` here (the run driver asks for the
case's own, step_rule.py: at most that) and its spectral radius for ANCF 0.3 (``spectral_radius_of``;
10 ANCF elements of EM1-tape, current ramped, lateral damping 0.2, at 20 s over 1200 s: 1.0 took 18
Newton iterations a step, 0.6 took 9, both 0.11 m off the guard's orbit, tensions 0.0028 and 0.0003 N
from the inertial 0.5 s run's; docs/exudyn-notes.md), with full Newton (``newton_jacobian_of``).

Every output step is checked: Velocity Verlet past its stability limit can report success with
a destroyed tether, so a non-finite state or a tether longer than 1.5 L raises
``TetherDestroyedError`` (as does a failing exudyn solver), or, with ``stop_on_error``, ends the
run with what was computed. The solver is a run_driver.Stepper (:class:`TetherStepper`): the run
driver runs it in chunks of steps, so Ctrl-C ends the run cleanly within a chunk
(``stop_reason``), and per-sample checks (``TetherStepper.checks``; ``simulate``'s ``callback``)
see every output sample (a controller, a stop condition).
Per-step work (the libration switch, the bodies' gravity-gradient torques) runs in exudyn's
pre-step hook with the state at the start of the step (``step_hooks``).
"""
import math
import sys
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import exudyn as exu

from edt_exudyn.physics.kernels.status import (STATUS_BROKEN, STATUS_DONE, STATUS_ERROR, STATUS_INTERRUPTED,
                                              STATUS_NOT_FINITE, STATUS_PAUSED, STATUS_UNPHYSICAL)
from edt_exudyn.engine.run_driver import Stepper, StopAltitude, drive

from edt_exudyn.physics.tether.bodies import BodyTorques
from edt_exudyn.physics.tether.relative_frame import RELATIVE_STEP_S
from edt_exudyn.physics.tether.tension import (GAUSS5_W, GAUSS5_XI, MAX_STRETCH, MAX_SWITCH_ITERATIONS, ActiveSet, cable_derivative,
                      element_tensions, gauss_tensions, slack_statistics)

SOLVERS = {
    "verlet": exu.DynamicSolverType.VelocityVerlet,
    "rk44": exu.DynamicSolverType.RK44,
    "generalized_alpha": exu.DynamicSolverType.GeneralizedAlpha,
}
# h * omega_max at the stability limit for an undamped oscillator: central differences 2,
# classical Runge-Kutta 2 sqrt(2) (where its stability region meets the imaginary axis)
STABILITY_LIMIT = {"verlet": 2.0, "rk44": 2.0 * np.sqrt(2.0)}
STEP_SAFETY = 0.8
IMPLICIT_STEP_S = 0.5
NEWTON_JACOBIANS = ("iteration", "step", "kept")   # when Newton's Jacobian is renewed (newton_jacobian_of)
SPECTRAL_RADIUS = 0.6    # generalized-alpha's numerical damping at infinity (exudyn's default: 0.9)
ANCF_SPECTRAL_RADIUS = 1.0   # ANCF: no numerical damping (module docstring: 0.6 let the orbit drift by km)
FRAME_ANCF_SPECTRAL_RADIUS = 0.3   # ANCF in the centre-of-mass frame (spectral_radius_of)
NEWTON_TOLERANCE = 1e-8      # exudyn's relative residual tolerance
# ANCF: Newton's relative residual stalls at a round-off floor that grows with the element count
# (1.1-1.5e-8 at 40 elements of EM1-tape, ~6e-9 at 20): at exudyn's 1e-8 every step of 40 elements
# failed and was retried (~330 iterations a step), 20 took 5.2 a step; the tolerance is kept ~2.5
# times above that floor from 14 elements on (docs/exudyn-notes.md)
ANCF_TOLERANCE_PER_ELEMENT = 7.5e-10
# a chain on the slack solver goes back to generalized-alpha at the first grid point (the implicit
# step) once no RK44 step has started with a slack element for this many periods of its first axial
# mode (the snap's ringing, which generalized-alpha's long step cannot carry: TetherStepper._taut_hold_s)
TAUT_AXIAL_PERIODS = 5.0
# a slack episode that follows a switch back within its hold (the chain bouncing slack and taut)
# doubles the next hold, up to 2 ** TAUT_BACKOFF_MAX times (no thrashing between the solvers)
TAUT_BACKOFF_MAX = 5
DESTROYED_LENGTH_RATIO = 1.5
# no tether material survives a strain of 5 %: metals yield near 0.4 % (aluminium: 300 MPa at
# E = 70 GPa), high-strength fibres (Kevlar, Dyneema) break at 3-4 % (manufacturers' data sheets)
MAX_STRAIN = 0.05
# every stop names its cause (issue 23, item 5): exudyn's SolveSteps can fail with an empty error string
NO_REASON = ("exudyn gave no error text (with generalized-alpha possibly a step whose Newton iteration did not "
             "converge: try a smaller simulation.flex_step_s)")
# exudyn converts timeIntegration.numberOfSteps to a 32-bit integer when it derives the step
# (endTime - startTime) / numberOfSteps: beyond this it became INT_MIN, a negative step, and RK44 at
# 7.5 ms over PER1-flexible's remaining 385 days (4.4e9 steps) integrated backwards into NaN within
# 27 steps. The settings then span fewer rows (exudyn steps on past their endTime: _solve sets it).
MAX_SOLVER_STEPS = 2 ** 31 - 1


class TetherDestroyedError(RuntimeError):
    """The run ended with a non-finite state or a torn-apart tether (usually: step too large);
    ``status`` its code (physics/kernels/status.py), which a run stopped on it reports."""

    status = STATUS_UNPHYSICAL


class SolverFailedError(TetherDestroyedError):
    """exudyn's solver reported a failure (its error string in the message), or raised: a user
    function (the loads, a step hook) failed inside a step."""

    status = STATUS_ERROR


class NonFiniteStateError(TetherDestroyedError):
    """The system's coordinates or rates became non-finite inside an output step."""

    status = STATUS_NOT_FINITE


class SlackStepError(TetherDestroyedError):
    """A tension-only chain on generalized-alpha ended a step with a slack element (raised from the
    pre-step hook when a slack solver waits: TetherStepper._start_solver)."""


@dataclass(frozen=True)
class TetherRun:
    """Arrays sampled every ``output_step_s``; points and elements ordered mother -> end.

    Libration angles are those of the line from the lower to the upper body (mother to end
    for deployment "up") in the orbital frame of the centre of mass (e_r radial, e_n orbit
    normal, e_t = e_n x e_r): in-plane = atan2(u.e_t, u.e_r), out-of-plane = asin(u.e_n).
    Tension is the axial force (N) per element: the chain's springs (tension-only: never
    negative, under every solver), or for ANCF the force the element transmits to its nodes
    (negative = compression; tension.element_tensions; the raw Gauss-point values, which carry
    the interpolation's locking error, are ``tension_gauss_N``).
    """
    time_s: np.ndarray                   # (n_out,)
    positions_m: np.ndarray              # (n_out, N+1, 3) tether points (attachment points at the ends)
    velocities_m_s: np.ndarray           # (n_out, N+1, 3)
    body_positions_m: np.ndarray         # (n_out, 2, 3) centres of mass of mother and end body
    body_velocities_m_s: np.ndarray      # (n_out, 2, 3)
    cm_position_m: np.ndarray            # (n_out, 3) whole system
    cm_velocity_m_s: np.ndarray          # (n_out, 3)
    tension_N: np.ndarray                # (n_out, N)
    tether_length_m: np.ndarray          # (n_out,) lumped: sum of the chords; ANCF: arc length of the cable
    libration_inplane_deg: np.ndarray    # (n_out,)
    libration_outplane_deg: np.ndarray   # (n_out,)
    tension_max_N: float                 # largest sampled tension (N), all elements
    solver: str
    step_s: float
    wall_time_s: float
    stop_reason: str = "duration"        # "duration", "callback" (a per-sample check), "interrupted" or "error: ..."
    # physics/kernels/status.py code of the stop: STATUS_DONE ("duration", or a caller's own stop), a check's
    # (the deorbit altitude, ...), STATUS_INTERRUPTED, or the error's (STATUS_UNPHYSICAL, STATUS_ERROR: exudyn failed)
    status: int = STATUS_DONE
    load_calls: int = 0                  # evaluations of the Python load object (0: none)
    solver_stats: dict = None            # exudyn's step and Newton counters of the run
    slack_fraction: np.ndarray = None    # (n_out,) elements with tension <= 0
    tension_min_N: np.ndarray = None     # (n_out,) smallest element tension
    tension_gauss_N: np.ndarray = None   # ANCF: (n_out, 2N) tension at the Gauss points
    body_rotations: np.ndarray = None    # lumped: (n_out, 2, 3, 3) body-to-inertial rotation matrices


@dataclass(frozen=True)
class Sample:
    """One output sample, handed to ``simulate``'s callback: the fields of TetherRun at one time."""
    time_s: float
    positions_m: np.ndarray              # (N+1, 3)
    velocities_m_s: np.ndarray           # (N+1, 3)
    body_positions_m: np.ndarray         # (2, 3)
    body_velocities_m_s: np.ndarray      # (2, 3)
    cm_position_m: np.ndarray            # (3,)
    cm_velocity_m_s: np.ndarray          # (3,)
    tension_N: np.ndarray                # (N,)


def max_axial_frequency_rad_s(model):
    """Highest axial (and bending, for ANCF) frequency of the straight tether with its bodies.

    Exact eigenvalues of the linearised 1D problem: for ``lumped_mass`` the spring-mass chain
    (tends to 2 sqrt(EA / (rho A)) / Le), for ``ancf`` the assembled cubic Hermite rod with
    consistent mass (tends to sqrt(42 EA / (rho A)) / Le with heavy end bodies). Rigid-body
    rotation modes from attachment offsets are not included.
    """
    n_el, le, rho_a = model.elements, model.element_length_m, model.mass_per_length_kg_m
    bodies = (model.mother_mass_kg, model.end_mass_kg)
    if model.discretisation == "lumped_mass":
        mass = np.r_[bodies[0] + rho_a * le / 2, np.full(n_el - 1, rho_a * le), bodies[1] + rho_a * le / 2]
        k = model.axial_stiffness_N / le
        stiffness = k * (np.diag(np.r_[1.0, np.full(n_el - 1, 2.0), 1.0])
                         - np.diag(np.ones(n_el), 1) - np.diag(np.ones(n_el), -1))
        return float(np.sqrt(scipy.linalg.eigvalsh(stiffness, np.diag(mass))[-1]))
    # element matrices in xi = x/Le with dofs (u0, Le u0', u1, Le u1'), 5-point Gauss (exact)
    xg, wg = np.polynomial.legendre.leggauss(5)
    xi, w = (xg + 1) / 2, wg / 2
    shape = np.array([1 - 3 * xi**2 + 2 * xi**3, xi - 2 * xi**2 + xi**3, 3 * xi**2 - 2 * xi**3, xi**3 - xi**2])
    d1 = np.array([6 * xi**2 - 6 * xi, 1 - 4 * xi + 3 * xi**2, 6 * xi - 6 * xi**2, 3 * xi**2 - 2 * xi])
    d2 = np.array([12 * xi - 6, 6 * xi - 4, 6 - 12 * xi, 6 * xi - 2])
    n = 2 * n_el + 2
    mass, axial, bending = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    for e in range(n_el):
        block = slice(2 * e, 2 * e + 4)
        mass[block, block] += rho_a * le * (shape * w) @ shape.T
        axial[block, block] += model.axial_stiffness_N / le * (d1 * w) @ d1.T
        bending[block, block] += model.bending_stiffness_N_m2 / le**3 * (d2 * w) @ d2.T
    mass[0, 0] += bodies[0]
    mass[-2, -2] += bodies[1]
    omega2 = max(scipy.linalg.eigvalsh(axial, mass)[-1], scipy.linalg.eigvalsh(bending, mass)[-1])
    return float(np.sqrt(omega2))


def first_axial_period_s(model):
    """Period (s) of the lowest axial mode of the straight lumped chain between its bodies (the
    bodies bouncing on the tether's axial stiffness; the rigid mode left out), for the switch back."""
    n_el, le, rho_a = model.elements, model.element_length_m, model.mass_per_length_kg_m
    mass = np.r_[model.mother_mass_kg + rho_a * le / 2, np.full(n_el - 1, rho_a * le), model.end_mass_kg + rho_a * le / 2]
    stiffness = model.axial_stiffness_N / le * (np.diag(np.r_[1.0, np.full(n_el - 1, 2.0), 1.0])
                                               - np.diag(np.ones(n_el), 1) - np.diag(np.ones(n_el), -1))
    return float(2.0 * np.pi / np.sqrt(scipy.linalg.eigvalsh(stiffness, np.diag(mass))[1]))


def stable_step_s(model, solver):
    """Largest explicit step (s) for ``solver`` with a margin, from the highest axial frequency.

    Kelvin-Voigt damping lowers the limit: for central differences h omega <= 2 (sqrt(1 + z^2) - z)
    with z = c omega / (2 EA) the damping ratio of that mode (Belytschko, Liu & Moran,
    Nonlinear Finite Elements, 2000, sec. 6.3); the same factor is applied to RK44.
    """
    if solver not in STABILITY_LIMIT:
        raise ValueError(f"`solver` must be one of {tuple(STABILITY_LIMIT)} for an explicit step, got {solver!r}")
    omega = max_axial_frequency_rad_s(model)
    zeta = model.axial_damping_N_s * omega / (2.0 * model.axial_stiffness_N)
    return STEP_SAFETY * STABILITY_LIMIT[solver] * (np.sqrt(1.0 + zeta**2) - zeta) / omega


def _rows_decide_the_grid(solver, handles):
    """True where exudyn's time grid must not depend on where a SolveSteps call ends: generalized-alpha on
    ANCF in the centre-of-mass frame, whose steps fail now and then (Newton gives up) and are taken again
    shorter, so that the grid after a failure followed the run driver's wall-time chunks and two runs of one
    case differed (docs/flexible-convergence.md). There every call spans whole output steps, and a shortened
    step lengthens again after any converged steps: exudyn's default asks for steps converged within 7
    iterations, which ANCF there rarely takes (10-20), so that a step once halved stayed short to the end of
    the call (the chunks had hidden it: each call starts at the full step); left short, EM1-tape's 10-element
    ANCF ran at 0.3 s steps and rang up to 70 I n^2 within 2.7 h."""
    return solver == "generalized_alpha" and handles.frame is not None and handles.model.discretisation == "ancf"


def newton_tolerance_of(model):
    """Newton's relative tolerance for ``model``: exudyn's 1e-8, for ANCF at least
    ANCF_TOLERANCE_PER_ELEMENT times the element count (1.5e-8 at 20, 3e-8 at 40; its comment)."""
    if model.discretisation == "ancf":
        return max(NEWTON_TOLERANCE, ANCF_TOLERANCE_PER_ELEMENT * model.elements)
    return NEWTON_TOLERANCE


def newton_jacobian_of(frame):
    """When generalized-alpha's Newton takes a new Jacobian: at every iteration ("iteration", full Newton)
    in a centre-of-mass frame, else once a step ("step", reused over its iterations). In the frame at
    its long steps one Jacobian a step converges linearly (the chain: 9.2 iterations, 5.6 Jacobians a
    step; exudyn refreshes it when the contraction is poor), full Newton quadratically (4.3): 1.38 times
    the speed and the same run to 4e-7 m (PER1-flexible, 0.05 days); 10 ANCF elements of EM1-tape at 10 s
    3,884 against 3,296 sim days per CPU day and a little closer to RK44 (docs/exudyn-notes.md)."""
    return "iteration" if frame is not None else "step"


def spectral_radius_of(model, frame):
    """Generalized-alpha's spectral radius at infinity: SPECTRAL_RADIUS (0.6) for the chain; for ANCF,
    ANCF_SPECTRAL_RADIUS (1.0, none) in inertial coordinates and FRAME_ANCF_SPECTRAL_RADIUS (0.3) in the
    frame, where damping the axial mode the current rings (4 s on EM1-tape, quasi-static for the orbit)
    halves Newton's iterations: 10 ANCF elements of EM1-tape at 10 s, 0.05 days, against inertial RK44:
    5,336 sim days per CPU day, 0.33 m and 0.032 deg, against 0.6's 3,884, 0.22 m and 0.014 deg
    (0: 5,039, 0.63 m, 0.127 deg; docs/exudyn-notes.md)."""
    if model.discretisation != "ancf":
        return SPECTRAL_RADIUS
    return ANCF_SPECTRAL_RADIUS if frame is None else FRAME_ANCF_SPECTRAL_RADIUS


def _settings(solver, n_steps, end_time_s, spectral_radius=None, newton_jacobian="step",
              newton_tolerance=None):
    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.solverType = SOLVERS[solver]
    ti.numberOfSteps = n_steps
    ti.endTime = end_time_s
    ti.verboseMode = 0
    ti.explicit.useLieGroupIntegration = True      # rigid bodies are rotation-vector Lie group nodes
    ti.explicit.computeEndOfStepAccelerations = False
    settings.show.statistics = settings.show.computationTime = False
    settings.solution.file.write = False
    settings.solution.sensors.active = False       # read with GetSensorValues at each output step
    settings.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    settings.parallel.numberOfThreads = 1
    ti.generalizedAlpha.spectralRadius = SPECTRAL_RADIUS if spectral_radius is None else spectral_radius
    if newton_jacobian not in NEWTON_JACOBIANS:
        raise ValueError(f"newton_jacobian {newton_jacobian!r}: one of {NEWTON_JACOBIANS}")
    ti.newton.useModifiedNewton = newton_jacobian != "iteration"
    ti.newton.modifiedNewtonJacUpdatePerStep = newton_jacobian == "step"    # module docstring
    if newton_tolerance is not None:
        ti.newton.relativeTolerance = newton_tolerance
    return settings


def _read(mbs, sensors, model, frame=None):
    """One sample of the current state: point values (N+1, d) and rates, bodies (2, 3) x 2,
    tensions (N,) (the chain's spring forces; ANCF's recovered from the nodes, tension.py), body
    rotations (2, 3, 3) or (0,); inertial (relative coordinates plus the centre-of-mass ``frame``'s state)."""
    def get(numbers):
        return np.array([mbs.GetSensorValues(n) for n in numbers], dtype=float)
    rotations = get(sensors.body_rotation).reshape(-1, 3, 3) if sensors.body_rotation else np.zeros((0, 3, 3))
    points, rates = get(sensors.point_position), get(sensors.point_velocity)
    if model.discretisation == "ancf":
        tension = element_tensions(points[:, :3], points[:, 3:], rates[:, :3], rates[:, 3:], model)
    else:
        tension = get(sensors.tension).reshape(-1)
    bodies, body_rates = get(sensors.body_position)[:, :3], get(sensors.body_velocity)[:, :3]
    if frame is not None:
        r, v = frame.settle()
        points[:, :3] += r
        rates[:, :3] += v
        bodies, body_rates = bodies + r, body_rates + v
    return (points, rates, bodies, body_rates, tension, rotations)


def _sample(handles, t_s, sample):
    points, rates, body_positions, body_velocities, tension, _ = sample
    slopes = slope_rates = None
    if handles.model.discretisation == "ancf":
        slopes, slope_rates = points[:, 3:], rates[:, 3:]
    return Sample(t_s, points[:, :3], rates[:, :3], body_positions, body_velocities,
                  handles.center_of_mass(body_positions, points[:, :3], slopes),
                  handles.center_of_mass(body_velocities, rates[:, :3], slope_rates), tension)


def simulate(mbs, handles, duration_s, output_step_s, *, callback=None, progress=None, **options):
    """Integrate the system from its built initial state for ``duration_s`` seconds: a
    :class:`TetherStepper` through run_driver.drive; returns its TetherRun.

    One exudyn solver runs the whole span, stopped at every output step to read the sensors
    (exudyn's own sensor sampling falls one step late once the accumulated time rounds below the
    grid, and restarting a solver per output step costs generalized-alpha accuracy: 8 m instead
    of 2 m over two orbits). The tether is checked at each output step, so a destroyed run stops
    early. The built initial state is restored at the end, so calls are repeatable.

    Parameters
    ----------
    mbs, handles : the pair returned by ``builder.build``
    duration_s, output_step_s : float
        Simulated span and sampling step (s); samples at 0, output_step_s, ... <= duration_s.
    callback : callable, optional
        ``callback(sample)`` with a ``Sample`` at t = 0 and after every output step; a true
        return value ends the run there (``stop_reason`` "callback").
    progress : callable, optional
        ``progress(t_s)`` after every chunk of steps (run_driver.drive).
    options : the keywords of :class:`TetherStepper` (solver, step_s, stop_on_error,
        spectral_radius, newton_jacobian, newton_tolerance, step_hooks, resume).

    Ctrl-C (SIGINT, SIGTERM, or a KeyboardInterrupt from the callbacks) ends the run within a
    chunk with ``stop_reason`` "interrupted" and the samples computed so far.

    Raises
    ------
    TetherDestroyedError
        If the state is non-finite or the tether is longer than 1.5 L at any sample, or the
        exudyn solver fails (unless ``stop_on_error``).
    """
    options.setdefault("stop_on_error", False)
    stepper = TetherStepper(mbs, handles, duration_s, output_step_s, **options)
    if callback is not None:
        stepper.checks.append(lambda sample: (STATUS_DONE, None) if callback(sample) else None)
    return drive(stepper, stepper.end_s, StopAltitude(-np.inf, False, 0.0), progress=progress)


def _checked_step_s(model, solver, duration_s, output_step_s, step_s, frame=None):
    """The integration step asked for (None: the solver's default), or a ValueError naming the argument."""
    if solver not in SOLVERS:
        raise ValueError(f"`solver` must be one of {tuple(SOLVERS)}, got {solver!r}")
    if not (output_step_s > 0.0 and duration_s >= output_step_s):
        raise ValueError(f"`output_step_s` must be positive and at most `duration_s`, "
                         f"got {output_step_s} and {duration_s}")
    if solver != "generalized_alpha" and model.discretisation == "ancf" and model.rigid_ends:
        raise ValueError(f"`solver` {solver!r} cannot take the ANCF tether's attachment offsets (its end bodies' "
                         "spherical joints are constraints): use 'generalized_alpha'")
    if step_s is None:
        implicit_s = IMPLICIT_STEP_S if frame is None else RELATIVE_STEP_S
        step_s = implicit_s if solver == "generalized_alpha" else stable_step_s(model, solver)
    if not step_s > 0.0:
        raise ValueError(f"`step_s` must be positive, got {step_s}")
    return step_s


@dataclass
class SlackEpisode:
    """Where a tension-only chain stands in its slack episodes (module docstring), as the slack
    solver's switches change it (TetherStepper._switch_to_explicit, _switch_to_implicit).

    ``solver_start`` (k, done): where the present solver started (TetherStepper._stats);
    ``grid_steps`` the slack solver's steps per grid point (the implicit step; 1 on generalized-alpha);
    ``probe`` the chain's linear axial law on the slack solver (tension.ActiveSet; None: on
    generalized-alpha); ``last_slack_s`` the start (s) of the last step seen slack; ``backoff`` how
    many times the taut hold is doubled and ``back_at_s`` the last switch back (s) (:meth:`hold_s`).
    A checkpoint holds the last two (:meth:`backoff_fields`, flexible_driver.FlexibleStepper).
    """
    solver_start: tuple
    grid_steps: int = 1
    probe: object = None
    last_slack_s: float = None
    backoff: int = 0
    back_at_s: float = None

    @property
    def on_slack_solver(self):
        return self.probe is not None

    def saw_slack(self, t_s):
        """A step that starts at ``t_s`` (s) with a slack element (the pre-step hook, a failed step, a row)."""
        self.last_slack_s = t_s

    def hold_s(self, axial_period_s):
        """How long (s) the chain must have been taut before the switch back: TAUT_AXIAL_PERIODS of its
        first axial mode (``axial_period_s``), doubled ``backoff`` times (TetherStepper._taut_hold_s)."""
        return TAUT_AXIAL_PERIODS * axial_period_s * 2.0 ** self.backoff

    def taut_s(self, t_s):
        """At a grid point ``t_s`` on the slack solver: the time (s) since the last step seen slack, this
        point included (the probe: the steps' starts are seen by the pre-step hook)."""
        if self.probe.axial_forces().min() <= 0.0:
            self.saw_slack(t_s)
        return t_s - self.last_slack_s

    def to_slack_solver(self, probe, grid_steps, solver_start, axial_period_s):
        """The switch to the slack solver: an episode whose slack came within the hold of the last switch
        back doubles the next hold (the chain bouncing slack and taut), up to TAUT_BACKOFF_MAX times; any
        other starts from the plain hold."""
        if self.back_at_s is not None and self.last_slack_s - self.back_at_s < self.hold_s(axial_period_s):
            self.backoff = min(self.backoff + 1, TAUT_BACKOFF_MAX)
        else:
            self.backoff = 0
        self.probe, self.grid_steps, self.solver_start = probe, grid_steps, solver_start

    def to_implicit(self, t_s, solver_start):
        """The switch back to generalized-alpha at ``t_s`` (s)."""
        self.probe, self.grid_steps, self.back_at_s, self.solver_start = None, 1, t_s, solver_start

    def backoff_fields(self):
        """``[backoff, back_at_s]`` (NaN: no switch back yet), a checkpoint's "slack_backoff"."""
        return np.array([self.backoff, math.nan if self.back_at_s is None else self.back_at_s])

    def restore_backoff(self, fields):
        """The back-off of :meth:`backoff_fields` (a resumed run)."""
        backoff, back_at_s = np.asarray(fields, dtype=float)
        self.backoff, self.back_at_s = int(backoff), (None if math.isnan(back_at_s) else float(back_at_s))


class TetherStepper(Stepper):
    """exudyn's solver over a built tether system as a run_driver.Stepper.

    ``advance`` runs at most ``max_steps`` steps per exudyn ``SolveSteps`` call and never past
    the next output sample (a signal is acted on within a chunk even when one output step takes
    minutes). At each output sample it reads the sensors, checks that the tether is intact and
    within its physical bounds (``_check_intact``, ``_check_physical``: TetherDestroyedError, or
    with ``stop_on_error`` a stop with the error's status), then calls the per-sample checks
    ``checks`` in order, each ``check(sample) -> None | (status, message)`` with a ``Sample``:
    the first that returns a status ends the run there, its row kept for a non-negative status
    (an end asked for: the deorbit altitude, a caller's stop) and dropped for an error (the row
    is garbage).

    ``solver``: {"verlet", "rk44", "generalized_alpha"}; ``step_s``: the integration step (default
    ``stable_step_s`` explicit, 0.5 s generalized-alpha), shortened so that ``output_step_s`` is
    a whole number of steps; ``spectral_radius`` generalized-alpha's at infinity (default 0.6 for the
    chain, ``ANCF_SPECTRAL_RADIUS`` 1.0 for ANCF, 0.3 for ANCF in the frame: ``spectral_radius_of``);
    ``newton_jacobian``: a Jacobian at every Newton iteration ("iteration"), at every step ("step") or
    kept across steps ("kept": exudyn's modified Newton, module docstring); default ``newton_jacobian_of``; ``newton_tolerance``: Newton's relative residual tolerance (default
    ``newton_tolerance_of``: exudyn's 1e-8, looser for ANCF from 14 elements on);
    ``step_hooks``: ``hook(mbs, t_s, q, q_t)`` before every step with the nodes' coordinates and
    rates in ``handles.nodes`` order (the libration switch; the bodies' gravity-gradient torques,
    bodies.BodyTorques, are always updated there); ``resume``: a :meth:`solver_state` of an earlier
    run of the same system, continued from its output sample ``k``: every vector generalized-alpha
    carries between steps is restored (the system state, the accelerations and exudyn's
    algorithmic accelerations, the time, the step size, the tension-only set), so the continued
    run repeats the uninterrupted one's steps bit for bit from most samples and within round-off
    from others (state exudyn does not expose, probably Newton's Jacobian); ``slack_solver``
    (None: off) the explicit solver a tension-only chain on generalized-alpha continues on once it
    goes slack (module docstring; ``solver_switch`` then says when and why).
    """

    # a slack step stops the output step at once and the slack solver retakes it from the grid point
    # before it (PER1-flexible's chain at 20 s steps, slack between 600 s rows, broke on a spurious 428 N
    # when carried to the row; retaken from the last row, an episode cost >= 1,800 s of RK44: _grid_rollback).
    # False (tests of the row path): the slack is carried to the row and retaken from the last row
    slack_step_stop = True

    def __init__(self, mbs, handles, duration_s, output_step_s, *, solver="verlet", step_s=None,
                 spectral_radius=None, newton_jacobian=None, newton_tolerance=None, step_hooks=(), resume=None,
                 stop_on_error=True, slack_solver=None):
        step_s = _checked_step_s(handles.model, solver, duration_s, output_step_s, step_s, handles.frame)
        self.per_output = int(np.ceil(output_step_s / step_s - 1e-9))
        self.step_s, self.output_step_s = output_step_s / self.per_output, output_step_s
        self.n_out = int(np.floor(duration_s / output_step_s + 1e-9))
        self.end_s = self.n_out * output_step_s
        if spectral_radius is None:      # ANCF's 1.0 is for inertial coordinates (module docstring)
            spectral_radius = spectral_radius_of(handles.model, handles.frame)
        if newton_tolerance is None:
            newton_tolerance = newton_tolerance_of(handles.model)
        if newton_jacobian is None:
            newton_jacobian = newton_jacobian_of(handles.frame)
        k0 = 0 if resume is None else int(resume["k"])
        self.settings = _settings(solver, *self._span(k0, 0, self.n_out * self.per_output), spectral_radius,
                                  newton_jacobian, newton_tolerance)
        self.mbs, self.handles, self.solver, self.stop_on_error = mbs, handles, solver, stop_on_error
        self.step_hooks, self.slack_solver = tuple(step_hooks), slack_solver
        self.solver_switch, self.rollback, self.prior_stats = None, None, None
        self.slack_step_s = None         # the step a slack element stopped (the pre-step hook), None: none
        self.solver_switches = []        # every change of solver, in order (solver_switch: the first)
        # what a switch back to the implicit solver restarts with (_switch_to_implicit)
        self.implicit_setup = (solver, self.step_s, spectral_radius, newton_jacobian, newton_tolerance)
        self.k0 = self.k = 0 if resume is None else int(resume["k"])
        self.done = 0                # steps taken into the output step after sample k
        self.episode = SlackEpisode(solver_start=(self.k, 0))
        self.budget = (1, 1, self.per_output)
        self.shrink = 0.0            # one output step may take minutes: cut a slow chunk at once
        if _rows_decide_the_grid(solver, handles):
            self.budget = (self.per_output,) * 3     # every SolveSteps call ends at an output row
            ti = self.settings.timeIntegration       # a shortened step may lengthen again (the function's doc)
            ti.adaptiveStepRecoveryIterations = ti.newton.maxIterations
        self.checks = []
        self.stop_reason, self.stop_detail = "duration", None
        self.first_checked = False
        self.load_state = handles.load_state
        self.load_state.interrupted = ""
        self.calls0 = self.load_state.calls
        self.closed = False
        self.start = time.perf_counter()
        try:
            self._start_solver(step_hooks, resume)
            self.samples = [_read(mbs, handles.sensors, handles.model, handles.frame)]
        except BaseException:
            self.close()
            raise

    def _start_solver(self, step_hooks, resume):
        mbs, handles, settings = self.mbs, self.handles, self.settings
        # tension-only springs are a user function, which generalized-alpha cannot take: active set
        implicit = self.solver == "generalized_alpha"
        # a step's later Newton iterations reuse its electrics; on the slack solver RK44's evaluations at a
        # time already evaluated (its stages 2 and 3 at t + h/2, stage 4 and the next step's first at t + h)
        # reuse that one's OML solution: PER1-flexible's chain over 60 s, 25 % less CPU (705 -> 528 us a
        # step), 6e-11 m and 1e-11 N from RK44 without (docs/flexible-convergence.md, "Slack episodes").
        # Not for an explicit run from the start (the references: unchanged)
        self.load_state.same_step = implicit or self.episode.on_slack_solver
        model = handles.model
        active_set = self.active_set = (ActiveSet(mbs, handles) if implicit and model.discretisation == "lumped_mass"
                                        and model.tension_only else None)
        if active_set is not None:
            settings.timeIntegration.discontinuous.maxIterations = MAX_SWITCH_ITERATIONS
            settings.timeIntegration.discontinuous.iterationTolerance = 0.5
            settings.timeIntegration.discontinuous.ignoreMaxIterations = True
        # a centre-of-mass frame first: it places the others' (and the step's loads') points
        hooks = ([handles.frame.pre_step] if handles.frame is not None else []) + list(step_hooks)
        if self.slack_solver is not None and active_set is not None:
            # the rollback at every step's start (_grid_point), after the frame has synchronised on it
            hooks.insert(1 if handles.frame is not None else 0, self._grid_point)
        if handles.torque_loads and BodyTorques.needed(handles):
            hooks.append(BodyTorques(handles))
        index = handles.ode2_index
        self.print_to_console = exu.config.printToConsole
        exu.config.printToConsole = False  # exudyn warns on the console ("VelocityVerlet: still under development")
        if active_set is not None:
            active_set.start()
            mbs.SetPostNewtonUserFunction(active_set.post_newton)

        def pre_step(mbs, t):
            if active_set is not None:
                active_set.new_step()
                if active_set.slack_steps and self.rollback is not None and self.slack_step_stop:
                    # the slack solver waits: stop this output step at its first slack step (advance);
                    # the hook gets the end time of the step about to be taken, the slack is at its start
                    self.slack_step_s = t - self.step_s
                    raise SlackStepError(f"a slack element at t = {self.slack_step_s:.6g} s")
            elif probe is not None and probe.axial_forces().min() <= 0.0:
                self.episode.saw_slack(t - self.step_s)   # the state is at the start of the step about to be taken
            if hooks:
                q = mbs.systemData.GetODE2Coordinates()[index]
                q_t = mbs.systemData.GetODE2Coordinates_t()[index]
                for hook in hooks:
                    hook(mbs, t, q, q_t)
            return True
        probe = self.episode.probe
        if hooks or active_set is not None or probe is not None:
            mbs.SetPreStepUserFunction(pre_step)
        mbs.Assemble()   # the state as built (Assemble takes the nodes' initial values)
        if resume is not None:
            if handles.frame is not None:
                handles.frame.restore(resume["frame"])
            _restore_start(mbs, settings, resume, active_set)
        else:
            if active_set is not None:   # the initial accelerations with the set of the state as built
                active_set.post_newton(mbs, 0.0)
            if hooks:        # the loads of the initial accelerations see the state as built
                pre_step(mbs, 0.0)
        self.integrator = exu.MainSolverImplicitSecondOrder() if implicit else exu.MainSolverExplicit()
        try:
            self.integrator.InitializeSolver(mbs, settings)      # evaluates the loads
        except Exception:
            self._interrupted()
            raise
        if resume is not None:
            _restore_steps(mbs, self.integrator, resume)

    def _span(self, k, done, n_steps):
        """exudyn's (numberOfSteps, endTime) from ``done`` steps after output sample k for ``n_steps``
        steps to the run's end, or to the end of as many whole output steps as MAX_SOLVER_STEPS allows
        (its comment)."""
        if n_steps <= MAX_SOLVER_STEPS:
            return n_steps, self.end_s
        rows = max(1, MAX_SOLVER_STEPS // self.per_output)
        return rows * self.per_output - done, (k + rows) * self.output_step_s

    def _steps_to_end(self):
        return (self.n_out - self.k) * self.per_output - self.done

    @property
    def _grid_rollback(self):
        """Whether the chain on generalized-alpha is checked after every step, its rollback kept at every
        grid point (each step's start), so that a slack step is retaken from just before it."""
        return self.rollback is not None and self.active_set is not None and self.slack_step_stop

    @property
    def t_s(self):
        return self.k * self.output_step_s + self.done * self.step_s

    @property
    def rows_done(self):
        return len(self.samples)

    def advance(self, t_end_s, max_steps):
        if not self.first_checked:      # the first sample's checks, before any step
            self.first_checked = True
            status = self._sampled(self.samples[0])
            if status is not None:
                return status
            if self.slack_solver is not None and self.active_set is not None:
                self.rollback = self.rollback_state()
        if self.k >= self.n_out:
            return STATUS_DONE
        try:
            n = min(self.per_output - self.done, max_steps)
            if self.episode.on_slack_solver:     # to the next grid point (_taut_long_enough)
                n = min(n, self.episode.grid_steps - self.done % self.episode.grid_steps)
            self._solve(n)
            if self._grid_rollback and not self.active_set.active.all():
                # the chunk's last step ended slack (inside it, the pre-step hook stops the next step):
                # take it again on the slack solver from its start
                self.slack_step_s = self.t_s
                raise SlackStepError(f"a slack element at t = {self.slack_step_s:.6g} s, between the rows")
            if self.done < self.per_output:
                return self._between_rows()
            sample = _read(self.mbs, self.handles.sensors, self.handles.model, self.handles.frame)
            t_s = (self.k + 1) * self.output_step_s
            _check_intact(t_s, sample[0][:, :3], sample[1], self.handles.model.length_m)
            _check_physical(t_s, sample[0][:, :3], sample[4], self.handles.model)
        except TetherDestroyedError as exc:
            if self.rollback is not None and (self.active_set.slack_steps > 0 or self.slack_step_s is not None):
                # the failure came with slack elements since the rollback: take that step again explicitly
                self.episode.saw_slack(self.t_s if self.slack_step_s is None else self.slack_step_s)
                self._switch_to_explicit(self.rollback, f"slack elements in the output step after it ({exc})")
                return STATUS_PAUSED
            if not self.stop_on_error:
                raise
            self.stop_reason = f"error: {exc}"
            return exc.status
        self.samples.append(sample)
        self.k, self.done = self.k + 1, 0
        status = self._sampled(sample)
        if status is not None:
            if status < 0 and self._slack_since_row(sample):
                self._retake_after_slack()
                return STATUS_PAUSED
            return status
        if self.solver_switches and self.active_set is None and self._taut_long_enough():
            self._switch_to_implicit()
        if self.slack_solver is not None and self.active_set is not None:
            self.rollback = self.rollback_state()
            self.active_set.slack_steps = 0
            if np.any(sample[4] <= 0.0):
                self.episode.saw_slack(self.t_s)
                self._switch_to_explicit(self.rollback, f"{int(np.sum(sample[4] <= 0.0))} slack elements")
        return STATUS_DONE if self.k == self.n_out else STATUS_PAUSED

    def _between_rows(self):
        """After a chunk that ended between two rows: at a grid point, the rollback taken again
        (generalized-alpha) or the switch back (the slack solver, _taut_long_enough)."""
        if self.episode.on_slack_solver and self.done % self.episode.grid_steps == 0 and self._taut_long_enough():
            self._switch_to_implicit()
        return STATUS_PAUSED

    def _grid_point(self, mbs, t, q, q_t):
        """A step hook (after the frame's): with ``_grid_rollback``, the rollback at the start of every
        step but a row's (that one is taken after the row's checks). Inside exudyn's step loop, so that an
        output step stays one exudyn call (one call per step cost ~1.5 ms each: +30 % CPU on PER1-flexible)."""
        if not self._grid_rollback:
            return
        done = int(round((t - self.step_s - self.k * self.output_step_s) / self.step_s))
        if 0 < done < self.per_output:
            self.rollback = self.rollback_state(done, in_step=True)
            self.active_set.slack_steps = 0

    def rollback_state(self, done=0, in_step=False):
        """What ``_switch_to_explicit`` starts from: the solver state ``done`` steps after output sample k,
        taken now (at the sample, after the row's checks; or at a switch back's grid point) or, ``in_step``,
        by the pre-step hook at the start of that step (_grid_point: the frame not settled on the step
        under way, the time the grid point's)."""
        if not in_step:
            return dict(self.solver_state(), done=done)
        state = self.solver_state(settle=False)
        state.update(done=done, time_s=self.k * self.output_step_s + done * self.step_s)
        return state

    def restore_rollback(self, state):
        """Put back the state of ``rollback_state`` beyond exudyn's (none here; the run's loads in subclasses)."""

    def _slack_since_row(self, sample):
        """Whether the chain was slack at any step since the last row (the active set's count) or
        at this row: a failing per-sample check is then retaken on the explicit solver."""
        return (self.rollback is not None and self.active_set is not None
                and (self.active_set.slack_steps > 0 or bool(np.any(sample[4] <= 0.0))))

    def _retake_after_slack(self):
        """A per-sample check stopped the row after slack steps (the breaking load, the energy
        bound, the guard: e.g. an unphysical 2,604 N snap of PER1-flexible at lateral damping 0.005
        between 600 s rows): undo the row (its sample, its checks' records) and take the output
        step again on the explicit solver from the rollback, as the solver-error path does. A
        genuine stop repeats there, on a solver without this path, and stands."""
        state, detail = self.rollback, self.stop_detail
        del self.samples[int(state["k"]) - self.k0 + 1:]
        self.stop_reason, self.stop_detail = "duration", None
        self.episode.saw_slack(self.t_s)
        self._switch_to_explicit(state, f"slack elements in the output step after it, which then stopped: {detail}")

    def _taut_hold_s(self):
        """How long (s) the chain must have been taut at every slack-solver step before the switch back:
        TAUT_AXIAL_PERIODS of its first axial mode (the snap's ringing, which decays over them with the
        axial damping and which generalized-alpha's long step would damp numerically or, as slack,
        throw back), doubled for every episode in a row that began within the hold after a switch back."""
        return self.episode.hold_s(first_axial_period_s(self.handles.model))

    def _taut_long_enough(self):
        """On the slack solver, at a grid point: whether no step since ``_taut_hold_s`` ago started with
        a slack element (the steps' starts are seen by the pre-step hook, this point by the probe)."""
        return self.episode.taut_s(self.t_s) >= self._taut_hold_s() - 1e-9

    def _switch_to_implicit(self):
        """Back from the slack solver to generalized-alpha at this grid point once the chain has been
        taut for its hold (_taut_long_enough): its accelerations computed afresh, all springs active."""
        t_s, taut_s, hold_s = self.t_s, self.t_s - self.episode.last_slack_s, self._taut_hold_s()
        state = self.solver_state()
        self.prior_stats = self._stats()
        self.integrator.FinalizeSolver(self.mbs, self.settings)
        self.mbs.SetPreStepUserFunction(0)
        old, (solver, step_s, spectral_radius, newton_jacobian, newton_tolerance) = self.solver, self.implicit_setup
        done = self.done // self.episode.grid_steps
        self.per_output = int(np.ceil(self.output_step_s / step_s - 1e-9))
        self.step_s, self.solver, self.done = self.output_step_s / self.per_output, solver, done
        self.episode.to_implicit(t_s, solver_start=(self.k, done))
        self.settings = _settings(solver, *self._span(self.k, done, self._steps_to_end()),
                                  spectral_radius, newton_jacobian, newton_tolerance)
        start = {key: value for key, value in state.items() if key not in ("step_fields", "counters", "ode2_tt")}
        start.update(a_algorithmic=np.zeros(0), active=np.ones(len(self.handles.elements), dtype=bool),
                     initial_accelerations=True)
        self._start_solver(self.step_hooks, start)
        if self.slack_solver is not None and self.done:       # a grid point between the rows: its rollback
            self.rollback = self.rollback_state(self.done)
            self.active_set.slack_steps = 0
        why = f"no slack element at the steps of the last {taut_s:.6g} s"
        self._record_switch(t_s, old, why, hold_s=hold_s)
        self.notify(f"flexible tether: {why} at t = {t_s:.6g} s; switching back from {old} to {solver} at "
                    f"{self.step_s:.3g} s")

    def _record_switch(self, t_s, old, why, **more):
        switch = {"time_s": t_s, "from": old, "to": self.solver, "step_s": self.step_s, "reason": why, **more}
        self.solver_switches.append(switch)
        if self.solver_switch is None:
            self.solver_switch = switch

    def _switch_to_explicit(self, state, why):
        """A slack tension-only chain under generalized-alpha: its active set cannot carry the snap
        (the 1 kg end-mass case gave a spurious 4e4 N at its first slack, docs/flexible-convergence.md).
        Continue from ``state`` (a rollback: an output sample or a grid point) with ``slack_solver`` at
        its stable step shortened to divide the implicit step (the grid: the rows and the grid points
        stay where they were), the tension-only springs as the explicit solvers' symbolic law, until
        the chain has been taut for its hold (_taut_long_enough)."""
        self.prior_stats = self._stats()
        self.restore_rollback(state)
        self.integrator.FinalizeSolver(self.mbs, self.settings)
        self.mbs.SetPreStepUserFunction(0)
        self.mbs.SetPostNewtonUserFunction(0)
        self.active_set.finish(self.handles.keep_alive[0])
        solver, old = self.slack_solver, self.solver
        grid_s = self.implicit_setup[1]
        grid_steps = int(np.ceil(grid_s / stable_step_s(self.handles.model, solver) - 1e-9))
        self.k, done = int(state["k"]), int(state.get("done", 0))
        self.episode.to_slack_solver(ActiveSet(self.mbs, self.handles), grid_steps, (self.k, done * grid_steps),
                                     first_axial_period_s(self.handles.model))
        self.per_output = int(round(self.output_step_s / grid_s)) * grid_steps
        self.step_s, self.solver, self.rollback = self.output_step_s / self.per_output, solver, None
        self.done = done * grid_steps
        self.settings = _settings(solver, *self._span(self.k, self.done, self._steps_to_end()))
        start = {key: value for key, value in state.items() if key not in ("step_fields", "counters")}
        self._start_solver(self.step_hooks, start)
        self.slack_step_s = None
        t_s = self.t_s
        self._record_switch(t_s, old, why)
        self.notify(f"flexible tether: {why} at t = {t_s:.6g} s; {old} cannot carry a slack tension-only chain, "
                    f"continuing with {solver} at {self.step_s:.3g} s until the chain has been taut for "
                    f"{self._taut_hold_s():.3g} s ({TAUT_AXIAL_PERIODS:g} axial periods"
                    + (f", doubled {self.episode.backoff} times: slack again within the last hold)"
                       if self.episode.backoff else ")"))

    def notify(self, text):
        """A line for the run's log (the CLI's progress bar sets its own)."""
        print(text, file=sys.stderr, flush=True)

    def _solve(self, n):
        """``n`` more steps of the current output step in one SolveSteps call."""
        self.done += n
        iteration = self.integrator.it         # a copy: set its end time and write it back
        iteration.endTime = ((self.k + 1) * self.output_step_s if self.done == self.per_output
                             else self.k * self.output_step_s + self.done * self.step_s)
        self.integrator.it = iteration
        try:
            solved = self.integrator.SolveSteps(self.mbs, self.settings)
        except Exception as exc:     # exudyn's ModelError: a user function (loads, hooks) raised inside a step
            self._interrupted()
            raise self._step_error(_error_text(exc)) from exc
        if not solved:
            raise self._step_error(self.integrator.GetErrorString() or NO_REASON)
        if not self._state_finite():
            raise self._step_error("")

    def _interrupted(self):
        """Raise the KeyboardInterrupt (the signal's name) that a load call let through, which came
        out of exudyn as its ModelError (physics/tether/loads.py: a signal before the run loop or in
        an abandonable block, never evaluated again)."""
        if self.load_state.interrupted:
            raise KeyboardInterrupt(self.load_state.interrupted) from None

    def _state_finite(self):
        sd = self.mbs.systemData
        return bool(np.all(np.isfinite(sd.GetODE2Coordinates())) and np.all(np.isfinite(sd.GetODE2Coordinates_t())))

    def _step_error(self, text):
        """The named error of a failed SolveSteps call (``text`` exudyn's): a slack step the pre-step hook
        stopped, a non-finite state (whatever raised on it), or the solver's own failure."""
        t_s = float(self.integrator.it.currentTime)
        if self.slack_step_s is not None:
            return SlackStepError(f"a slack element at t = {self.slack_step_s:.6g} s, between the rows")
        where = (f"{self.solver} at {self.step_s:.4g} s, between t = {self.k * self.output_step_s:.6g} and "
                 f"{(self.k + 1) * self.output_step_s:.6g} s")
        if not self._state_finite():
            return NonFiniteStateError(f"non-finite state near t = {t_s:.6g} s ({where})"
                                       + (f"; exudyn: {text}" if text else ""))
        return SolverFailedError(f"exudyn's {self.solver} solver failed near t = {t_s:.6g} s ({where}): {text}")

    def _sampled(self, raw):
        """The per-sample checks on the sample just read (class docstring); the stop's status or None."""
        sample = _sample(self.handles, self.k * self.output_step_s, raw)
        for check in self.checks:
            stop = check(sample)
            if stop is not None:
                status, self.stop_detail = stop
                self.stop_reason = "callback"
                if status < 0 and status != STATUS_BROKEN and len(self.samples) > 1:
                    self.samples.pop()          # the row that failed the check is not kept (a break is a measurement)
                return status
        return None

    def run(self, i, j, status=STATUS_DONE, solver_stats=None):
        """The TetherRun of this stepper's samples i..j-1 so far."""
        return _tether_run(self.samples[i:j], self.handles, self.k0 + i, self.output_step_s, self.solver,
                           self.step_s, time.perf_counter() - self.start, self.stop_reason,
                           self.load_state.calls - self.calls0, solver_stats, status)

    def solver_state(self, settle=True):
        """The state ``resume`` continues from, at the last output sample (see _solver_state); between
        the rows (a switch back) the frame is synchronised on the last step first, as at a row (not in
        a pre-step hook, ``settle`` False: the frame's hook has synchronised it on the step's start)."""
        state = _solver_state(self.mbs, self.integrator, self.k, self.active_set, self.load_state)
        if self.handles.frame is not None:
            if settle:
                self.handles.frame.settle()
            state["frame"] = self.handles.frame.state()
        return state

    def detail(self, status):
        if status == STATUS_INTERRUPTED:
            return None
        return self.stop_reason if self.stop_reason.startswith("error") else self.stop_detail

    def _stats(self):
        """exudyn's step and Newton counters of the run so far (both solvers' after a switch)."""
        it, prior = self.integrator.it, self.prior_stats or {}
        (k_start, done_start) = self.episode.solver_start    # whole output steps on the present solver, as before
        stats = {"steps": prior.get("steps", 0) + max(0, (self.k - k_start) * self.per_output - done_start),
                 "newton_iterations": prior.get("newton_iterations", 0) + int(it.newtonStepsCount),
                 "jacobian_updates": prior.get("jacobian_updates", 0) + int(it.newtonJacobiCount),
                 "tension_switches": prior.get("tension_switches", 0) + (self.active_set.switches
                                                                         if self.active_set is not None else 0),
                 "samples": len(self.samples)}
        return stats

    def trajectory(self, status, message, wall_s, streamed):
        if status == STATUS_INTERRUPTED:
            self.stop_reason = "interrupted"
        solver_stats = self._stats()
        del solver_stats["samples"]
        self.integrator.FinalizeSolver(self.mbs, self.settings)
        return self.run(0, len(self.samples), status, solver_stats)

    def close(self):
        """The system as built again (the calls are repeatable), exudyn's console output back on."""
        if self.closed:
            return
        self.closed = True
        self.load_state.same_step = False
        exu.config.printToConsole = getattr(self, "print_to_console", exu.config.printToConsole)
        self.mbs.SetPreStepUserFunction(0)
        self.mbs.SetPostNewtonUserFunction(0)
        if getattr(self, "active_set", None) is not None:
            self.active_set.finish(self.handles.keep_alive[0])
        self.mbs.Assemble()


# what exudyn's solvers carry from one step to the next, beyond the system state
STEP_FIELDS = ("currentStepSize", "lastStepSize", "initialStepSize", "minStepSize", "maxStepSize",
               "recommendedStepSize")
COUNTERS = ("currentStepIndex", "newtonStepsCount", "newtonJacobiCount")


def _error_text(exc):
    """exudyn's error text on one line, without its Python stack excerpt ("At: ..."), at most 400 characters."""
    lines = []
    for line in str(exc).splitlines():
        if line.strip() == "At:":
            break
        if line.strip():
            lines.append(line.strip())
    text = " ".join(lines) or type(exc).__name__
    return text if len(text) <= 400 else text[:397] + "..."


def _solver_state(mbs, integrator, k, active_set, load_state):
    """The state ``simulate(resume=...)`` continues from (at output sample k): exudyn's system
    state ([ODE2, ODE2_t, ODE1, AE, data] coordinates), the accelerations ODE2_tt and, for
    generalized-alpha, the algorithmic accelerations (its a_n, not the same as ODE2_tt), the
    iteration's time, step sizes and counters, the tension-only set, the load-call counter."""
    sd = mbs.systemData
    state = {f"system_{i}": np.array(v, dtype=float) for i, v in enumerate(sd.GetSystemState())}
    it = integrator.it
    algorithmic = (integrator.GetAAlgorithmic() if isinstance(integrator, exu.MainSolverImplicitSecondOrder)
                   else np.zeros(0))
    # the time as exudyn accumulated it (within rounding of k times the output step, not equal)
    state.update(k=k, time_s=float(it.currentTime), ode2_tt=np.array(sd.GetODE2Coordinates_tt(), dtype=float),
                 a_algorithmic=np.array(algorithmic, dtype=float),
                 step_fields=np.array([getattr(it, f) for f in STEP_FIELDS], dtype=float),
                 counters=np.array([getattr(it, f) for f in COUNTERS], dtype=np.int64),
                 active=(active_set.active.copy() if active_set is not None else np.zeros(0, dtype=bool)),
                 load_calls=load_state.calls)
    return state


def _restore_start(mbs, settings, state, active_set):
    # the initial configuration is what InitializeSolver starts from; with the initial
    # accelerations not recomputed, it takes ODE2_tt of that configuration as a_n
    sd = mbs.systemData
    sd.SetSystemState([np.asarray(state[f"system_{i}"], dtype=float) for i in range(5)],
                      configuration=exu.ConfigurationType.Initial)
    if np.size(state["a_algorithmic"]):
        sd.SetODE2Coordinates_tt(np.asarray(state["a_algorithmic"], dtype=float),
                                 configuration=exu.ConfigurationType.Initial)
    settings.timeIntegration.startTime = float(state["time_s"])
    # a switch back from the explicit solver has no algorithmic accelerations: computed afresh
    settings.timeIntegration.generalizedAlpha.computeInitialAccelerations = bool(state.get("initial_accelerations"))
    if active_set is not None:
        active_set.restore(np.asarray(state["active"], dtype=bool))


def _restore_steps(mbs, integrator, state):
    if "ode2_tt" in state:          # none: a switch back, whose solver computed its own
        mbs.systemData.SetODE2Coordinates_tt(np.asarray(state["ode2_tt"], dtype=float))
    it = integrator.it
    for f, v in zip(STEP_FIELDS, state.get("step_fields", ())):     # none: a new solver's own (a switch)
        setattr(it, f, float(v))
    for f, v in zip(COUNTERS, state.get("counters", ())):
        setattr(it, f, int(v))
    integrator.it = it


def _tether_run(samples, handles, first, output_step_s, solver, step_s, wall_time_s, stop_reason, load_calls,
                solver_stats, status=STATUS_DONE):
    """The TetherRun of ``samples``, the ``_read`` tuples of output samples first, first + 1, ..."""
    model = handles.model
    n_samples = len(samples)
    points, point_rates, body_positions, body_velocities, tension, rotations = (np.array(a) for a in zip(*samples))
    positions, velocities = points[..., :3], point_rates[..., :3]
    slopes = slope_rates = None
    if model.discretisation == "ancf":   # CoordinatesTotal / Coordinates_t: position and slope
        slopes, slope_rates = points[..., 3:], point_rates[..., 3:]
    cm_position = handles.center_of_mass(body_positions, positions, slopes)
    cm_velocity = handles.center_of_mass(body_velocities, velocities, slope_rates)
    inplane, outplane = libration_deg(body_positions, cm_position, cm_velocity, model.deployment)
    tension_gauss = None
    if slopes is not None:
        tension_gauss = gauss_tensions(positions, slopes, velocities, slope_rates, model)
    slack, tension_min = slack_statistics(tension)
    return TetherRun(
        time_s=(first + np.arange(n_samples)) * output_step_s, positions_m=positions, velocities_m_s=velocities,
        body_positions_m=body_positions, body_velocities_m_s=body_velocities, cm_position_m=cm_position,
        cm_velocity_m_s=cm_velocity, tension_N=tension,
        tether_length_m=(_length(positions) if slopes is None
                         else _arc_length(positions, slopes, model.element_length_m)),
        libration_inplane_deg=inplane, libration_outplane_deg=outplane,
        tension_max_N=float(tension.max()), solver=solver, step_s=step_s, wall_time_s=wall_time_s,
        stop_reason=stop_reason, status=status, load_calls=load_calls, solver_stats=solver_stats,
        slack_fraction=slack, tension_min_N=tension_min, tension_gauss_N=tension_gauss,
        body_rotations=rotations if rotations.shape[1:] == (2, 3, 3) else None)


def _length(positions):
    """Tether length (m): sum of the chords between consecutive points, shape positions.shape[:-2]."""
    return np.linalg.norm(np.diff(positions, axis=-2), axis=-1).sum(axis=-1)


def _arc_length(positions, slopes, le):
    """Arc length (m) of the cubic Hermite cable through node positions and slopes (..., N+1, 3):
    5-point Gauss quadrature of |r'| on every element (the chords miss a bowed element's length)."""
    total = 0.0
    for x, w in zip(GAUSS5_XI, GAUSS5_W):
        total = total + w * le * np.linalg.norm(cable_derivative(x, positions, slopes, le), axis=-1).sum(axis=-1)
    return total


class TetherUnphysicalError(TetherDestroyedError):
    """The tether left its physical bounds (strain beyond any metal's elastic range)."""


def _check_physical(t_s, positions, tension_N, model):
    # a run past these bounds is numerically garbage however converged its steps were (a
    # generalized-alpha step of 60 s gave 550 N against the 0.3 N of gravity gradient)
    strain = float(np.max(tension_N)) / model.axial_stiffness_N if tension_N.size else 0.0
    stretch = _length(positions) / model.length_m - 1.0
    if strain > MAX_STRAIN:
        what = f"tension {np.max(tension_N):.4g} N is a strain of {strain:.3g}, above {MAX_STRAIN:g}"
    elif stretch > MAX_STRETCH:
        what = f"the tether is {100 * stretch:.3g} % longer than its length, above {100 * MAX_STRETCH:g} %"
    else:
        return
    raise TetherUnphysicalError(f"the tether left its physical bounds at t = {t_s:.6g} s ({what}): the step "
                                "is probably too large for the dynamics (simulation.flex_step_s)")


def _check_intact(t_s, positions, velocities, nominal_length_m):
    if not (np.all(np.isfinite(positions)) and np.all(np.isfinite(velocities))):
        what = "non-finite state"
    elif not _length(positions) <= DESTROYED_LENGTH_RATIO * nominal_length_m:
        what = f"tether length {_length(positions):.6g} m > {DESTROYED_LENGTH_RATIO} L"
    else:
        return
    raise TetherDestroyedError(f"tether destroyed at t = {t_s:.6g} s ({what}); the step is probably above "
                               "the explicit stability limit (use the default step or a smaller one)")


def libration_deg(body_positions, cm_position, cm_velocity, deployment):
    """In-plane and out-of-plane angles (deg) of the lower-to-upper body line, see TetherRun."""
    u = body_positions[:, 1] - body_positions[:, 0]
    if deployment == "down":
        u = -u
    e_r = cm_position / np.linalg.norm(cm_position, axis=1, keepdims=True)
    h = np.cross(cm_position, cm_velocity)
    e_n = h / np.linalg.norm(h, axis=1, keepdims=True)
    e_t = np.cross(e_n, e_r)
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    dot = lambda a, b: np.einsum("ij,ij->i", a, b)
    inplane = np.degrees(np.arctan2(dot(u, e_t), dot(u, e_r)))
    outplane = np.degrees(np.arcsin(np.clip(dot(u, e_n), -1.0, 1.0)))
    return inplane, outplane
