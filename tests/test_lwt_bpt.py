"""Tether types (tether.type = "lwt" | "bpt") and the Earth shadow (physics/kernels/shadow.py,
physics/kernels/oml_laws.py, current_laws.py; docs/electrical.md).

References: an independent slow solver of the LWT equations (scipy solve_ivp + brentq), the
bare floating tether, the standard solver with the photovoltaic power as the supply, analytic
eclipse fractions of a circular orbit, the black-body photon flux in closed form, and
published solar coordinates.
"""
import datetime as dt
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import zeta

from edt_exudyn import constants as C
from edt_exudyn.physics import current_laws as CL
from edt_exudyn.physics import electrical as el
from edt_exudyn.engine.case import julian_date, load_case
from edt_exudyn.physics.kernels import oml, shadow

TAPE = el.TetherGeometry.tape(0.02, 50e-6, 2000.0)
K_B = 1.380649e-23


def lwt_block(**tether):
    return CL.electrical_block(load_case("LWT-deorbit", {f"tether.{k}": v for k, v in tether.items()}))


def ref_lwt(xi_t, s, em, mu):
    """Floating tether with emission em on its cathodic part, i = 0 at both ends: i_av."""
    def f(x, y):
        i, phi, _ = y
        di = 0.75 * math.sqrt(phi) if phi > 0 else (-0.75 * mu * math.sqrt(-phi) - em if phi < 0 else 0.0)
        return [di, i - s, i]

    def end(p):
        return solve_ivp(f, (0, xi_t), [0.0, p, 0.0], method="DOP853", rtol=1e-11, atol=1e-14).y[:, -1]
    a, b = -0.5 * xi_t, 0.5 * xi_t
    while end(a)[0] > 0:
        a *= 2
    while end(b)[0] < 0:
        b *= 2
    i, phi, q = end(brentq(lambda p: end(p)[0], a, b, xtol=1e-13, rtol=1e-13))
    return q / xi_t


def test_richardson_and_photon_flux():
    # Richardson-Dushman by hand; the photon flux of the Sun's black body above 0 eV in closed
    # form: pi (R_sun/AU)^2 2 (kT/h)^3 / c^2 * 2 zeta(3)
    j = CL.thermionic_current_density_A_m2(1.0, 400.0, 1.20173e6)
    assert j == pytest.approx(1.20173e6 * 400.0 ** 2 * math.exp(-C.ELEMENTARY_CHARGE_C / (K_B * 400.0)), rel=1e-12)
    kT = K_B * CL.SUN_TEMPERATURE_K
    total = math.pi * (shadow.SUN_RADIUS_M / shadow.AU_M) ** 2 * 2 * (kT / 6.62607015e-34) ** 3 / 299792458.0 ** 2 \
        * 2 * zeta(3)
    assert CL.solar_photon_flux_above_m2_s(1e-9) == pytest.approx(total, rel=1e-6)
    fl = [CL.solar_photon_flux_above_m2_s(w) for w in (0.5, 1.0, 2.0, 4.0)]
    assert np.all(np.diff(fl) < 0)


def test_lwt_emission_off_equals_bare_floating():
    # no emission (work function 50 eV, no photoemission): the LWT is the bare tether with zero
    # current at its cathodic end, i.e. the floating bare tether (a -10 kV emitter drop keeps the
    # bare tether's emitter from emitting); ions on, both polarities
    blk = lwt_block(work_function_eV=50.0, photoemission_yield=0.0)
    blk[oml.H_MU] = el.MU_ION
    hw = el.ElectricalHardware(V_C_V=-1e4, ion_collection=True, wrong_polarity="floating")
    for Em, N0 in ((0.12, 5e11), (0.2, 2e12), (-0.15, 1e12)):
        sol = oml.oml_law_fast(Em, N0, blk, 1.0, math.nan)
        ref = el.solve_straight(Em, N0, hw, TAPE)
        assert ref.status == "floating" and sol[1] == 0.0
        assert sol[0] == pytest.approx(ref.i_av, rel=1e-7)
    off = lwt_block(work_function_eV=50.0, photoemission_yield=0.0)
    assert oml.oml_law_fast(0.12, 5e11, off, 1.0, math.nan)[0] == 0.0     # no ions, no emission: no current


