"""Issue 23, items 2 and 5: the flexible run's centre of mass against an independent point-mass
orbit (physics/tether/consistency.py).

References: the package's compiled point-mass propagator (the ALV run, DOP853) for the guard's
own orbit; the Clohessy-Wiltshire equations integrated numerically for the transition bound;
Newton's gravity summed over a dumbbell's masses for the gravity-gradient bound; the 40-element
chain for the flexible runs' centre of mass.
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from edt_exudyn.engine.case import load_case
from edt_exudyn.engine.context import build_context
from edt_exudyn.errors import CaseError
from edt_exudyn.physics.kernels.layout import BLK_GRAVITY, GRAVITY_MU
from edt_exudyn.physics.kernels.status import STATUS_INCONSISTENT
from edt_exudyn.engine.simulation import initial_state, run_case
from edt_exudyn.physics.tether import consistency as C
from edt_exudyn.physics.tether.consistency import ComConsistency, cw_position_from_velocity_norm, second_moment_kg_m2
from edt_exudyn.engine.flexible_driver import run_flexible
from edt_exudyn.physics.tether.model import tether_model

SPAN_S = 600.0            # the 20-element ANCF drift passed 280 m by 360 s on main (issue 23)


def _flexible(attitude, elements, duration_s=SPAN_S, extra=(), **solver_options):
    case = load_case("EM1-tape", [f"tether.attitude={attitude}", f"tether.elements={elements}",
                                  f"simulation.duration_days={duration_s / 86400.0}", *extra])
    return run_flexible(build_context(case), initial_state(case), **solver_options)


def test_cw_transition_norm_matches_the_integrated_cw_equations():
    n = 1.1e-3

    def cw(t, y):
        x, yy, z, vx, vy, vz = y
        return [vx, vy, vz, 3 * n * n * x + 2 * n * vy, -2 * n * vx, -n * n * z]
    times = np.array([10.0, 600.0, 3000.0, 6000.0, 12000.0])
    columns = [solve_ivp(cw, (0, times[-1]), np.r_[np.zeros(3), np.eye(3)[j]], t_eval=times, rtol=1e-11,
                         atol=1e-12).y[:3] for j in range(3)]
    numeric = [np.linalg.norm(np.stack([c[:, i] for c in columns], axis=1), 2) for i in range(times.size)]
    np.testing.assert_allclose(cw_position_from_velocity_norm(times, n), numeric, rtol=1e-6)


def test_gravity_gradient_bound_holds_and_is_tight_for_a_dumbbell():
    """sum m_i g(x_i) / M - g(c) for point masses under central gravity, against 3 mu I_c / (M r^4)."""
    mu, r = 3.986004418e14, 6.978e6
    masses = np.array([500.0, 15.0])
    for angle in np.radians([0.0, 30.0, 60.0, 90.0]):
        u = np.array([math.cos(angle), math.sin(angle), 0.0])
        s = np.array([0.0, 2000.0])
        s_c = masses @ s / masses.sum()
        x = np.array([r, 0.0, 0.0]) + np.outer(s - s_c, u)
        g = -mu * x / np.linalg.norm(x, axis=1, keepdims=True) ** 3
        departure = np.linalg.norm(masses @ g / masses.sum() - (-mu / r ** 2) * np.array([1.0, 0, 0]))
        bound = 3 * mu * float(masses @ (s - s_c) ** 2) / (masses.sum() * r ** 4)
        assert departure <= bound
        assert departure >= bound / 2.5          # radial 1, horizontal 1/2 of it: the bound is not loose


def test_second_moment_of_the_straight_tether():
    """I_c of EM1-tape's tether with its bodies against a 20,000-point sum along the line."""
    model = tether_model(load_case("EM1-tape", ["tether.attitude=lumped_mass"]))
    s = (np.arange(20000) + 0.5) / 20000 * model.length_m
    m = np.full(s.size, model.tether_mass_kg / s.size)
    s = np.r_[-np.linalg.norm(model.mother_attachment_m), s, model.length_m + np.linalg.norm(model.end_attachment_m)]
    m = np.r_[model.mother_mass_kg, m, model.end_mass_kg]
    c = m @ s / m.sum()
    own = 0.5 * (np.trace(np.atleast_2d(model.mother_inertia_kg_m2)) + np.trace(np.atleast_2d(model.end_inertia_kg_m2)))
    assert second_moment_kg_m2(model) == pytest.approx(m @ (s - c) ** 2 + own, rel=1e-6)


