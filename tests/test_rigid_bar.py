"""Rigid-bar and spinning attitudes (physics/kernels/attitude_rigid_bar.py, physics/kernels/attitude_spinning.py).

References: linear libration theory (in-plane period T/sqrt(3), out-of-plane T/2 in a circular
orbit; Beletsky & Levin 1993), the Jacobi integral of a rigid body in a circular Keplerian
orbit (the energy in the orbiting frame), the ALV model (the bar locked on the local vertical,
the tether spinning at zero rate), the time average of a fast spin, and the flexible tether
on exudyn with a heavy end mass.
"""
import math

import numpy as np
import pytest

from edt_exudyn import constants as C
from edt_exudyn import load_case, run_case
from edt_exudyn.errors import CaseError
from edt_exudyn.engine.forces import compose
from edt_exudyn.physics.kernels import layout as L
from edt_exudyn.physics.kernels.rhs import derivative
from edt_exudyn.engine.propagator import propagate
from edt_exudyn.physics.rigid_bar import STATE_SCALE_M, mass_properties
from edt_exudyn.engine.simulation import initial_state

KEPLER = {"tether.attitude": "rigid_bar", "perturbations.gravity": "kepler", "perturbations.lorentz": False,
          "perturbations.drag": False, "environment.enabled": False, "orbit.eccentricity": 0.0}


def _kepler_bar(**over):
    sets = dict(KEPLER, **{"simulation.rtol": 1e-12, "simulation.atol": 1e-9, "simulation.output_step_s": 10.0})
    sets.update(over)
    return load_case("PER1", sets)


def _period(t, x):
    """Mean period from the upward zero crossings of x(t) (linear interpolation)."""
    k = np.nonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))[0]
    tc = t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])
    return np.diff(tc).mean(), tc.size


def _orbit_period(case):
    a = case.orbit.semi_major_axis_m
    return 2.0 * math.pi * math.sqrt(a ** 3 / C.MU_EARTH_M3_S2)


@pytest.mark.parametrize("plane, key, factor", [("inplane", "tether.libration_inplane_deg", 1.0 / math.sqrt(3.0)),
                                                ("outplane", "tether.libration_outplane_deg", 0.5)])
def test_small_libration_periods_match_linear_theory(plane, key, factor):
    case = _kepler_bar(**{key: 0.5, "simulation.duration_days": 4.0 * 5800.0 / 86400.0})
    res = run_case(case)
    T = _orbit_period(case)
    period, crossings = _period(res["t_s"], res[f"libration_{plane}_deg"])
    assert crossings >= 4
    assert abs(period / (factor * T) - 1.0) < 0.005, (period, factor * T)


def test_jacobi_integral_conserved_in_circular_kepler_orbit():
    """J = 1/2 I |d'_rel|^2 - 1/2 I |w x d|^2 + 1/2 n^2 I (1 - 3 (d . e_r)^2), computed here from
    the bar's axis d and its inertial rate (w = n e_n the orbital frame's rate): conserved for any
    amplitude when the orbit is circular (a large, coupled libration of 40 and 25 deg)."""
    case = _kepler_bar(**{"tether.libration_inplane_deg": 40.0, "tether.libration_outplane_deg": 25.0,
                          "simulation.duration_days": 0.25, "simulation.output_step_s": 300.0})
    blocks = compose(case)
    y0 = initial_state(case)
    y0[8] += 1.5e-4 * STATE_SCALE_M     # and a kick of 1.5e-4 rad/s out of the rest in the orbiting frame
    traj = propagate(y0, blocks, case.simulation)
    assert traj.success
    inertia = mass_properties(case)[2]
    J = []
    for y in traj.y:
        r, v = y[0:3], y[3:6]
        rn = np.linalg.norm(r)
        e_r = r / rn
        h = np.cross(r, v)
        e_n = h / np.linalg.norm(h)
        e_t = np.cross(e_n, e_r)
        theta, phi, p, q = y[6:10] / STATE_SCALE_M
        d = math.cos(phi) * (math.cos(theta) * e_r + math.sin(theta) * e_t) + math.sin(phi) * e_n
        b_theta = np.cross(e_n, d) / math.cos(phi)
        b_phi = np.cross(d, b_theta)
        omega_bar = p * b_theta + q * b_phi
        w = np.linalg.norm(h) / rn ** 2 * e_n
        d_rel = np.cross(omega_bar, d) - np.cross(w, d)
        n2 = C.MU_EARTH_M3_S2 / rn ** 3
        J.append(0.5 * inertia * (d_rel @ d_rel - np.cross(w, d) @ np.cross(w, d))
                 + 0.5 * n2 * inertia * (1.0 - 3.0 * (d @ e_r) ** 2))
    J = np.array(J)
    assert np.max(np.abs(J / J[0] - 1.0)) < 1e-9, np.max(np.abs(J / J[0] - 1.0))
    # the libration really moved: the test is not of a bar at rest
    assert np.ptp(traj.y[:, 6]) / STATE_SCALE_M > 0.5


