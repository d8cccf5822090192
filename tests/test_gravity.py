"""Tests of edt_exudyn.physics.gravity and physics/kernels/gravity_sh.py."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import lpmv

from edt_exudyn import constants
from edt_exudyn.physics import gravity
from edt_exudyn.physics.kernels import frames
from edt_exudyn.physics.kernels.gravity_sh import gravity_accel_ecef, gravity_accel_eci, gravity_potential

MU = constants.MU_EARTH_M3_S2
R_E = constants.R_EARTH_M


def random_points(n, seed):
    """Points from LEO (300 km altitude) to GEO radius, uniform on the sphere (m)."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(R_E + 3.0e5, 4.2164e7, n)
    lat = np.arcsin(rng.uniform(-1.0, 1.0, n))
    lon = rng.uniform(-np.pi, np.pi, n)
    return r[:, None] * np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=1)


def fd_gradient(potential, p):
    """Fourth-order central differences of a scalar potential (step 1e-5 |p|)."""
    h = 1e-5 * np.linalg.norm(p)
    g = np.empty(3)
    for i, e in enumerate(np.eye(3) * h):
        g[i] = (8.0 * (potential(p + e) - potential(p - e)) - (potential(p + 2 * e) - potential(p - 2 * e))) / (12 * h)
    return g


# --- acceleration against the potential ------------------------------------------------------

@pytest.mark.parametrize("degree, npoints", [(4, 20), (20, 20), (120, 4)])
def test_acceleration_is_gradient_of_potential(degree, npoints):
    # Reference: finite differences of gravity_potential (the potential is summed directly, the
    # acceleration through the V-W derivative recursion, so they share only the V, W values).
    block = gravity.gravity_block("harmonics", degree, degree)
    perturbation = block.copy()
    perturbation[5] = 0.0            # C_00 = 0: the non-central part alone, a far stricter test
    for p in random_points(npoints, seed=degree):
        a = gravity_accel_ecef(p, block)
        assert_allclose(a, fd_gradient(lambda q: gravity_potential(q, block), p),
                        rtol=0, atol=1e-8 * np.linalg.norm(a))
        ap = gravity_accel_ecef(p, perturbation)
        assert_allclose(ap, fd_gradient(lambda q: gravity_potential(q, perturbation), p),
                        rtol=0, atol=1e-8 * np.linalg.norm(ap))


def reference_potential(p, C, S, nmax):
    """Slow spherical-harmonic potential (m^2/s^2): scipy's unnormalised Legendre functions.

    scipy.special.lpmv carries the Condon-Shortley phase (-1)^m, which geodesy omits;
    N_nm = sqrt((2 - delta_m0)(2n + 1)(n - m)!/(n + m)!), the geodetic full normalisation.
    """
    r = np.linalg.norm(p)
    sin_lat = p[2] / r
    lon = math.atan2(p[1], p[0])
    u = 0.0
    for n in range(nmax + 1):
        for m in range(n + 1):
            norm = math.sqrt((2 - (m == 0)) * (2 * n + 1) * math.factorial(n - m) / math.factorial(n + m))
            pbar = norm * (-1) ** m * lpmv(m, n, sin_lat)
            u += (R_E / r) ** n * pbar * (C[n, m] * math.cos(m * lon) + S[n, m] * math.sin(m * lon))
    return MU / r * u


def test_potential_matches_slow_legendre_reference():
    # Reference: reference_potential above (closed-form Legendre functions, no recursion).
    block = gravity.gravity_block("harmonics", 8, 8)
    C, S = gravity.egm2008_coefficients()
    for p in random_points(10, seed=8):
        u_ref = reference_potential(p, C, S, 8)
        assert_allclose(gravity_potential(p, block), u_ref, rtol=1e-12)
        # and the acceleration against the gradient of that independent potential
        a = gravity_accel_ecef(p, block)
        assert_allclose(a, fd_gradient(lambda q: reference_potential(q, C, S, 8), p),
                        rtol=0, atol=1e-8 * np.linalg.norm(a))


# --- special fields -----------------------------------------------------------------------------

