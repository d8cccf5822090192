"""Tests of edt_exudyn.physics.magnetic and physics/kernels/magnetic_sh.py.

Independent references: ppigrf 2.1.0 (pure-Python IGRF, called directly), the analytic
field of a point dipole, the Fraser-Smith (1987) eccentric-dipole formulas retyped here,
and the IGRF-14 release table.
"""
import datetime as dt
import importlib.resources

import numpy as np
import ppigrf
import ppigrf.ppigrf as ppigrf_module
import pytest

from edt_exudyn.physics import magnetic
from edt_exudyn.constants import OMEGA_EARTH_RAD_S
from edt_exudyn.physics.kernels import frames
from edt_exudyn.physics.kernels import magnetic_sh

A_KM = 6371.2
MU0_4PI = 1e-7          # mu0 / (4 pi), T m / A
J2000 = dt.datetime(2000, 1, 1, 12)


def jd_of(date):
    return 2451545.0 + (date - J2000).total_seconds() / 86400.0


def date_of(jd):
    return J2000 + dt.timedelta(days=jd - 2451545.0)


def rot_eci_to_ecef(theta):
    """Rotation about z by the Earth angle, written out here rather than taken from frames."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def random_leo_points(rng, n):
    """Geocentric radius (km), colatitude (deg), longitude (deg) and ECEF position (m)."""
    r_km = A_KM + rng.uniform(200.0, 2000.0, n)
    colat = np.degrees(np.arccos(rng.uniform(-1.0, 1.0, n)))
    lon = rng.uniform(-180.0, 180.0, n)
    th, ph = np.radians(colat), np.radians(lon)
    r_ecef = 1e3 * r_km[:, None] * np.stack(
        [np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=1)
    return r_km, colat, lon, r_ecef


def spherical_components_nT(b_ecef_T, colat, lon):
    """(B_r, B_theta, B_phi) in nT, ppigrf's order (radial, south, east)."""
    th, ph = np.radians(colat), np.radians(lon)
    e_r = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)
    e_th = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)], axis=-1)
    e_ph = np.stack([-np.sin(ph), np.cos(ph), np.zeros_like(ph)], axis=-1)
    b = 1e9 * b_ecef_T
    return (np.sum(b * e_r, axis=-1), np.sum(b * e_th, axis=-1), np.sum(b * e_ph, axis=-1))


def ppigrf_diag(r_km, colat, lon, dates, **kw):
    """ppigrf at point j and date j (it evaluates every date at every point: take the diagonal)."""
    br, bt, bp = ppigrf.igrf_gc(r_km, colat, lon, list(dates), **kw)
    return np.diag(br), np.diag(bt), np.diag(bp)


def dipole_field_T(k_T_m3, r_m):
    """Analytic point-dipole field B = (3 (k.u) u - k)/d^3, k = mu0 m/(4 pi), at r_m (N, 3)."""
    d = np.linalg.norm(r_m, axis=1)[:, None]
    u = r_m / d
    return (3.0 * np.sum(u * k_T_m3, axis=1)[:, None] * u - k_T_m3) / d ** 3


def kernel_field_ecef_T(block, r_ecef, t_s=0.0, theta=0.0):
    """Kernel field_eci_T at ECEF points, going through the inertial frame at angle theta."""
    rot = rot_eci_to_ecef(theta)
    return np.array([rot @ magnetic_sh.field_eci_T(t_s, rot.T @ x, theta, block) for x in r_ecef])


def ppigrf_gauss_nT(date):
    """g, h (nT) at a model year, read from ppigrf's own copy of the IGRF-14 file."""
    g, h = ppigrf_module.read_shc(ppigrf_module.shc_fn_igrf14)
    return g.loc[date], h.loc[date]


def test_igrf_matches_ppigrf():
    # Reference: ppigrf.igrf_gc (geocentric), 200 random LEO points and dates 2000-2025
    rng = np.random.default_rng(20240601)
    r_km, colat, lon, r_ecef = random_leo_points(rng, 200)
    jds = rng.uniform(jd_of(dt.datetime(2000, 1, 1)), jd_of(dt.datetime(2025, 1, 1)), 200)
    thetas = rng.uniform(0.0, 2.0 * np.pi, 200)
    b = np.array([kernel_field_ecef_T(magnetic.field_block("igrf", jd), x[None], theta=th)[0]
                  for jd, x, th in zip(jds, r_ecef, thetas)])
    ours = spherical_components_nT(b, colat, lon)
    ref = ppigrf_diag(r_km, colat, lon, [date_of(jd) for jd in jds])
    for o, p in zip(ours, ref):
        assert np.max(np.abs(o - p)) < 1.0