def test_reference_orbit_agrees_with_the_point_mass_run():
    """The guard's orbit (no tether loads) against the compiled ALV propagator, Lorentz off, over
    0.05 days: both integrate the same gravity (harmonics to 4 x 4) at tight tolerances."""
    sets = {"perturbations.lorentz": False, "simulation.duration_days": 0.05, "simulation.output_step_s": 60.0}
    res = run_case("EM1-tape", sets)
    assert res.summary["success"]
    case = load_case("EM1-tape", sets)
    ctx = build_context(case)
    model = tether_model(load_case("EM1-tape", dict(sets, **{"tether.attitude": "lumped_mass"})))
    guard = ComConsistency(ctx.blocks, model, None, tolerance_m=1e-3, window_s=1e9)
    state = np.c_[res.columns["x_m"], res.columns["y_m"], res.columns["z_m"],
                  res.columns["vx_m_s"], res.columns["vy_m_s"], res.columns["vz_m_s"]]
    guard.check(0.0, state[0, :3], state[0, 3:])
    for t, y in zip(res.columns["t_s"][1:], state[1:]):
        guard.check(float(t), y[:3], y[3:])
    # the ALV run's own error at rtol 1e-10 is ~1 mm here; the issue asks for 1 m
    assert guard.max_deviation_m < 1e-2
    assert np.linalg.norm(guard.reference[:3] - state[-1, :3]) < 1e-2


def test_the_guards_compiled_arc_agrees_with_scipys_adaptive_dop853():
    """physics/kernels/dop853_arc.gravity_force_arc (fixed 10 s substeps) against scipy's solve_ivp
    (adaptive DOP853, rtol 1e-13, steps stopped at every knot) on EM1-tape's 4 x 4 harmonics, over one
    orbit, under a force of 0.1 N on 1,000 kg that switches, ramps and reverses at knots 17-400 s apart.
    The bound is the guard's need (its old scipy reference: < 1 mm per orbit), not the arc's error."""
    from edt_exudyn.physics.kernels.dop853_arc import dop853_tableau, gravity_force_arc
    from edt_exudyn.physics.kernels.gravity_sh import gravity_accel_eci
    from edt_exudyn.physics.kernels.layout import BLK_FORCE, FORCE_GMST0, FORCE_OMEGA
    case = load_case("EM1-tape")
    blocks = build_context(case).blocks
    gravity = np.ascontiguousarray(blocks[BLK_GRAVITY], dtype=float)
    theta0, omega = float(blocks[BLK_FORCE][FORCE_GMST0]), float(blocks[BLK_FORCE][FORCE_OMEGA])
    rng = np.random.default_rng(23)
    times = np.cumsum(np.r_[0.0, rng.choice([17.0, 43.0, 400.0], size=30)])
    forces = rng.normal(scale=0.1, size=(times.size, 3)) * (rng.random((times.size, 1)) < 0.7)
    mass, y0 = 1000.0, initial_state(case)

    def rhs(t, y):
        f = np.array([np.interp(t, times, forces[:, i]) for i in range(3)])
        return np.r_[y[3:], gravity_accel_eci(y[:3], theta0 + omega * t, gravity) + f / mass]
    y = np.array(y0, dtype=float)
    for a, b in zip(times[:-1], times[1:]):      # scipy across the kinks: a solve per knot interval
        y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-13, atol=1e-7).y[:, -1]
    tableau = dop853_tableau()
    compiled = gravity_force_arc(times, forces, np.array(y0, dtype=float), 1.0 / mass, C.KNOT_MAX_STEP_S,
                                 theta0, omega, gravity, tableau.A, tableau.B, tableau.C)
    assert np.linalg.norm(compiled[:3] - y[:3]) < 1e-3
    assert np.linalg.norm(compiled[3:] - y[3:]) < 1e-6


def test_a_short_chain_follows_the_point_mass_orbit_within_generalized_alphas_own_error():
    """A correct flexible run (5-element chain, full loads, its loads' resultant kept at the steps)
    departs from the guard's orbit by generalized-alpha's own orbit error at 0.5 s (~0.17 m per
    600 s, docs/flexible-convergence.md: measured 0.30 m after 1800 s, 0.33 m against the
    row-sampled loads), far inside the bound."""
    traj = _flexible("lumped_mass", 5, 1800.0)
    guard = traj.consistency
    assert traj.success, traj.message
    assert guard.resultant is not None
    assert 0.0 < guard.max_deviation_m < 0.5 < guard.allowed_m(traj.t_s[-1])