def test_kepler_is_point_mass():
    # Reference: Newton, a = -mu r / |r|^3.
    block = gravity.gravity_block("kepler")
    only_c00 = gravity.gravity_block("harmonics", 4, 4, keep=[])
    for p in random_points(10, seed=1):
        exact = -MU * p / np.linalg.norm(p) ** 3
        assert_allclose(gravity_accel_eci(p, 0.7, block), exact, rtol=1e-15, atol=0)
        # through the recursion and the rotation to ECEF and back: rounding relative to |a|
        assert_allclose(gravity_accel_eci(p, 0.7, only_c00), exact, rtol=0, atol=1e-14 * np.linalg.norm(exact))
        assert gravity_potential(p, block) == pytest.approx(MU / np.linalg.norm(p), rel=1e-15)


def test_c20_only_field_matches_analytic_j2():
    # Reference: the closed-form J2 acceleration (Curtis, Orbital Mechanics for Engineering Students, eq. 12.30) with J2 = -sqrt(5) C_20.
    c20 = gravity.egm2008_coefficients()[0][2, 0]
    zonal = gravity.gravity_block("harmonics", 4, 4, keep=[(2, 0)])
    j2 = gravity.gravity_block("j2", j2=-math.sqrt(5.0) * c20)
    rng = np.random.default_rng(2)
    for p in random_points(20, seed=2):
        theta = rng.uniform(0.0, 2 * np.pi)
        a = gravity_accel_eci(p, theta, j2)
        assert_allclose(gravity_accel_eci(p, theta, zonal), a, rtol=0, atol=1e-12 * np.linalg.norm(a))
        assert_allclose(gravity_potential(p, zonal), gravity_potential(p, j2), rtol=1e-12)


def test_j2_uses_egm96_value_and_equatorial_surface_gravity():
    # Reference: WGS-84 normal gravity at the equator, 9.7803253359 m/s^2, plus the centrifugal
    # omega^2 a = 0.0339 m/s^2 removed from it: gravitation 9.8142 m/s^2 (J4 and the rest < 1e-4).
    block = gravity.gravity_block("j2")
    assert -math.sqrt(5.0) * block[5 + 3] == pytest.approx(constants.J2_EGM96, rel=1e-15)
    a = gravity_accel_eci(np.array([constants.WGS84_A_M, 0.0, 0.0]), 0.0, block)
    gravitation = 9.7803253359 + constants.OMEGA_EARTH_RAD_S ** 2 * constants.WGS84_A_M
    assert np.linalg.norm(a) == pytest.approx(gravitation, rel=1e-4)


@pytest.mark.parametrize("block", [
    gravity.gravity_block("j2"),
    gravity.gravity_block("harmonics", 20, 20, keep=[(n, 0) for n in range(2, 21)]),
], ids=["j2", "zonal20"])
def test_zonal_fields_do_not_depend_on_earth_angle(block):
    # Reference: symmetry; a zonal field is invariant under rotation about the z axis.
    for p in random_points(5, seed=3):
        a0 = gravity_accel_eci(p, 0.0, block)
        for theta in (0.3, 2.0, -4.5):
            assert_allclose(gravity_accel_eci(p, theta, block), a0, rtol=0, atol=1e-14 * np.linalg.norm(a0))


def test_eci_acceleration_uses_the_frames_rotation():
    # Reference: frames.eci_to_ecef / ecef_to_eci around the Earth-fixed acceleration.
    block = gravity.gravity_block("harmonics", 20, 20)
    for p, theta in zip(random_points(5, seed=4), (0.1, 1.0, 2.5, 4.0, 6.0)):
        expected = frames.ecef_to_eci(gravity_accel_ecef(frames.eci_to_ecef(p, theta), block), theta)
        a = gravity_accel_eci(p, theta, block)
        assert_allclose(a, expected, rtol=0, atol=1e-14 * np.linalg.norm(a))


# --- data invariants ---------------------------------------------------------------------------

def test_egm2008_data_invariants():
    # Reference: the NGA EGM2008 coefficient file (EGM2008_to2190_TideFree) prints
    # C_20 = -0.484165143790815D-03; degree 1 vanishes (origin at the centre of mass).
    C, S = gravity.egm2008_coefficients()
    assert C.shape == S.shape == (121, 121)
    assert C[0, 0] == 1.0
    assert np.all(C[1] == 0.0) and np.all(S[1] == 0.0)
    assert np.all(S[:, 0] == 0.0)
    assert np.all(np.triu(C, 1) == 0.0) and np.all(np.triu(S, 1) == 0.0)
    assert -math.sqrt(5.0) * C[2, 0] == pytest.approx(math.sqrt(5.0) * 0.484165143790815e-3, rel=1e-9)
    assert -math.sqrt(5.0) * C[2, 0] == pytest.approx(constants.J2_EGM96, rel=1e-6)
    assert gravity.egm2008_coefficients() is gravity.egm2008_coefficients()      # loaded once