def test_truncated_igrf_matches_ppigrf_max_degree():
    # Reference: ppigrf.igrf_gc with max_degree = 5
    rng = np.random.default_rng(5)
    r_km, colat, lon, r_ecef = random_leo_points(rng, 20)
    date = dt.datetime(2013, 7, 2)
    b = kernel_field_ecef_T(magnetic.field_block("igrf", jd_of(date), nmax=5), r_ecef)
    ref = ppigrf.igrf_gc(r_km, colat, lon, date, max_degree=5)
    for o, p in zip(spherical_components_nT(b, colat, lon), ref):
        assert np.max(np.abs(o - p.ravel())) < 1.0


def test_secular_variation_over_one_year_matches_ppigrf():
    # Reference: ppigrf at the epoch and one year later, both inside one 5-year interval
    rng = np.random.default_rng(7)
    n = 60
    r_km, colat, lon, r_ecef = random_leo_points(rng, n)
    nodes = rng.choice(np.arange(2000, 2030, 5), n)
    jds = np.array([jd_of(dt.datetime(int(y), 1, 1)) for y in nodes]) + rng.uniform(0.0, 4 * 365.0, n)
    one_year_s = 365.25 * 86400.0
    b0 = np.empty((n, 3))
    b1 = np.empty((n, 3))
    for j in range(n):
        gmst0 = frames.gmst_rad(jds[j])
        for t_s, out in ((0.0, b0), (one_year_s, b1)):
            rot = rot_eci_to_ecef(gmst0 + OMEGA_EARTH_RAD_S * t_s)
            # the same Earth-fixed point at both times, through the public shell
            b_eci = magnetic.field_eci_T(t_s, rot.T @ r_ecef[j], model="igrf", epoch_jd=jds[j])
            out[j] = rot @ b_eci
    dates0 = [date_of(jd) for jd in jds]
    dates1 = [d + dt.timedelta(seconds=one_year_s) for d in dates0]
    ref0 = np.array(ppigrf_diag(r_km, colat, lon, dates0))
    ref1 = np.array(ppigrf_diag(r_km, colat, lon, dates1))
    ours0 = np.array(spherical_components_nT(b0, colat, lon))
    ours1 = np.array(spherical_components_nT(b1, colat, lon))
    assert np.sqrt(np.mean((ref1 - ref0) ** 2)) > 10.0      # the change is large enough to test
    assert np.max(np.abs((ours1 - ours0) - (ref1 - ref0))) < 1.0
    assert np.max(np.abs(ours1 - ref1)) < 1.0


def test_centred_dipole_matches_analytic_dipole():
    # Reference: B = (mu0/4pi)(3 (m.u) u - m)/r^3, m = (4 pi a^3/mu0)(g11, h11, g10): the degree-1
    # potential a^3 (G.r)/r^3, G = (g11, h11, g10), equals the dipole potential mu0 (m.r)/(4 pi r^3)
    date = dt.datetime(2020, 1, 1)
    g, h = ppigrf_gauss_nT(date)
    k = (A_KM * 1e3) ** 3 * 1e-9 * np.array([g[(1, 1)], h[(1, 1)], g[(1, 0)]])
    m_Am2 = k / MU0_4PI
    assert 7.6e22 < np.linalg.norm(m_Am2) < 7.8e22 and m_Am2[2] < 0.0     # Earth's moment, pointing south
    rng = np.random.default_rng(3)
    _, _, _, r_ecef = random_leo_points(rng, 50)
    block = magnetic.field_block("dipole", jd_of(date))
    b = kernel_field_ecef_T(block, r_ecef, t_s=3.0e7, theta=1.1)   # frozen: t_s must not matter
    ref = MU0_4PI * dipole_field_T(m_Am2, r_ecef)
    assert np.max(np.linalg.norm(b - ref, axis=1)) < 1e-15