def _em1(attitude, **over):
    sets = {"tether.attitude": attitude, "simulation.duration_days": 0.05, "simulation.output_step_s": 60.0,
            "simulation.integrator": "rk4", "simulation.step_s": 20.0}
    sets.update(over)
    return load_case("PER1", sets)


def test_rigid_bar_right_hand_side_at_zero_libration_is_alv_bitwise():
    bar, alv = _em1("rigid_bar"), _em1("alv")
    bb, ba = compose(bar), compose(alv)
    y_bar = initial_state(bar)
    dy_bar, dy_alv = np.empty(10), np.empty(6)
    for t in (0.0, 1234.5):
        derivative(t, y_bar, bb, dy_bar)
        derivative(t, y_bar[:6].copy(), ba, dy_alv)
        assert np.array_equal(dy_bar[:6], dy_alv)
    # and the bar does respond: the Lorentz torque drives the libration
    assert dy_bar[8] != 0.0


def test_rigid_bar_locked_at_zero_reproduces_alv_exactly():
    bar, alv = _em1("rigid_bar"), _em1("alv")
    bb = list(compose(bar))
    bb[L.BLK_ATTITUDE] = bb[L.BLK_ATTITUDE].copy()
    bb[L.BLK_ATTITUDE][L.ATT_LOCKED] = 1.0
    t_bar = propagate(initial_state(bar), tuple(bb), bar.simulation)
    t_alv = propagate(initial_state(alv), compose(alv), alv.simulation)
    assert t_bar.success and t_alv.success
    assert np.array_equal(t_bar.y[:, 0:6], t_alv.y)
    assert np.all(t_bar.y[:, 6:8] == 0.0)


# DOP853 slow-marked (the 15-minute budget: it compiles the spinning DOP853 loop for itself alone)
@pytest.mark.parametrize("integrator", ["rk4", pytest.param("dop853", marks=pytest.mark.slow)])
def test_spinning_at_zero_rate_equals_alv(integrator):
    spin = run_case(_em1("spinning", **{"simulation.integrator": integrator}))
    alv = run_case(_em1("alv", **{"simulation.integrator": integrator}))
    for col in ("x_m", "vz_m_s", "a_m"):
        assert np.array_equal(spin[col], alv[col]), col
    # the output rows' u_t: compiled here, numpy for ALV (equal to round-off)
    for col in ("i_av", "Fx_N", "Em_V_m"):
        assert np.allclose(spin[col], alv[col], rtol=1e-12, atol=0.0), col
    assert np.all(spin["spin_angle_deg"] == 0.0)