def test_lwt_against_reference():
    # reference: the slow floating-tether solver above with the emission term, normalised by hand
    blk = lwt_block()
    j_th = 1.20173e6 * 400.0 ** 2 * math.exp(-C.ELEMENTARY_CHARGE_C / (K_B * 400.0))
    j_ph = C.ELEMENTARY_CHARGE_C * 1e-4 * CL.solar_photon_flux_above_m2_s(1.0) / math.pi
    sA = TAPE.sigma_S_m * TAPE.area_m2
    solver = blk.copy()
    solver[[oml.H_T_POS, oml.H_T_NEG]] = -1.0        # the compiled solver, no tables
    for Em, N0, sunlit in ((0.12, 5e11, 1.0), (0.2, 2e12, 0.0), (0.08, 1e11, 0.4), (-0.1, 8e11, 1.0)):
        sol = oml.oml_law_fast(Em, N0, solver, sunlit, math.nan)
        Lstar = el.characteristic_length_m(Em, N0, TAPE)
        em = TAPE.perimeter_m * (j_th + sunlit * j_ph) * Lstar / (sA * abs(Em))
        assert sol[3] == pytest.approx(TAPE.L_b_m / Lstar, rel=1e-12)
        ref = ref_lwt(sol[3], math.copysign(1.0, Em), em, 0.0)
        assert sol[0] == pytest.approx(ref, rel=1e-6)
        assert sol[0] * Em > 0 and sol[1] == 0.0
        # the fast path's tables, within their certified 5e-4 (contract 2e-3)
        assert oml.oml_law_fast(Em, N0, blk, sunlit, math.nan)[0] == pytest.approx(ref, rel=2e-3)
    # more emission, more current (the cathodic part is the bottleneck)
    cur = [oml.oml_law_fast(0.12, 5e11, lwt_block(temperature_K=T), 1.0, math.nan)[0] for T in (300.0, 400.0, 500.0)]
    assert np.all(np.diff(cur) > 0)


def test_lwt_closed_form():
    # the straight LWT without ions in closed form (physics/kernels/oml_closed.lwt_floating) against:
    # the slow shooting solver where the far tip stays below the short-circuit plateau, and the
    # plateau member by hand, i_av = (xi_b - 1 - 1/(2 em)) / xi_b for xi_b >= 4 + 1/em
    # (i = 1 - (1 - x/4)^3 to x = 4, 1 to xi_b - 1/em, then falling linearly to 0)
    for xi, em in ((3.0, 0.5), (4.745, 0.32), (12.0, 0.05), (6.0, 0.3), (0.2, 3.0)):
        q, phi0, phiE = oml.lwt_floating(xi, 0.0, em)
        assert phi0 < 1.0 - 1e-6
        assert q / xi == pytest.approx(ref_lwt(xi, 1.0, em, 0.0), rel=1e-8)
        # the shooting solver agrees here too, and E_m < 0 is the mirror image
        pieces = oml.straight_pieces(xi, 0.0, -1.0, em)
        assert oml.solve_floating(pieces, 0.0, 1e-10, math.nan)[2] == pytest.approx(-q, rel=1e-8)
    for xi, em in ((10.0, 1.0), (8.0, 2.0), (40.0, 0.05)):
        q, phi0, phiE = oml.lwt_floating(xi, 0.0, em)
        assert phi0 == 1.0
        assert q / xi == pytest.approx((xi - 1.0 - 0.5 / em) / xi, rel=1e-12)
        assert phiE == pytest.approx(-0.5 / em, rel=1e-12)      # -(1/em) + em (1/em)^2 / 2 below 0
    # continuity across the plateau's edge xi_b = 4 + 1/em
    em = 0.5
    below = oml.lwt_floating(6.0 - 1e-9, 0.0, em)[0]
    above = oml.lwt_floating(6.0 + 1e-9, 0.0, em)[0]
    assert below == pytest.approx(above, rel=1e-6)