class _Loads:
    """What ComConsistency and LoadResultant read of a run's loads: the last evaluation's forces."""

    def __init__(self, mass_kg):
        self.forces, self.state, self.mass, self.active = np.zeros((1, 3)), np.array([math.nan, 1.0]), \
            np.array([mass_kg]), True


def test_the_guards_orbit_follows_a_switched_ramped_load_between_rows():
    """PER1-flexible stopped at 3.97 days on the guard (12.32 m against 12.25 m) with a correct
    chain: its loads' resultant, sampled only at the 600 s rows and taken as linear between them,
    missed the switched, ramped current. Reference: scipy's DOP853 on a point mass under the same
    gravity and the exact load (off for 400 s inside a row with 100 s ramps, both rows on). With the
    load kept at 1 s steps (LoadResultant), the guard's orbit stays within 1 cm of it; sampled at
    the rows only, metres off."""
    case = load_case("EM1-tape")
    ctx = build_context(case)
    model = tether_model(load_case("EM1-tape", ["tether.attitude=lumped_mass"]))
    mass_kg, rows = 500.0, np.arange(4) * 600.0
    direction = np.array([0.3, -0.9, 0.3]) / np.linalg.norm([0.3, -0.9, 0.3])

    def force_N(t):      # 0.05 N, off inside the first and the third row (100 s ramps), on at every row
        factor = np.interp(t % 1200.0, [0.0, 50.0, 150.0, 450.0, 550.0], [1, 1, 0, 0, 1])
        return 0.05 * (1.0 + 0.3 * math.sin(t / 700.0)) * factor * direction
    from edt_exudyn.physics.kernels.gravity_sh import gravity_accel_eci
    from edt_exudyn.physics.kernels.layout import BLK_FORCE, FORCE_GMST0, FORCE_OMEGA
    gravity, fb = np.ascontiguousarray(ctx.blocks[BLK_GRAVITY]), ctx.blocks[BLK_FORCE]
    truth = solve_ivp(lambda t, y: np.r_[y[3:], gravity_accel_eci(y[:3], fb[FORCE_GMST0] + fb[FORCE_OMEGA] * t,
                                                                   gravity) + force_N(t) / mass_kg],
                      (0.0, rows[-1]), initial_state(case), method="DOP853", rtol=1e-12, atol=1e-6,
                      dense_output=True, max_step=10.0)
    deviation = {}
    for resolved in (True, False):
        loads = _Loads(mass_kg)
        resultant = C.LoadResultant(loads) if resolved else None
        guard = ComConsistency(ctx.blocks, model, loads, tolerance_m=1e-3, window_s=1e9, resultant=resultant)
        for t0, t1 in zip(rows[:-1], rows[1:]):
            if t0 == 0.0:
                loads.forces[0] = force_N(0.0)
                guard.check(0.0, truth.sol(0.0)[:3], truth.sol(0.0)[3:])
            for t in np.arange(t0, t1, 0.5):       # the run's steps: the hook before each one
                loads.forces[0] = force_N(t)
                if resultant is not None:
                    resultant(None, t, None, None)
            loads.forces[0] = force_N(t1)
            guard.check(t1, truth.sol(t1)[:3], truth.sol(t1)[3:])
        deviation[resolved] = np.linalg.norm(guard.reference[:3] - truth.sol(rows[-1])[:3])
    assert deviation[True] < 0.01
    assert deviation[False] > 1.0


@pytest.fixture(scope="module")
def chain40():
    """The 40-element chain over SPAN_S: within 0.1 m of RK44 on the same span (issue 23)."""
    traj = _flexible("lumped_mass", 40)
    assert traj.success, traj.message
    return traj