def test_spin_average_matches_the_resolved_fast_spin():
    """A spin 16 times faster than the orbit: the orbit under the turn-averaged force follows the
    one that resolves the spin (loss of semi-major axis within 1 %; the averaged run's steps are
    orbit-sized)."""
    over = {"simulation.duration_days": 0.25, "simulation.integrator": "dop853", "simulation.rtol": 1e-9,
            "simulation.atol": 1e-4, "tether.spin_rate_deg_s": 360.0 * 16 / 5800.0}
    resolved = run_case(_em1("spinning", **over))
    averaged = run_case(_em1("spinning", **dict(over, **{"tether.spin_averaged": True})))
    da_res = resolved["a_m"][-1] - resolved["a_m"][0]
    da_avg = averaged["a_m"][-1] - averaged["a_m"][0]
    assert da_res < -50.0      # the Lorentz drag does act on the spinning tether
    assert abs(da_avg / da_res - 1.0) < 0.01, (da_avg, da_res)
    # the spin angle column turns at the set rate
    psi = np.unwrap(np.radians(resolved["spin_angle_deg"]))
    assert np.allclose(np.degrees(psi - psi[0]), over["tether.spin_rate_deg_s"] * resolved["t_s"], atol=1e-6)


def test_rigid_bar_columns_and_summary():
    res = run_case(_em1("rigid_bar", **{"simulation.integrator": "dop853", "simulation.duration_days": 0.2,
                                        "tether.libration_inplane_deg": 5.0}))
    for col in ("libration_inplane_deg", "libration_outplane_deg", "libration_amplitude_deg", "current_on",
                "i_av", "Fx_N"):
        assert np.all(np.isfinite(res[col])), col
    assert res["libration_inplane_deg"][0] == pytest.approx(5.0)
    assert np.all(res["current_on"] == 1.0) and np.all(res["current_duty"] == 1.0)
    s = res.summary
    assert s["current_duty"] == 1.0
    assert s["tumbled"] in (True, False)
    assert s["libration_max_deg"] == pytest.approx(np.max(res["libration_amplitude_deg"]))


def test_libration_control_bounds_the_amplitude():
    """EM1 on PER1 for one day: uncontrolled, the Lorentz torque pumps the libration past 30 deg;
    under the libration control (energy_rate_smooth, the default law) at 15 deg the amplitude stays
    near the limit while the current still flows a good part of the time."""
    over = {"simulation.integrator": "dop853", "simulation.duration_days": 1.0, "simulation.output_step_s": 300.0,
            "simulation.stop_on_tumble": False}
    free = run_case(_em1("rigid_bar", **over))
    held = run_case(_em1("rigid_bar", **dict(over, **{"electric.libration_limit_deg": 15.0})))
    assert free.summary["libration_max_deg"] > 30.0
    assert held.summary["libration_max_deg"] < 20.0
    assert 0.3 < held.summary["current_duty"] < 1.0
    assert np.all((held["current_on"] >= 0.0) & (held["current_on"] <= 1.0))


def test_rigid_bar_stops_when_it_tumbles():
    """Uncontrolled, the EM1 bar on PER1 turns past the horizontal within days: the run ends there
    with its own status (simulation.stop_on_tumble), its last row on the event."""
    res = run_case(_em1("rigid_bar", **{"simulation.integrator": "dop853", "simulation.duration_days": 10.0,
                                        "simulation.output_step_s": 600.0}))
    s = res.summary
    assert s["stop_reason"].startswith("tumbled") and s["success"] and s["deorbit_days"] is None
    assert s["tumbled"] and s["simulated_days"] < 10.0
    assert res["bar_vertical"][-1] == pytest.approx(0.0, abs=1e-6)
    assert np.all(res["bar_vertical"][:-1] > 0.0)