def test_lwt_strong_emission_is_the_ideal_cathode():
    # Published analytic limits, not figure values (no figure or table of the LWT papers is
    # available offline). Chen & Sanmartin (2012, Phys. Plasmas 19, 073508) find that thermionic
    # emission makes the cathodic segment short, so that the coated tether needs no active
    # cathode: as the emission grows the LWT becomes the bare tether with an ideal cathodic
    # contact (V_C = R = W_e = 0), whose average current Sanmartin, Martinez-Sanchez & Ahedo
    # (1993, J. Propul. Power 9, 353) give in closed form: i_av = 1 - 1/xi_t for xi_t >= 4
    # (the short-circuit current is reached at xi = 4) and i_av -> 0.3 xi_t^(3/2) for
    # xi_t << 1 (docs/physics.md). The LWT's departure from it is the cathodic segment,
    # O(1/em) (docs/electrical.md: i_av xi_b = xi_b - 1 - 1/(2 em) on the plateau).
    em = 1e5
    for xi in (4.5, 8.0, 40.0):
        q = oml.lwt_floating(xi, 0.0, em)[0]
        assert q / xi == pytest.approx(1.0 - 1.0 / xi, rel=1e-5)
    for xi in (1e-4, 1e-3):
        assert oml.lwt_floating(xi, 0.0, em)[0] / xi == pytest.approx(0.3 * xi ** 1.5, rel=2e-3)
    # between the limits: the bare tether with an ideal emitter from the standard solver
    # (another code path: the emitter's boundary condition, not i = 0 at both ends)
    hw = el.ElectricalHardware()
    for Em, N0 in ((0.05, 3e10), (0.1, 2e11), (0.2, 4e11)):
        ref = el.solve_straight(Em, N0, hw, TAPE, n_points=3)
        xi = TAPE.L_b_m / el.characteristic_length_m(Em, N0, TAPE)
        assert 0.3 < xi < 4.0
        assert oml.lwt_floating(xi, 0.0, em)[0] / xi == pytest.approx(ref.i_av, rel=1e-4)
    # with OML ion collection on the cathodic part too (Chen & Sanmartin 2015, Phys. Plasmas 22):
    # the compiled solver of the emitting floating tether tends to the same limit
    for xi in (0.5, 2.0, 3.5):
        q = oml.solve_floating(oml.straight_pieces(xi, 0.0, 1.0, em), el.MU_ION, 1e-10, math.nan)[2]
        assert q == pytest.approx(oml.lwt_floating(xi, 0.0, em)[0], rel=1e-4)


@pytest.mark.parametrize("emission", [0.0, 0.01, 0.1, 1.0])
def test_lwt_short_tether_current_balance(emission):
    # Analytic limit, not a figure: a tether much shorter than L* has no ohmic drop, so the bias
    # falls linearly, phi = x_B - xi, and the zero-bias point x_B balances the electrons
    # collected on the anodic part against the ions collected and the electrons emitted on the
    # cathodic part (the model of Chen & Sanmartin 2015: OML ions plus bias-independent
    # emission): x_B^(3/2) = mu_i (xi_t - x_B)^(3/2) + 2 em (xi_t - x_B). Without emission it
    # is the floating bare tether, x_B / xi_t = 1 / (1 + mu_i^(-2/3)) (3 % for O+). The average
    # current follows by integrating the profile: i_av xi_t = 0.3 x_B^(5/2) + c x_B^(3/2) / 2
    # - mu_i c^(5/2) / 5 - em c^2 / 2 with c = xi_t - x_B. Corrections are O(xi_t^(3/2)).
    mu = el.MU_ION
    xi = 1e-3
    em = emission * math.sqrt(xi)           # the scale where emission and collection compete
    xB = brentq(lambda x: x ** 1.5 - mu * (xi - x) ** 1.5 - 2.0 * em * (xi - x), 0.0, xi, xtol=1e-16, rtol=1e-14)
    c = xi - xB
    i_av = (0.3 * xB ** 2.5 + 0.5 * c * xB ** 1.5 - 0.2 * mu * c ** 2.5 - 0.5 * em * c * c) / xi
    phi0, phiE, q = oml.solve_floating(oml.straight_pieces(xi, 0.0, 1.0, em), mu, 1e-11, math.nan)
    assert phi0 == pytest.approx(xB, rel=1e-4)               # the tip bias is the anodic length
    assert phiE == pytest.approx(-c, rel=1e-4)
    assert q / xi == pytest.approx(i_av, rel=1e-3)
    if emission == 0.0:
        assert xB / xi == pytest.approx(1.0 / (1.0 + mu ** (-2.0 / 3.0)), rel=1e-12)


def test_lwt_segment_wise_equals_straight():
    blk = lwt_block()
    u = np.array([0.0, 0.6, 0.8])
    nodes = np.array([7e6, 0.0, 0.0]) + np.outer(np.linspace(0.0, 2000.0, 12), u)
    B = np.array([2.5e-5, 0.0, 0.0])
    v = np.array([0.0, 1000.0, -7400.0])
    Em = float(np.dot(np.cross(v, B), u))
    J0, J1, F, T = np.zeros(11), np.zeros(11), np.zeros(3), np.zeros(3)
    seg = oml.oml_segments_law(nodes, np.tile(v, (11, 1)), np.tile(B, (11, 1)), np.full(11, 6e11), blk, nodes[0],
                               math.nan, 1e-10, J0, J1, F, T, 0.7, math.nan)
    st = oml.oml_law_fast(Em, 6e11, blk, 0.7, math.nan)
    assert seg[0] == pytest.approx(st[0], rel=1e-7) and seg[1] == 0.0