def test_twenty_ancf_elements_at_the_old_damping_are_stopped_and_named():
    """The regression for issue 23's 4.8 km drift: 20 ANCF elements at main's settings (spectral
    radius 0.6, Newton's tolerance 1e-8, at its round-off floor) kick the centre of mass by
    ~0.2 m/s within minutes with every step converged; the guard stops the run, naming the cause,
    with the rows so far. Pinned to the inertial formulation, whose drift this is (the coordinates
    at 7e6 m); in the centre-of-mass frame, the default, the same 20 elements stay on the chain
    (test_the_default_solver_follows_the_reference_at_every_element_count)."""
    traj = _flexible("ancf", 20, extra=["simulation.flex_spectral_radius=0.6", "simulation.flex_frame=inertial"],
                     newton_tolerance=1e-8)
    assert traj.status == STATUS_INCONSISTENT, traj.message
    assert "centre of mass departed from its point-mass orbit" in traj.message
    assert "flex_com_tolerance_m" in traj.message
    assert 0.0 < traj.t_s[-1] < SPAN_S
    assert np.isfinite(traj.y).all() and all(len(c) == traj.t_s.size for c in traj.columns.values())


@pytest.mark.parametrize("attitude, elements", [("ancf", 10), ("ancf", 20), ("lumped_mass", 20)])
def test_the_default_solver_follows_the_reference_at_every_element_count(attitude, elements, chain40):
    """ANCF's default spectral radius 1 (solve.ANCF_SPECTRAL_RADIUS): 20 elements stay on the
    40-element chain within 1 m (they were 240 m off at 600 s on main), and pass the guard."""
    traj = _flexible(attitude, elements)
    assert traj.success, traj.message
    assert np.max(np.linalg.norm(traj.y[:, :3] - chain40.y[:, :3], axis=1)) < 1.0
    assert traj.consistency.max_deviation_m < 1.0


def test_the_tolerance_key_is_checked():
    with pytest.raises(CaseError, match="flex_com_tolerance_m"):
        load_case("EM1-tape", ["simulation.flex_com_tolerance_m=-1"])
    assert load_case("EM1-tape").simulation.flex_com_tolerance_m == 10.0


def test_a_step_far_too_long_is_stopped_by_the_guard():
    """Generalized-alpha at 600 s on the chain in the centre-of-mass frame (a run that would be reported
    as success with garbage): the centre of mass leaves its orbit and the guard names it. (At 60 s,
    once stopped by the tether's length on one Jacobian a step, full Newton keeps the chain within
    the guard's bound: 3.8 m over an hour, a third of it.)"""
    traj = _flexible("lumped_mass", 10, 3600.0, ["simulation.flex_step_s=600", "simulation.output_step_s=600"])
    assert not traj.success
    assert traj.status == STATUS_INCONSISTENT, traj.message
    assert "departed from its point-mass orbit" in traj.message


def test_twenty_ancf_elements_at_the_old_damping_follow_the_reference_at_the_scaled_tolerance(chain40):
    """The drift's cause: the same run at Newton's element-scaled tolerance (1.5e-8 at 20
    elements, solve.newton_tolerance_of) stays on the 40-element chain at spectral radius 0.6 too
    (0.17 m from the RK44 chain after 600 s, docs/flexible-convergence.md)."""
    traj = _flexible("ancf", 20, extra=["simulation.flex_spectral_radius=0.6"])
    assert traj.success, traj.message
    assert np.max(np.linalg.norm(traj.y[:, :3] - chain40.y[:, :3], axis=1)) < 1.0


def test_forty_ancf_elements_converge_and_follow_the_reference(chain40):
    """40 ANCF elements: at exudyn's Newton tolerance 1e-8 every step stalled at the residual's
    round-off floor (~1.2e-8 relative) and was retried (~330 iterations a step, 60 s took 5 min);
    at the element-scaled tolerance (solve.newton_tolerance_of: 3e-8) Newton takes ~2 iterations a
    step and the centre of mass stays on the 40-element chain (0.06 m after 600 s,
    docs/flexible-convergence.md). Short span: the first two output steps. Pinned to the inertial
    formulation at 0.5 s, whose round-off floor the scaled tolerance is for (in the centre-of-mass
    frame at 20 s Newton takes ~25 iterations a step on 40 ANCF elements: docs/flexible-convergence.md)."""
    traj = _flexible("ancf", 40, 120.0, ["simulation.flex_frame=inertial"])
    assert traj.success, traj.message
    stats = traj.run.solver_stats
    assert stats["newton_iterations"] < 4 * stats["steps"]
    assert np.max(np.linalg.norm(traj.y[:, :3] - chain40.y[:traj.t_s.size, :3], axis=1)) < 0.1