def test_bad_rigid_bar_mass_is_a_case_error():
    with pytest.raises(CaseError, match="tether.end_mass_kg"):
        load_case("PER1", {"tether.attitude": "rigid_bar", "tether.end_mass_kg": 600.0})
    with pytest.raises(CaseError, match="tether.attitude"):
        load_case("OPE1", {"tether.attitude": "rigid_bar"})
    # the on/off switch holds a mode between steps, which the bar's compiled right-hand side cannot
    with pytest.raises(CaseError, match="electric.libration_law"):
        load_case("PER1", {"tether.attitude": "rigid_bar", "electric.libration_limit_deg": 20.0,
                           "electric.libration_law": "energy_switch"})


@pytest.mark.slow
def test_rigid_bar_agrees_with_flexible_tether_with_heavy_end_mass():
    """A 250 kg end mass makes the 2 km tether stiff: over 0.2 days of EM1 the rigid bar's loss of
    semi-major axis and its libration amplitudes agree with the flexible chain within 5 %
    (measured: 0.6 %, 0.8 % in plane, 1.1 % out of plane). The chain's ten lumped masses and its
    stretch shift the libration frequencies slightly, so the angles drift in phase over the five
    periods: their RMS difference stays within 15 % of the amplitude (measured 9 %)."""
    over = {"tether.end_mass_kg": 250.0, "simulation.duration_days": 0.2, "simulation.output_step_s": 300.0,
            "tether.libration_inplane_deg": 10.0, "tether.libration_outplane_deg": 5.0,
            "simulation.integrator": "dop853", "tether.elements": 10, "simulation.flex_solver": "generalized_alpha",
            "simulation.flex_step_s": 0.5}
    bar = run_case(load_case("PER1", dict(over, **{"tether.attitude": "rigid_bar"})))
    flex = run_case(load_case("PER1", dict(over, **{"tether.attitude": "lumped_mass"})))
    da_bar = bar["a_m"][-1] - bar["a_m"][0]
    da_flex = flex["a_m"][-1] - flex["a_m"][0]
    assert abs(da_bar / da_flex - 1.0) < 0.05, (da_bar, da_flex)
    for col in ("libration_inplane_deg", "libration_outplane_deg"):
        amp_bar, amp_flex = np.max(np.abs(bar[col])), np.max(np.abs(flex[col]))
        assert abs(amp_bar / amp_flex - 1.0) < 0.05, (col, amp_bar, amp_flex)
        assert np.sqrt(np.mean((bar[col] - flex[col]) ** 2)) < 0.15 * amp_flex, col


# ---- the hierarchy's limits (issue 22): the same libration control on the rigid bar and the chain ----
def _loss_m(res, ref):
    """The semi-major axis the Lorentz force took at the last row: against the run without it
    (the osculating a's J2 and harmonic oscillation, identical in both, cancels)."""
    return float(ref["a_m"][-1] - res["a_m"][-1])


def _hierarchy_runs(days, elements, over, attitudes=("rigid_bar", "lumped_mass")):
    base = {"simulation.duration_days": days, "simulation.output_step_s": 60.0, "tether.elements": elements,
            "simulation.integrator": "dop853", "simulation.flex_solver": "generalized_alpha",
            "simulation.flex_step_s": 0.5, **over}
    free = dict(base, **{"tether.attitude": "alv", "perturbations.lorentz": False, "electric.libration_limit_deg": 0.0})
    ref = run_case(load_case("PER1", free))
    return ref, {a: run_case(load_case("PER1", dict(base, **{"tether.attitude": a}))) for a in attitudes}


# the stiff limit: EA x 100 (a 2.6e-7 stretch under the gravity-gradient tension) and a 250 kg end mass,
# started at 10 deg in plane and 5 out so that the control (8 deg) acts from the start; the chain in the
# centre-of-mass frame at its default step (20 s): the inertial frame's 0.5 s cannot carry EA x 100 (the
# centre-of-mass guard stopped it in its first minute at 0.5 and 0.1 s steps)
STIFF = {"tether.end_mass_kg": 250.0, "tether.libration_inplane_deg": 10.0, "tether.libration_outplane_deg": 5.0,
         "tether.youngs_modulus_Pa": 7.0e12, "simulation.flex_frame": "com_relative", "simulation.flex_step_s": 0.0}


