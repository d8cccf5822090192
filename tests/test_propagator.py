"""Point-mass propagator against independent references: Kepler's equation, first-order J2
secular theory (Vallado, Fundamentals of Astrodynamics, eq. 9-41), the tableau's own
order conditions, and a geometric altitude crossing."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import edt_exudyn as edt
from edt_exudyn import constants as C
from edt_exudyn.physics.kernels.dop853_arc import dop853_tableau

MU = C.MU_EARTH_M3_S2


def kepler_position(a, e, inc, t):
    """Position on a Kepler orbit with argp = raan = 0 starting at perigee (Kepler's equation)."""
    n = math.sqrt(MU / a**3)
    M = n * t
    E = M.copy()
    for _ in range(30):
        E = E - (E - e * np.sin(E) - M) / (1 - e * np.cos(E))
    xp = a * (np.cos(E) - e)
    yp = a * math.sqrt(1 - e * e) * np.sin(E)
    return np.column_stack([xp, yp * math.cos(inc), yp * math.sin(inc)])


def test_tableau_order_conditions():
    # Reference: Butcher's consistency conditions, sum(b) = 1 and the row sums of A equal c
    A, B, Cc, E3, E5, D = dop853_tableau()
    assert abs(B.sum() - 1.0) < 1e-14
    np.testing.assert_allclose(A[:12, :12].sum(axis=1), Cc[:12], atol=1e-13)
    # the error estimators vanish on a constant derivative (sum of weights zero)
    assert abs(E5.sum()) < 1e-14 and abs(E3.sum()) < 1e-14


@pytest.mark.parametrize("name", ["OPE1", "OPE2"])
def test_kepler_elements_constant_and_orbit_matches_keplers_equation(name):
    # e = 0.005 constant to 1e-9 *relative* is 5e-12 absolute: that takes rtol 1e-12 (at the
    # benchmark's rtol 1e-10, e holds to ~6e-8 relative, i.e. 3e-10 absolute)
    res = edt.run_case(name, {"simulation.rtol": 1e-12, "simulation.atol": 1e-9})
    a0 = C.R_EARTH_M + 600e3
    assert np.max(np.abs(res["a_m"] / a0 - 1)) < 1e-9
    assert np.max(np.abs(res["e"] / 0.005 - 1)) < 1e-9
    inc = np.radians(res["inc_deg"])
    assert np.max(np.abs(inc - inc[0])) < 1e-9 * max(inc[0], 1.0)
    inc = math.radians(res.case["orbit.inclination_deg"])
    r_ref = kepler_position(a0, 0.005, inc, res["t_s"])
    r = np.column_stack([res["x_m"], res["y_m"], res["z_m"]])
    # along-track error after 5 days (75 orbits) stays at the decimetre level for rtol 1e-10
    assert np.max(np.linalg.norm(r - r_ref, axis=1)) < 1.0


def secular_slope(res, y):
    """Mean drift rate of ``y`` per second, short-period terms fitted out with harmonics of
    the argument of latitude u and the true anomaly f."""
    t = res["t_s"]
    f = np.radians(res["ta_deg"])
    u = f + np.unwrap(np.radians(res["argp_deg"]))
    cols = [np.ones_like(t), t]
    # f means nothing on a circular orbit: there the short-period terms go with u alone
    angles = (u, 2 * u, 3 * u) if res.case["orbit.eccentricity"] == 0 else \
        (u, 2 * u, 3 * u, f, 2 * f, 3 * f, 2 * u + f, 2 * u - f, 2 * u + 2 * f)
    for ang in angles:
        cols += [np.sin(ang), np.cos(ang)]
    return np.linalg.lstsq(np.column_stack(cols), y, rcond=None)[0][1]


def secular_rates(res):
    """Mean drift rates (rad/s) of RAAN and argp."""
    return (secular_slope(res, np.unwrap(np.radians(res["raan_deg"]))),
            secular_slope(res, np.unwrap(np.radians(res["argp_deg"]))))


@pytest.mark.parametrize("name", ["OPE3", "OPE4", "OPE5", "OPE6", "OPE7", "OPE8"])
def test_j2_secular_rates(name):
    res = edt.run_case(name)
    a = res["a_m"].mean()
    e = res["e"].mean()
    inc = math.radians(res.case["orbit.inclination_deg"])
    n = math.sqrt(MU / a**3)
    k = n * C.J2_EGM96 * (C.R_EARTH_M / (a * (1 - e * e))) ** 2
    raan_dot = -1.5 * k * math.cos(inc)
    argp_dot = 0.75 * k * (5 * math.cos(inc) ** 2 - 1)
    got_raan, got_argp = secular_rates(res)
    if res.case["orbit.eccentricity"] > 0:
        if inc == 0.0:
            # equatorial: RAAN is undefined and argp carries the longitude of perigee
            assert got_argp == pytest.approx(raan_dot + argp_dot, rel=5e-3)
        else:
            assert got_argp == pytest.approx(argp_dot, rel=5e-3)
    if inc > 0.0:
        assert abs(got_raan - raan_dot) <= 5e-3 * max(abs(raan_dot), 1e-3 * k)
    # no secular drift of a and e (first-order theory has none): the fitted drift over the
    # 5 days is far below the short-period amplitudes (~10 km in a, ~1e-3 in e); e is
    # ill-defined on the circular orbits
    span = res["t_s"][-1]
    assert abs(secular_slope(res, res["a_m"]) * span) < 5.0
    if res.case["orbit.eccentricity"] > 0:
        assert abs(secular_slope(res, res["e"]) * span) < 1e-5
    # Reference: a zonal field conserves the energy and the polar angular momentum exactly
    r = np.column_stack([res["x_m"], res["y_m"], res["z_m"]])
    v = np.column_stack([res["vx_m_s"], res["vy_m_s"], res["vz_m_s"]])
    rn = np.linalg.norm(r, axis=1)
    sin_lat = r[:, 2] / rn
    U = MU / rn * (1 - C.J2_EGM96 * (C.R_EARTH_M / rn) ** 2 * 0.5 * (3 * sin_lat**2 - 1))
    energy = 0.5 * np.sum(v * v, axis=1) - U
    hz = r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0]
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-9
    h0 = np.linalg.norm(np.cross(r[0], v[0]))
    assert np.max(np.abs(hz - hz[0])) < 1e-9 * h0