def fraser_smith_centre_m(g, h):
    """Eccentric-dipole centre, Fraser-Smith (1987) as restated by Koochak & Fraser-Smith (2017)."""
    g10, g11, h11 = g[(1, 0)], g[(1, 1)], h[(1, 1)]
    g20, g21, h21, g22, h22 = g[(2, 0)], g[(2, 1)], h[(2, 1)], g[(2, 2)], h[(2, 2)]
    b0 = g10 ** 2 + g11 ** 2 + h11 ** 2
    l0 = 2 * g10 * g20 + np.sqrt(3) * (g11 * g21 + h11 * h21)
    l1 = -g11 * g20 + np.sqrt(3) * (g10 * g21 + g11 * g22 + h11 * h22)
    l2 = -h11 * g20 + np.sqrt(3) * (g10 * h21 - h11 * g22 + g11 * h22)
    e = (l0 * g10 + l1 * g11 + l2 * h11) / (4 * b0)
    return A_KM * 1e3 * np.array([l1 - g11 * e, l2 - h11 * e, l0 - g10 * e]) / (3 * b0)


def test_eccentric_dipole_matches_displaced_dipole_formula():
    # Reference: analytic dipole field about the Fraser-Smith centre, coefficients from ppigrf
    date = dt.datetime(2015, 1, 1)
    g, h = ppigrf_gauss_nT(date)
    centre = fraser_smith_centre_m(g, h)
    # the centre lies some 500-600 km from the Earth's centre, under the western Pacific
    # (Fraser-Smith 1987; Koochak & Fraser-Smith 2017)
    dist_km = np.linalg.norm(centre) / 1e3
    lat = np.degrees(np.arcsin(centre[2] / np.linalg.norm(centre)))
    lon = np.degrees(np.arctan2(centre[1], centre[0]))
    assert 500.0 < dist_km < 650.0 and 15.0 < lat < 30.0 and 130.0 < lon < 155.0
    k = (A_KM * 1e3) ** 3 * 1e-9 * np.array([g[(1, 1)], h[(1, 1)], g[(1, 0)]])
    rng = np.random.default_rng(4)
    _, _, _, r_ecef = random_leo_points(rng, 50)
    b = kernel_field_ecef_T(magnetic.field_block("eccentric_dipole", jd_of(date)), r_ecef, theta=2.0)
    ref = dipole_field_T(k, r_ecef - centre)
    assert np.max(np.linalg.norm(b - ref, axis=1)) < 1e-15


def test_eccentric_dipole_is_closer_to_igrf_than_centred_dipole():
    # Reference: the full IGRF (ppigrf) over random LEO points; the offset must pay off
    rng = np.random.default_rng(11)
    r_km, colat, lon, r_ecef = random_leo_points(rng, 300)
    date = dt.datetime(2010, 1, 1)
    ref = np.array(ppigrf.igrf_gc(r_km, colat, lon, date)).reshape(3, -1)

    def rms_nT(model):
        b = kernel_field_ecef_T(magnetic.field_block(model, jd_of(date)), r_ecef)
        return np.sqrt(np.mean(np.sum((np.array(spherical_components_nT(b, colat, lon)) - ref) ** 2, axis=0)))

    rms_dipole, rms_eccentric = rms_nT("dipole"), rms_nT("eccentric_dipole")
    assert rms_eccentric < 0.8 * rms_dipole


def test_shipped_coefficients_are_the_igrf14_release():
    # Reference: IGRF-14 table (IAGA V-MOD, 2024): 2025.0 g10 = -29350.0, g11 = -1410.3,
    # h11 = 4545.5 nT; SV 2025-2030: 12.6, 10.0, -21.5 nT/yr
    times, g, h = magnetic.igrf_coefficients()
    j2025 = int(np.argmin(np.abs(times - jd_of(dt.datetime(2025, 1, 1)))))
    assert (g[j2025, 1], g[j2025, 2], h[j2025, 2]) == (-29350.0, -1410.3, 4545.5)
    block = magnetic.field_block("igrf", times[j2025])
    k = 105
    five_years_s = (times[-1] - times[j2025]) * 86400.0
    sv5 = 1e9 * five_years_s * np.array([block[3 + 2 * k + 1], block[3 + 2 * k + 2], block[3 + 3 * k + 2]])
    assert np.allclose(sv5, 5.0 * np.array([12.6, 10.0, -21.5]), atol=1e-9)
    assert 1e9 * block[3 + 1] == pytest.approx(-29350.0, abs=1e-9)
    text = importlib.resources.files("edt_exudyn").joinpath("data/igrf14coeffs.txt").read_text()
    assert "# IGRF 14" in text and "ppigrf" in text