def _check_stiff_limit(ref, runs, angle_deg, loss_rel):
    bar = runs["rigid_bar"]
    for name, res in runs.items():
        assert res.summary["success"], (name, res.summary["stop_reason"])
        # rows at the same times: a duration that is not a whole number of output steps puts the
        # flexible rows on a uniformly shortened grid and the bar's on the given one with a short last
        # row (0.03 days: up to 47 s apart, which read as 0.86 deg of libration; docs/validation.md)
        np.testing.assert_array_equal(res["t_s"], bar["t_s"])
        for col in ("libration_inplane_deg", "libration_outplane_deg"):
            assert np.max(np.abs(res[col] - bar[col])) < angle_deg, (name, col)
        assert _loss_m(res, ref) == pytest.approx(_loss_m(bar, ref), rel=loss_rel), name


@pytest.mark.parametrize("limit_deg", [0.0, 8.0], ids=["uncontrolled", "controlled"])
def test_stiff_chain_follows_the_rigid_bar_controlled_and_uncontrolled(limit_deg):
    """The stiff limit (issue 22 item 3): the 10-element chain is the rigid bar, uncontrolled and under
    the same control (energy_rate_smooth at 8 deg): over 0.25 days its libration angles follow the
    bar's within the issue's 0.5 deg (measured 0.26 / 0.09 deg in / out of plane uncontrolled, 0.20 /
    0.05 controlled) and its loss of semi-major axis the bar's within 2 % (measured 0.03 %, 0.9 %),
    its duty within 0.05 (0.557 against 0.562). The difference grows with time as a phase drift
    (docs/validation.md, "The stiff limit"): half of it is the frame's 20 s step (0.10 deg at 5 and
    2.5 s), the rest the Lorentz torque's two models (0.01 deg with the Lorentz force off). The 1 deg
    this test allowed before was its rows' times: 0.03 days is not a whole number of 60 s rows."""
    ref, runs = _hierarchy_runs(0.25, 10, dict(STIFF, **{"electric.libration_limit_deg": limit_deg}))
    _check_stiff_limit(ref, runs, 0.5, 0.02)
    duty = [r.summary["current_duty"] for r in runs.values()]
    assert abs(duty[0] - duty[1]) < 0.05
    if limit_deg > 0.0:
        assert 0.2 < runs["rigid_bar"].summary["current_duty"] < 0.9          # the control acts


@pytest.mark.slow
def test_stiff_chain_follows_the_rigid_bar_over_a_day_at_a_shorter_step():
    """The issue's 1-day version: at the frame's 20 s step the chain drifts 1.0 deg in plane from the bar
    in a day uncontrolled (the step's phase error, docs/validation.md, "The stiff limit"); at 5 s it
    stays within the issue's 0.5 deg (measured 0.43 uncontrolled, 0.35 controlled), and its loss within
    2 % (0.14 %, 0.08 %). ANCF over 0.25 days at 20 s: 0.28 and 0.21 deg, 0.04 % and 0.9 %."""
    for limit_deg in (0.0, 8.0):
        over = dict(STIFF, **{"electric.libration_limit_deg": limit_deg, "simulation.flex_step_s": 5.0})
        ref, runs = _hierarchy_runs(1.0, 10, over)
        _check_stiff_limit(ref, runs, 0.5, 0.02)
        ref, runs = _hierarchy_runs(0.25, 10, dict(STIFF, **{"electric.libration_limit_deg": limit_deg}),
                                    ("rigid_bar", "ancf"))
        _check_stiff_limit(ref, runs, 0.5, 0.02)