def test_block_layout():
    block = gravity.gravity_block("harmonics", 6, 3)
    assert block.dtype == np.float64 and block.ndim == 1
    assert list(block[:5]) == [2.0, MU, R_E, 6.0, 3.0]
    C, S = gravity.egm2008_coefficients()
    assert block[5 + 4 * 5 // 2 + 2] == C[4, 2]                  # entry (n, m) at n(n+1)/2 + m
    assert block[5 + 28 + 5 * 6 // 2 + 4] == 0.0 != S[5, 4]       # order 4 > 3 zeroed
    assert list(gravity.gravity_block("kepler")[:5]) == [0.0, MU, R_E, 0.0, 0.0]
    assert list(gravity.gravity_block("j2")[:5]) == [1.0, MU, R_E, 2.0, 0.0]


# --- the vectorised shell ----------------------------------------------------------------------

def test_acceleration_eci_shapes_and_broadcast():
    block = gravity.gravity_block("harmonics", 4, 4)
    pts = random_points(6, seed=5)
    thetas = np.linspace(0.0, 3.0, 6)
    a = gravity.acceleration_eci(pts, thetas, block)
    assert a.shape == (6, 3)
    for i in range(6):
        assert_allclose(a[i], gravity_accel_eci(pts[i], thetas[i], block), rtol=1e-15)
    assert_allclose(gravity.acceleration_eci(pts, 0.5, block)[2], gravity_accel_eci(pts[2], 0.5, block), rtol=1e-15)
    assert gravity.acceleration_eci(list(pts[0]), 0.5, block).shape == (3,)


# --- errors ------------------------------------------------------------------------------------

@pytest.mark.parametrize("args, kwargs, match", [
    (("egm96",), {}, "`model` must be one of"),
    (("harmonics", 1, 0), {}, r"`degree` must be in \[2, 120\], got 1"),
    (("harmonics", 121, 0), {}, r"`degree` must be in \[2, 120\], got 121"),
    (("harmonics", 4, 5), {}, r"`order` must be in \[0, degree=4\], got 5"),
    (("harmonics", 4, -1), {}, r"`order` must be in \[0, degree=4\], got -1"),
    (("harmonics", 4.0, 4), {}, "`degree` must be an integer"),
    (("harmonics", 4, True), {}, "`order` must be an integer"),
    (("harmonics", 4, 2), {"keep": [(3, 3)]}, r"`keep` entry \(3, 3\) is outside the field"),
    (("harmonics", 4, 4), {"keep": [(2, 0.5)]}, "`keep` must be an integer"),
    (("harmonics", 4, 4), {"j2": 1e-3}, "`j2` applies only to model 'j2'"),
    (("kepler", 4, 4), {}, "apply only to model 'harmonics'"),
    (("j2",), {"keep": [(2, 0)]}, "apply only to model 'harmonics'"),
    (("kepler",), {"j2": 1e-3}, "`j2` applies only to model 'j2'"),
    (("j2",), {"j2": float("nan")}, "`j2` must be finite"),
])
def test_gravity_block_errors(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gravity.gravity_block(*args, **kwargs)


def test_acceleration_eci_errors():
    block = gravity.gravity_block("j2")
    with pytest.raises(ValueError, match=r"`r_eci_m` must have shape \(3,\) or \(N, 3\), got \(2,\)"):
        gravity.acceleration_eci([1.0, 2.0], 0.0, block)
    with pytest.raises(ValueError, match="must be finite"):
        gravity.acceleration_eci([7e6, 0.0, np.nan], 0.0, block)
    with pytest.raises(ValueError, match="must not contain the origin"):
        gravity.acceleration_eci([0.0, 0.0, 0.0], 0.0, block)
    with pytest.raises(ValueError, match="its header"):
        gravity.acceleration_eci([7e6, 0.0, 0.0], 0.0, block[:-1])
    with pytest.raises(ValueError, match="1-D array from gravity_block"):
        gravity.acceleration_eci([7e6, 0.0, 0.0], 0.0, block[:3])