def test_field_at_the_pole_is_regular():
    # Reference: ppigrf just off the axis (it divides by sin(colatitude), so not on it)
    date = dt.datetime(2005, 1, 1)
    block = magnetic.field_block("igrf", jd_of(date))
    for sign, colat in ((1.0, 1e-5), (-1.0, 180.0 - 1e-5)):
        b = kernel_field_ecef_T(block, np.array([[0.0, 0.0, sign * 7.0e6]]))
        assert np.all(np.isfinite(b))
        ref = np.array(ppigrf.igrf_gc(7000.0, colat, 0.0, date)).ravel()
        ours = np.array(spherical_components_nT(b, np.array([colat]), np.array([0.0]))).ravel()
        assert np.max(np.abs(ours - ref)) < 1.0


def test_shell_broadcasts_and_uses_gmst():
    # Reference: the kernel at theta = gmst_rad(epoch) + omega_E t_s, point by point
    jd = jd_of(dt.datetime(2000, 1, 1))
    rng = np.random.default_rng(9)
    _, _, _, r = random_leo_points(rng, 5)
    t = np.linspace(0.0, 6000.0, 5)
    block = magnetic.field_block("igrf", jd)
    ref = np.array([magnetic_sh.field_eci_T(t[j], r[j], frames.gmst_rad(jd) + OMEGA_EARTH_RAD_S * t[j], block)
                    for j in range(5)])
    assert np.allclose(magnetic.field_eci_T(t, r, epoch_jd=jd), ref, rtol=0, atol=1e-18)
    assert magnetic.field_eci_T(t[2], r[2], epoch_jd=jd).shape == (3,)
    assert magnetic.field_eci_T(0.0, r, epoch_jd=jd).shape == (5, 3)
    b = magnetic.field_eci_T(t, r, model="dipole", epoch_jd=jd, gmst0_rad=0.5)
    ref = np.array([magnetic_sh.field_eci_T(t[j], r[j], 0.5 + OMEGA_EARTH_RAD_S * t[j],
                                            magnetic.field_block("dipole", jd)) for j in range(5)])
    assert np.allclose(b, ref, rtol=0, atol=1e-18)


@pytest.mark.parametrize("kwargs, match", [
    (dict(model="chaos"), "`model` must be one of"),
    (dict(epoch_jd=jd_of(dt.datetime(2031, 1, 1))), "`epoch_jd` .* outside"),
    (dict(epoch_jd=jd_of(dt.datetime(1899, 6, 1))), "`epoch_jd` .* outside"),
    (dict(epoch_jd="tomorrow"), "`epoch_jd` must be a Julian date"),
    (dict(nmax=0), "`nmax` must be an integer"),
    (dict(nmax=14), "`nmax` must be an integer"),
    (dict(nmax=2.5), "`nmax` must be an integer"),
])
def test_field_block_rejects_bad_arguments(kwargs, match):
    args = dict(model="igrf", epoch_jd=2451545.0, nmax=13) | kwargs
    with pytest.raises(ValueError, match=match):
        magnetic.field_block(**args)


@pytest.mark.parametrize("t_s, r, match", [
    (0.0, np.ones(4), r"`r_eci_m` must have shape"),
    (np.zeros(3), np.ones((2, 3)), "do not broadcast"),
    (0.0, np.array([7e6, np.nan, 0.0]), "must be finite"),
    (np.inf, np.array([7e6, 0.0, 0.0]), "must be finite"),
    (0.0, np.zeros(3), "must be non-zero"),
])
def test_field_eci_rejects_bad_arguments(t_s, r, match):
    with pytest.raises(ValueError, match=match):
        magnetic.field_eci_T(t_s, r, epoch_jd=2451545.0)