def test_same_control_and_cap_on_the_rigid_bar_and_the_chain():
    """PER1's hardware (15 kg end mass) with the emitter current capped at 0.3 A (it binds over part
    of the orbit) and the libration control at 8 deg, started at 10 deg in plane so that the control
    acts at once: over 0.03 days the rigid bar and the 10-element chain lose the same semi-major axis
    within 3 % and their current duty agrees within 0.05; the cap holds on both."""
    over = {"electric.control": "current_limit", "electric.current_limit_A": 0.3, "electric.libration_limit_deg": 8.0,
            "tether.libration_inplane_deg": 10.0}
    ref, runs = _hierarchy_runs(0.03, 10, over)
    bar, chain = runs["rigid_bar"], runs["lumped_mass"]
    assert _loss_m(chain, ref) == pytest.approx(_loss_m(bar, ref), rel=0.03)
    assert abs(chain.summary["current_duty"] - bar.summary["current_duty"]) < 0.05
    assert bar.summary["current_duty"] < 0.95
    for res in (bar, chain):
        assert np.all(res["I_C_A"] <= 0.3 * (1 + 1e-8))
        # the delivered current is the capped law's times the control's factor, on both models
        capped = res["current_on"] > 0.999
        assert np.any(np.isclose(res["I_C_A"][capped], 0.3, rtol=2e-3))


@pytest.mark.slow
def test_same_control_and_cap_over_half_a_day_of_per1_flexible():
    """The issue's version: cases/PER1-flexible.toml (20-element chain, 2.5 A cap, control at
    20 deg, ramp 300 s) with the law both models run, energy_rate_smooth, against the rigid bar
    over 0.5 days: the duty within 0.05 (measured 0.793 and 0.792) and the loss of semi-major axis
    within 6 %, not the issue's 3 %: measured 1.254 km on the bar, 1.198 km on the chain (4.5 %),
    the chain's current lower (mean 0.49 against 0.52 A) with its larger libration (20.6 against
    16.9 deg) and its bow (docs/validation.md, "Like for like"). At the lateral damping 0.2 those
    figures were measured at: the case's own 0 lets the chain go slack within the half day, and the
    explicit solver that then carries it took 634 s of the suite; the comparison is of the control,
    which a taut chain isolates."""
    base = {"simulation.duration_days": 0.5, "simulation.output_step_s": 600.0,
            "electric.libration_law": "energy_rate_smooth", "tether.lateral_damping_ratio": 0.2}
    ref = run_case(load_case("PER1-flexible", dict(base, **{"tether.attitude": "alv", "perturbations.lorentz": False,
                                                            "electric.libration_limit_deg": 0.0})))
    bar = run_case(load_case("PER1-flexible", dict(base, **{"tether.attitude": "rigid_bar"})))
    chain = run_case(load_case("PER1-flexible", base))
    assert _loss_m(chain, ref) == pytest.approx(_loss_m(bar, ref), rel=0.06)
    assert abs(chain.summary["current_duty"] - bar.summary["current_duty"]) < 0.05