def test_bpt_eclipse_equals_bare_without_bias():
    # umbra: the bare tether without supply (passive: its OML current; active: zero, wrong
    # polarity); full sun: the standard solver with W_e = the photovoltaic power; penumbra: the
    # supply scaled by the shadow function
    blk = CL.electrical_block(load_case("BPT-thrust"))
    g = el.TetherGeometry.round(2e-3, 6000.0)
    sA = g.sigma_S_m * g.area_m2
    for Em, N0 in ((0.1, 4e11), (-0.12, 8e11), (0.2, 2e12), (-0.05, 1e11)):
        dark = oml.oml_law_fast(Em, N0, blk, 0.0, math.nan)
        bare = el.solve_straight(Em, N0, el.ElectricalHardware(L_ins_m=4000.0), g)
        assert dark[0] == pytest.approx(bare.i_av, rel=2e-3, abs=1e-12)
        assert dark[6] == 0.0
        for nu in (1.0, 0.5):
            lit = oml.oml_law_fast(Em, N0, blk, nu, math.nan)
            ref = el.solve_straight(Em, N0, el.ElectricalHardware(W_e_W=50.0 * nu, L_ins_m=4000.0), g)
            assert lit[1] * sA * abs(Em) == pytest.approx(ref.I_C_A, rel=2e-3)
            assert lit[6] == pytest.approx(50.0 * nu)


def test_sun_position():
    # published solar coordinates: declination 0 at the March equinox 2000-03-20 07:35 UT and
    # +23.44 deg at the June solstice 2000-06-21 01:48 UT; distance 0.98329 AU at perihelion
    # 2000-01-03 05:18 UT (Astronomical Almanac 2000); the low-precision series is good to ~0.01 deg
    def dec(t):
        s = shadow.sun_position_m(julian_date(t))
        return math.degrees(math.asin(s[2] / np.linalg.norm(s)))
    utc = dt.timezone.utc
    assert dec(dt.datetime(2000, 3, 20, 7, 35, tzinfo=utc)) == pytest.approx(0.0, abs=0.02)
    assert dec(dt.datetime(2000, 6, 21, 1, 48, tzinfo=utc)) == pytest.approx(23.439, abs=0.02)
    r = np.linalg.norm(shadow.sun_position_m(julian_date(dt.datetime(2000, 1, 3, 5, 18, tzinfo=utc))))
    assert r / shadow.AU_M == pytest.approx(0.98329, abs=2e-4)


@pytest.mark.parametrize("beta_deg", [0.0, 35.0])
def test_eclipse_fraction_circular_orbit(beta_deg):
    # reference: the cylindrical shadow of a circular orbit at Sun angle beta above its plane,
    # fraction = acos(sqrt(1 - (R/r)^2) / cos beta) / pi; the conical shadow's umbra lies inside
    # the cylinder's and its mean darkness 1 - nu matches it to the penumbra's width
    R = shadow.EARTH_RADIUS_M
    r = R + 600e3
    beta = math.radians(beta_deg)
    sun = 1.496e11 * np.array([math.cos(beta), 0.0, math.sin(beta)])
    u = np.linspace(0.0, 2 * math.pi, 200001)[:-1]
    pos = r * np.stack([np.cos(u), np.sin(u), np.zeros_like(u)], axis=1)
    cyl = np.array([shadow.sunlit_fraction(p, sun, shadow.SHADOW_CYLINDRICAL) for p in pos])
    con = np.array([shadow.sunlit_fraction(p, sun, shadow.SHADOW_CONICAL) for p in pos])
    ref = math.acos(math.sqrt(1 - (R / r) ** 2) / math.cos(beta)) / math.pi
    assert np.mean(cyl == 0.0) == pytest.approx(ref, abs=2e-5)
    assert np.mean(con == 0.0) < ref < np.mean(con < 1.0)
    assert np.mean(1.0 - con) == pytest.approx(ref, rel=0.02)
    assert np.all((con >= 0.0) & (con <= 1.0))


def test_type_runs():
    # the two types on the point-mass path: LWT carries no emitter current; BPT's supply follows
    # the shadow (50 W in the sun, 0 W in the umbra, both seen within one orbit)
    from edt_exudyn import run_case
    over = {"simulation.duration_days": 0.07, "simulation.output_step_s": 120.0}
    lwt = run_case(load_case("LWT-deorbit", over))
    assert np.all(lwt["I_C_A"] == 0.0) and np.all(lwt["i_av"] > 0.0) and np.all(lwt["P_lorentz_W"] < 0.0)
    bpt = run_case(load_case("BPT-thrust", over))
    assert np.any(bpt["W_e_W"] == 50.0) and np.any(bpt["W_e_W"] == 0.0)
    assert np.all((bpt["W_e_W"] >= 0.0) & (bpt["W_e_W"] <= 50.0))
