"""Tests of the flexible tether's dynamics for multi-day studies (issue 10): the tension-only chain
under every solver, live end bodies, the libration switch, the default solver against explicit
runs, and the stiff limit against the point-mass path.

Each test names its independent reference: point-mass orbits integrated here with scipy's DOP853
(free fall), the analytic gravity-gradient torque 3 mu/r^3 (I_z - I_y) c_y c_z, the statics of a
rigid body on a string (the tension's line passes through the centre of mass), the conservation of
the libration energy without torques, explicit runs at small steps, and the ALV point-mass run.
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from edt_exudyn import constants
from edt_exudyn.engine.attitude import orbit_state
from edt_exudyn.engine.case import load_case
from edt_exudyn.engine.context import build_context
from edt_exudyn.physics.kernels.tether_loads import gravity_gradient_torque, rotation_matrix
from edt_exudyn.physics.tether.builder import FlexibleTetherModel, build
from edt_exudyn.engine.flexible_driver import frame_step_choice, run_flexible
from edt_exudyn.engine.flexible_solver import simulate
from edt_exudyn.physics.tether.model import tether_model

MU = constants.MU_EARTH_M3_S2
A_600 = constants.R_EARTH_M + 600e3
SOFT = dict(mother_mass_kg=500.0, end_mass_kg=15.0, length_m=200.0, area_m2=1e-6,
            youngs_modulus_Pa=7e8, elements=4)


def circular_state():
    return np.array([A_600, 0.0, 0.0]), np.sqrt(MU / A_600) * np.array([0.0, 1.0, 0.0])


def em1(attitude, *extra):
    case = load_case("EM1-tape", [f"tether.attitude={attitude}", *extra])
    return case, build_context(case), orbit_state(case)


@pytest.mark.parametrize("solver", ["generalized_alpha", "verlet"])
def test_a_slack_chain_falls_freely(solver):
    # Reference: each point's own Kepler orbit (DOP853 here). Every spring is made 1.5 times longer
    # than its chord, so the chain is slack: a spring law that pushes (the linear springs exudyn's
    # implicit solver takes) would throw the points apart at ~k dl / m ~ 300 m/s^2.
    model = FlexibleTetherModel(**{**SOFT, "elements": 6})
    mbs, handles = build(model, *circular_state(), libration_deg=(20.0, 0.0))
    for element in handles.elements:
        mbs.SetObjectParameter(element, "referenceLength", 1.5 * model.element_length_m)
    mbs.Assemble()
    duration = 100.0      # the tidal field spreads the free points by ~2 % of their spacing by then
    run = simulate(mbs, handles, duration, 10.0, solver=solver, step_s=0.5 if solver != "verlet" else None)
    assert np.all(run.tension_N == 0.0) and np.all(run.slack_fraction == 1.0)
    for k in range(run.positions_m.shape[1]):
        r0 = run.body_positions_m[0, 0] if k == 0 else (
            run.body_positions_m[0, 1] if k == run.positions_m.shape[1] - 1 else run.positions_m[0, k])
        v0 = run.body_velocities_m_s[0, 0] if k == 0 else (
            run.body_velocities_m_s[0, 1] if k == run.positions_m.shape[1] - 1 else run.velocities_m_s[0, k])
        sol = solve_ivp(lambda t, y: np.r_[y[3:], -MU * y[:3] / np.linalg.norm(y[:3]) ** 3], (0.0, duration),
                        np.r_[r0, v0], method="DOP853", rtol=1e-12, atol=1e-6, t_eval=run.time_s)
        got = (run.body_positions_m[:, 0] if k == 0 else run.body_positions_m[:, 1]
               if k == run.positions_m.shape[1] - 1 else run.positions_m[:, k])
        # generalized-alpha at 0.5 s drifts by ~0.3 mm/s from its start (measured 5.7 cm after
        # 200 s; its orbit error over two orbits is ~2 m at this step); Verlet stays below 1 mm
        bound = 0.1 if solver == "generalized_alpha" else 1e-3
        assert np.max(np.linalg.norm(got - sol.y[:3].T, axis=1)) < bound


def test_chain_with_a_light_end_mass_never_pushes():
    # Reference: the law N = max(0, k dl + c dl/dt). With a 0.2 kg end mass the gravity-gradient
    # tension at the tip (~1.4 mN) is far below the Lorentz load (~70 mN): started at 30 deg the
    # tether tumbles within 20 min and the chain goes slack in places (with 1 kg it stayed taut
    # over 0.05 days: no element ever switched); no reported tension may be below zero, and the
    # slack elements are exactly those reported at zero. From the first slack row the run goes on
    # on RK44 (solve.TetherStepper's switch): both solvers' rows are checked.
    case, ctx, y0 = em1("lumped_mass", "tether.elements=10", "tether.end_mass_kg=0.2",
                           "tether.libration_inplane_deg=30", "simulation.duration_days=0.02",
                           "simulation.output_step_s=60")
    traj = run_flexible(ctx, y0)
    run = traj.run
    assert traj.success
    assert traj.solver_switch["from"] == "generalized_alpha" and run.solver == traj.solver_switch["to"] == "rk44"
    assert 0.0 < traj.solver_switch["time_s"] < run.time_s[-1]
    assert run.tension_N.min() >= 0.0
    assert run.slack_fraction.max() > 0.0 and run.solver_stats["tension_switches"] > 0
    np.testing.assert_array_equal(traj.columns["slack_fraction"], (run.tension_N <= 0.0).mean(axis=1))


def test_gravity_gradient_torque_matches_the_analytic_law():
    # Reference: the torque in body axes, tau_x = 3 mu/r^3 (I_z - I_y) c_y c_z and its cyclic
    # permutations (c: the unit position vector in body axes; Hughes 1986, sec. 8.1).
    inertia = np.diag([120.0, 80.0, 40.0])
    r = np.array([1000.0, -2000.0, 7.0e6])
    for psi in ([0.3, 0.0, 0.0], [0.1, -0.4, 0.7], [1.2, 0.5, -0.2]):
        R_bi = rotation_matrix(np.array(psi))
        c = R_bi.T @ r / np.linalg.norm(r)
        ix, iy, iz = np.diag(inertia)
        k = 3.0 * MU / np.linalg.norm(r) ** 3
        body = k * np.array([(iz - iy) * c[1] * c[2], (ix - iz) * c[2] * c[0], (iy - ix) * c[0] * c[1]])
        np.testing.assert_allclose(gravity_gradient_torque(r, R_bi, inertia, MU), R_bi @ body, rtol=1e-10,
                                   atol=1e-16)
    # and the system applies it to its bodies: the torque set before the last step (from the state
    # at 19.5 s) against the law at the last sample (20 s; it changes by ~n h = 5e-4 of itself)
    model = FlexibleTetherModel(**SOFT, mother_inertia_kg_m2=(120.0, 80.0, 40.0), end_inertia_kg_m2=(3.0, 2.0, 1.0))
    mbs, handles = build(model, *circular_state(), libration_deg=(20.0, 10.0))
    run = simulate(mbs, handles, 20.0, 10.0, solver="generalized_alpha", step_s=0.5)
    for b, load, inertia_b in zip(range(2), handles.torque_loads, ([120.0, 80.0, 40.0], [3.0, 2.0, 1.0])):
        rot, pos = run.body_rotations[-1, b], run.body_positions_m[-1, b]
        c = rot.T @ pos / np.linalg.norm(pos)
        ix, iy, iz = inertia_b
        k = 3.0 * MU / np.linalg.norm(pos) ** 3
        law = rot @ (k * np.array([(iz - iy) * c[1] * c[2], (ix - iz) * c[2] * c[0], (iy - ix) * c[0] * c[1]]))
        applied = np.asarray(mbs.GetLoadParameter(load, "loadVector"), float)
        assert np.linalg.norm(law) > 1e-7
        np.testing.assert_allclose(applied, law, rtol=0, atol=2e-3 * np.linalg.norm(law))
    assert run.stop_reason == "duration"


@pytest.mark.parametrize("discretisation, solver", [("lumped_mass", "verlet"), ("ancf", "generalized_alpha")])
def test_a_lateral_attachment_offset_swings_the_end_body_about_the_statics_equilibrium(discretisation, solver):
    # Reference: statics of a rigid body hanging on a string (isotropic inertia: no gravity-gradient
    # torque): at equilibrium the tension's line passes through the centre of mass, so the vector
    # from the centre of mass to the attachment point lies along the last element (towards the
    # mother; for ANCF its chord, within the element's small bend, along the end tangent). Started
    # 33.7 deg off it (offset (-0.3, 0.2, 0) m, body x along the tether), the body swings about
    # that equilibrium: the time average of the angle is the equilibrium's 0.
    extra = {"discretisation": "ancf", "bending_stiffness_N_m2": 1e-6} if discretisation == "ancf" else {}
    model = FlexibleTetherModel(**SOFT, **extra, end_attachment_m=(-0.3, 0.2, 0.0))
    mbs, handles = build(model, *circular_state())
    run = simulate(mbs, handles, 600.0, 1.0, solver=solver)
    assert run.stop_reason == "duration"
    arm = run.positions_m[:, -1] - run.body_positions_m[:, 1]
    chord = run.positions_m[:, -2] - run.positions_m[:, -1]
    cos = np.einsum("ij,ij->i", arm, chord) / np.linalg.norm(arm, axis=1) / np.linalg.norm(chord, axis=1)
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    assert angle[0] == pytest.approx(np.degrees(np.arctan2(0.2, 0.3)), abs=0.5)
    # the signed angle in the orbit plane, averaged over whole swings
    normal = np.cross(run.cm_position_m, run.cm_velocity_m_s)
    signed = angle * np.sign(np.einsum("ij,ij->i", np.cross(chord, arm), normal))
    crossings = np.nonzero(np.diff(np.sign(signed)) != 0)[0]
    assert crossings.size >= 6
    mean = signed[crossings[0]:crossings[-1] + 1].mean()
    assert abs(mean) < 0.1 * abs(signed[0])
    assert np.ptp(signed) > 1.5 * abs(signed[0])       # it swings through the equilibrium


def test_libration_switch_keeps_the_current_off_while_it_would_pump():
    # References: the libration energy is conserved without the Lorentz torque (the run without
    # it), and the switch, evaluated at every step, lets the current flow only while the torque
    # takes energy out. Started at 4 deg in plane with a 3 deg limit, the switch controls from the
    # start: over one libration period (~55 min) the energy must not rise above its start, while
    # the current always on raises it tenfold; the duty cycle is neither 0 nor 1 on some rows
    # (switched between output rows).
    base = ["tether.elements=5", "simulation.duration_days=0.05", "simulation.output_step_s=120",
            "tether.libration_inplane_deg=4", "electric.libration_law=energy_switch"]
    runs = {}
    for name, extra in (("switch", ["electric.libration_limit_deg=3"]), ("free", ["perturbations.lorentz=false"]),
                        ("on", [])):
        case, ctx, y0 = em1("lumped_mass", *base, *extra)
        runs[name] = run_flexible(ctx, y0).columns
    e0 = runs["free"]["libration_energy"][0]
    assert e0 == pytest.approx(1.5 * np.sin(np.radians(4.0)) ** 2, rel=0.02)
    # the orbit's eccentricity (0.005) forces an in-plane swing of ~2e = 0.6 deg: E of the 4 deg
    # swing varies by ~15 % without any torque (measured 16 %)
    free = runs["free"]["libration_energy"]
    assert np.max(np.abs(free / e0 - 1.0)) < 0.2
    assert runs["on"]["libration_energy"].max() > 5.0 * e0
    assert np.all(runs["switch"]["libration_energy"] < free.max() * 1.05)
    duty = runs["switch"]["current_duty"][1:]
    assert duty.max() > 0.0 and duty.min() < 1.0
    on = runs["switch"]["i_av"] > 0.0
    np.testing.assert_array_equal(on, runs["switch"]["current_on"] == 1.0)


def _explicit_comparison(attitude, elements, days, *extra, frame="com_relative"):
    """Default settings (the centre-of-mass frame, generalized-alpha at its default step) against
    explicit RK44 at its stable step in inertial coordinates (an independent integration: no frame,
    exudyn's own gravity): (cm, shape, tension) errors, and the tension's scale."""
    sets = (f"tether.elements={elements}", f"simulation.duration_days={days}",
            f"simulation.output_step_s={days * 86400 / 6}", *extra)
    case, ctx, y0 = em1(attitude, *sets, f"simulation.flex_frame={frame}")
    _, inertial, _ = em1(attitude, *sets, "simulation.flex_frame=inertial")
    default = run_flexible(ctx, y0).run
    explicit = run_flexible(inertial, y0, solver="rk44").run
    assert default.solver == "generalized_alpha" and case.simulation.flex_frame == frame
    if frame == "com_relative":
        rule_s = frame_step_choice(case, tether_model(case), y0)[0]        # step_rule.py, at most 20 s
        assert default.step_s == pytest.approx(days * 86400 / 6 / math.ceil(days * 86400 / 6 / rule_s))
    cm = np.linalg.norm(default.cm_position_m - explicit.cm_position_m, axis=1).max()
    shape = np.linalg.norm((default.positions_m - default.cm_position_m[:, None])
                           - (explicit.positions_m - explicit.cm_position_m[:, None]), axis=2).max()
    tension = np.abs(default.tension_N - explicit.tension_N).max()
    libration = np.abs(default.libration_inplane_deg - explicit.libration_inplane_deg).max()
    return cm, shape, tension, explicit.tension_N.max(), libration


@pytest.mark.parametrize("attitude, elements", [("lumped_mass", 10), ("ancf", 4)])
def test_default_solver_follows_an_explicit_run_briefly(attitude, elements):
    # Reference: RK44 at its stable step (5-20 ms, inertial coordinates) over 0.003 days (4 min) with
    # the full loads, the current ramped over 300 s. Measured in the centre-of-mass frame at its
    # 14.4 s step (20 s shortened to the 43.2 s rows): centre of mass 0.5 mm for both (the inertial
    # 0.5 s run: 7.5 cm, generalized-alpha's orbit error at 7e6 m), in-plane libration 0.0016 deg,
    # tension 1.7e-4 N (chain) and 0.011 N of 0.14 N (ANCF: the first axial mode, 4 s, which the
    # bowing of 500 m elements excites through the interpolation's locking error and
    # generalized-alpha damps). Shape 0.36 m (chain) and 0.28 m (ANCF), against 0.5 mm and 5 mm
    # inertial at 0.5 s: the straight start rings the higher string modes (periods down to ~90 s on
    # 10 elements), which RK44 keeps and generalized-alpha (rho_inf 0.6) damps at ~14 s steps; bound:
    # the 1 m. Switched on at once, the current rings ANCF's tension between -0.09 and 0.44 N
    # (tension.py).
    cm, shape, tension, scale, libration = _explicit_comparison(attitude, elements, 0.003, "electric.current_ramp_s=300")
    assert cm < 0.15
    assert libration < 0.01          # a tenth of the 0.1 deg
    assert shape < 1.0
    assert tension < (1e-3 if attitude == "lumped_mass" else 0.25 * scale)


@pytest.mark.slow
@pytest.mark.parametrize("attitude, elements", [("lumped_mass", 40), ("ancf", 10)])
def test_default_solver_follows_an_explicit_run_over_005_days(attitude, elements):
    # Reference: RK44 at its stable step over 0.05 days, full EM1 loads (the Lorentz force bows the
    # tether by ~100-250 m). Measured for ANCF (10 elements): centre of mass 0.36 m at 0.5 s
    # (0.077 m at 0.25 s, 0.015 m at 0.125 s: second order), shape 0.83 m, tension 0.024 N of
    # 0.32 N (the force the elements transmit to their nodes; the Gauss-point strains differed by
    # up to 0.44 N, tension.py); the 35 m once reported by the bench was its reference at 0.125 s
    # under generalized-alpha with rho_inf 0.9, not the model (solve.py).
    # The centre-of-mass frame (the default) at its 20 s step meets the bounds on the orbit
    # and the libration (centre of mass 0.93 m for the 40-element chain, 0.17 m for ANCF), not on the
    # shape: with the current switched on at once and no lateral damping (EM1-tape), RK44 keeps the
    # string modes it rings, which generalized-alpha damps at 20 s steps: 44 m (chain) and 25 m (ANCF)
    # of shape, 2026-12-24 on the merged main (docs/flexible-convergence.md). The inertial
    # formulation at 0.5 s holds the shape within 2 m.
    cm, shape, tension, scale, libration = _explicit_comparison(attitude, elements, 0.05)
    assert cm < 1.0 and libration < 0.1
    cm, shape, tension, scale, libration = _explicit_comparison(attitude, elements, 0.05, frame="inertial")
    assert cm < 1.0 and shape < 2.0
    assert tension < (0.2 if attitude == "lumped_mass" else 0.15) * scale


def _decay_m(t, y):
    r = np.linalg.norm(y[:, :3], axis=1)
    a = 1.0 / (2.0 / r - (y[:, 3:] ** 2).sum(axis=1) / MU)
    period = 2 * np.pi * np.sqrt(a[0] ** 3 / MU)
    return a[t > t[-1] - period].mean() - a[t < period].mean()


@pytest.mark.slow
def test_stiff_limit_matches_the_point_mass_decay():
    # Reference: the ALV point-mass run (straight tether along the local vertical). With a 250 kg
    # end mass the tether stays straight and vertical, so the loss of semi-major axis over 0.2
    # days (orbit means of the osculating a) agrees within 5 % for both discretisations.
    from edt_exudyn.engine.simulation import run_case
    alv = run_case("EM1-tape", ["simulation.duration_days=0.2", "simulation.output_step_s=60"])
    y = np.column_stack([alv[k] for k in ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s")])
    reference = _decay_m(alv["t_s"], y)
    assert reference < -100.0          # measured -299 m
    for attitude in ("lumped_mass", "ancf"):
        case, ctx, y0 = em1(attitude, "tether.elements=10", "tether.end_mass_kg=250",
                               "simulation.duration_days=0.2", "simulation.output_step_s=60")
        traj = run_flexible(ctx, y0)
        assert traj.success
        assert _decay_m(traj.t_s, traj.y) == pytest.approx(reference, rel=0.05)


@pytest.mark.slow
def test_libration_switch_controls_a_two_day_run():
    # References: the ALV run's decay and the limit itself. EM1-tape, 15 kg end mass, 10 elements,
    # limit 20 deg, the current ramped over 5 min, lateral damping 0.2: after the first orbit the
    # libration stays below 25 deg, the current is on at least half the time, and the semi-major
    # axis falls by at least half the ALV run's loss (measured: 13.7 / 20.2 deg in / out of plane,
    # duty 0.74, 7.13 km against the ALV run's 10.48 km).
    from edt_exudyn.engine.simulation import run_case
    alv = run_case("EM1-tape", ["simulation.duration_days=2", "simulation.output_step_s=60"])
    y = np.column_stack([alv[k] for k in ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s")])
    case, ctx, y0 = em1("lumped_mass", "tether.elements=10", "simulation.duration_days=2",
                           "simulation.output_step_s=60", "electric.libration_limit_deg=20",
                           "electric.libration_law=energy_switch", "electric.current_ramp_s=300", "tether.lateral_damping_ratio=0.2",
                           "tether.damping_ratio=0.02")
    traj = run_flexible(ctx, y0)
    assert traj.success
    c = traj.columns
    after = traj.t_s > 2 * np.pi * np.sqrt(A_600 ** 3 / MU)
    assert np.abs(c["libration_inplane_deg"][after]).max() < 25.0
    assert np.abs(c["libration_outplane_deg"][after]).max() < 25.0
    assert np.mean(c["current_duty"][1:]) >= 0.5
    assert _decay_m(traj.t_s, traj.y) <= 0.5 * _decay_m(alv["t_s"], y)


def test_static_bow_under_a_uniform_along_track_load_matches_the_string_equation():
    # Reference: the linear string equation in the gravity-gradient tension field of a circular
    # orbit, integrated here: T(x) = 3 n^2 [m_e x_e + rho A (x_e^2 - x^2) / 2] (x from the centre
    # of mass along the local vertical; no tidal force along track), (T y')' = -(q - rho A a(x)) with
    # the rigid mode's acceleration a(x) = A + alpha x (A = q L / M, alpha = the load's torque / I),
    # and the end bodies' balance T y'(x_m) = m_M a(x_m). The statics' 40-point chain must lie on
    # the bow y(x) minus its chord (a bow of ~8 m; the chain's own error is O(1/N^2)).
    from scipy.integrate import cumulative_trapezoid
    from edt_exudyn.physics.tether.statics import equilibrium_shape
    model = FlexibleTetherModel(mother_mass_kg=500.0, end_mass_kg=15.0, length_m=2000.0, area_m2=1e-6,
                                elements=40)
    r, v = circular_state()
    e_r, e_t = r / np.linalg.norm(r), v / np.linalg.norm(v)
    q = 2e-6                                    # N/m along track
    length, n = model.length_m, model.elements
    share = np.full(n + 1, length / n)
    share[[0, -1]] /= 2
    points, slopes = equilibrium_shape(model, r, v, (0.0, 0.0), MU, lambda x, vv: q * share[:, None] * e_t)
    assert slopes is None
    x, y = points @ e_r, points @ e_t
    bow = y - (y[0] + (y[-1] - y[0]) * (x - x[0]) / (x[-1] - x[0]))
    n2, rho_a = MU / A_600 ** 3, model.mass_per_length_kg_m
    m_m, m_e, total = model.mother_mass_kg, model.end_mass_kg, model.total_mass_kg
    s_c = (m_e * length + rho_a * length ** 2 / 2) / total
    x_m, x_e = -s_c, length - s_c
    accel = q * length / total
    alpha = q * (x_e ** 2 - x_m ** 2) / 2 / (m_m * x_m ** 2 + m_e * x_e ** 2 + rho_a * (x_e ** 3 - x_m ** 3) / 3)
    xs = np.linspace(x_m, x_e, 200001)
    shear = m_m * (accel + alpha * x_m) - q * (xs - x_m) + rho_a * (accel * (xs - x_m) + alpha * (xs ** 2 - x_m ** 2) / 2)
    assert shear[-1] == pytest.approx(-m_e * (accel + alpha * x_e), rel=1e-6)     # the tip's balance
    ys = cumulative_trapezoid(shear / (3 * n2 * (m_e * x_e + rho_a * (x_e ** 2 - xs ** 2) / 2)), xs, initial=0.0)
    analytic = np.interp(x, xs, ys - ys[-1] * (xs - x_m) / (x_e - x_m))
    assert np.abs(analytic).max() > 5.0
    np.testing.assert_allclose(bow, analytic, rtol=0, atol=2e-3 * np.abs(analytic).max())


def _lateral_rms_velocity(run):
    """RMS over the tether points of the velocity relative to their best rigid motion, across the
    chord (string modes), at every sample (m/s)."""
    from edt_exudyn.physics.kernels.tether_loads import rigid_motion
    out = []
    for x, v in zip(run.positions_m, run.velocities_m_s):
        c, vc, w = rigid_motion(x, v, np.ones(x.shape[0]))
        relative = v - (vc + np.cross(w, x - c))
        u = (x[-1] - x[0]) / np.linalg.norm(x[-1] - x[0])
        relative -= np.outer(relative @ u, u)
        out.append(np.sqrt((relative ** 2).sum(axis=1).mean()))
    return np.array(out)


def test_equilibrium_start_leaves_the_string_modes_nearly_at_rest():
    # Physics: the straight start under the full Lorentz load (no ramp, no lateral damping) throws
    # the string into its first mode (period ~650 s) with the static bow as amplitude; started from
    # the static bow the string only follows the slowly changing loads and libration. Measured over
    # the first orbit (RMS lateral velocity relative to the rigid motion): 0.59 / 0.18 m/s at most,
    # 0.33 / 0.076 m/s on average (straight / equilibrium); over the first 200 s 0.46 / 0.02 m/s.
    lateral = {}
    for shape in ("straight", "equilibrium"):
        case, ctx, y0 = em1("lumped_mass", "tether.elements=10", f"tether.initial_shape={shape}")
        traj = run_flexible(ctx, y0, duration_s=5800.0, output_step_s=20.0)
        assert traj.success
        lateral[shape] = _lateral_rms_velocity(traj.run)
    straight, equilibrium = lateral["straight"], lateral["equilibrium"]
    assert equilibrium[:11].max() < 0.1 * straight[:11].max()
    assert equilibrium.mean() < 0.35 * straight.mean()
    assert equilibrium.max() < 0.5 * straight.max()


def test_equilibrium_start_refuses_a_load_the_tether_cannot_hold():
    # Reference: the gravity-gradient tension at a 0.2 kg tip (~1.4 mN) cannot hold the ~70 mN
    # Lorentz load: no taut equilibrium exists, and the case says so in one line.
    from edt_exudyn.errors import CaseError
    from edt_exudyn.physics.tether.model import build_case_system
    case, ctx, y0 = em1("lumped_mass", "tether.elements=10", "tether.end_mass_kg=0.2",
                           "tether.initial_shape=equilibrium")
    with pytest.raises(CaseError, match="tether.initial_shape"):
        build_case_system(case, ctx.blocks, y0, tables=ctx.tables)