def test_the_limit_trade_panel_draws_each_inclination_against_the_libration_limit(tmp_path):
    """A rigid-bar sweep over inclination and libration limit (issue 22 item 6) is drawn as the
    libration map's trade panel: one line per inclination, its points the sweep's deorbit times
    against the limit, as sweep.csv holds them (read here with the csv module)."""
    import csv
    from edt_exudyn.apps import cli, libration_map
    out = tmp_path / "trade"
    assert cli.main(["sweep", "PER1", "--set", "tether.attitude=rigid_bar", "--set", "orbit.eccentricity=0",
                     "--set", "simulation.stop_altitude_km=599.7", "--set", "simulation.output_step_s=600",
                     "--vary", "orbit.inclination_deg=0,60", "--vary", "electric.libration_limit_deg=5,20",
                     "--jobs", "1", "-o", str(out)]) == 0
    sweep = out / "PER1"
    with open(sweep / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and all(r["status"] == "ok" and float(r["deorbit_days"]) > 0 for r in rows)
    assert libration_map.varies_limit(sweep) and libration_map.is_libration_map([sweep])
    fig, first = libration_map.libration_map_figure([sweep])
    trade = fig.axes[2]
    lines = {line.get_label(): line for line in trade.get_lines()}
    for inc in (0.0, 60.0):
        expected = sorted((float(r["electric.libration_limit_deg"]), float(r["deorbit_days"]))
                          for r in rows if float(r["orbit.inclination_deg"]) == inc)
        line = lines[f"{inc:g} deg"]
        assert list(zip(line.get_xdata(), line.get_ydata())) == expected
    assert first == sweep and not fig.axes[0].get_lines()        # no inclination-only sweep: the map panel is empty


def test_flexible_spot_checks_are_drawn_as_their_own_markers(tmp_path):
    """A flexible sweep on the libration map (issue 22 item 6's spot checks) is drawn as markers without
    a line, its label naming the settings every flexible figure states (elements, lateral damping,
    frame, step); the points are sweep.csv's finished runs (written here by hand), a failed run not
    drawn. Reference: the rows written."""
    import json
    from edt_exudyn.apps import libration_map
    d = tmp_path / "spots" / "PER1"
    d.mkdir(parents=True)
    (d / "sweep.json").write_text(json.dumps({
        "schema_version": 2, "case": "PER1", "case_file": "PER1.toml", "case_file_sha256": "0", "vary": ["orbit.inclination_deg"],
        "set": ["tether.attitude='lumped_mass'", "tether.elements=20", "electric.libration_limit_deg=20",
                "tether.lateral_damping_ratio=0.2", "simulation.flex_frame='com_relative'", "simulation.flex_step_s=0"]}))
    header = "orbit.inclination_deg,status,deorbit_days,stop_reason,simulated_days,final_alt_m,wall_time_s,message,tumbled,libration_max_deg,status_code"
    (d / "sweep.csv").write_text(header + "\n0.0,failed,,error,,,1.0,NaN,,,\n"
                                 "30.0,ok,21.5,altitude,21.5,2e5,1.0,,False,20.1,1\n60.0,ok,48.25,altitude,48.25,2e5,1.0,,False,20.3,1\n")
    fig, first = libration_map.libration_map_figure([d])
    assert first == d
    ax = fig.axes[0]
    (spot,) = [line for line in ax.get_lines() if line.get_marker() == "*"]
    assert spot.get_linestyle() == "None"
    assert list(zip(spot.get_xdata(), spot.get_ydata())) == [(30.0, 21.5), (60.0, 48.25)]
    # the frame's default step as the run would take it (step_rule.py: PER1's uncapped current, 13.6 s)
    from edt_exudyn.engine.flexible_driver import frame_step_choice
    from edt_exudyn.physics.orbit import orbit_state
    from edt_exudyn.physics.tether.model import tether_model
    case = load_case("PER1", json.loads((d / "sweep.json").read_text())["set"])
    step = f"{frame_step_choice(case, tether_model(case), orbit_state(case))[0]:.3g} s step"
    assert f"20 elements, lateral damping 0.2, centre-of-mass frame, {step}" in spot.get_label()
    # keys the sweep left at their defaults are named as the case resolves them (the frame has been
    # the default since issue 23: a label that assumed "inertial" for an unset key named the wrong one)
    record = json.loads((d / "sweep.json").read_text())
    record["set"] = [item for item in record["set"] if not item.startswith("simulation.flex_")]
    (d / "sweep.json").write_text(json.dumps(record))
    fig, _ = libration_map.libration_map_figure([d])
    (spot,) = [line for line in fig.axes[0].get_lines() if line.get_marker() == "*"]
    default = load_case("PER1", record["set"]).simulation
    assert default.flex_frame == "com_relative" and f"centre-of-mass frame, {step}" in spot.get_label()