def test_rk4_agrees_with_dop853():
    # Reference: two independent integration schemes converge to the same orbit
    sets = {"simulation.duration_days": 0.2}
    ref = edt.run_case("OPE10", sets)
    rk = edt.run_case("OPE10", {**sets, "simulation.integrator": "rk4", "simulation.step_s": 5.0})
    d = np.hypot(ref["x_m"] - rk["x_m"], ref["y_m"] - rk["y_m"])
    assert np.max(d) < 0.05


def test_stop_altitude_crossing_time():
    # Reference: Kepler's equation gives the time the orbit first passes a given radius;
    # on the equator the geodetic altitude is |r| - a_WGS84
    sets = {"orbit.perigee_altitude_km": 300.0, "orbit.apogee_altitude_km": 900.0, "orbit.ta_deg": 180.0,
            "simulation.stop_altitude_km": 400.0, "simulation.duration_days": 0.2}
    res = edt.run_case("OPE1", sets)
    assert res.summary["stop_reason"].startswith("altitude")
    rp, ra = C.R_EARTH_M + 300e3, C.R_EARTH_M + 900e3
    a, e = 0.5 * (rp + ra), (ra - rp) / (ra + rp)
    r_stop = C.WGS84_A_M + 400e3
    E = 2 * math.pi - math.acos((1 - r_stop / a) / e)
    t_ref = (E - e * math.sin(E) - math.pi) / math.sqrt(MU / a**3)
    assert res.summary["deorbit_days"] * 86400 == pytest.approx(t_ref, abs=1e-3)
    assert res["alt_m"][-1] == pytest.approx(400e3, abs=1e-3)
    assert np.all(res["alt_m"][:-1] > 400e3)
