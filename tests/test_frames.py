"""Frames and time kernels against textbook values and exact inverses."""
import math

import numpy as np
import pytest

from edt_exudyn import constants as C
from edt_exudyn.physics.kernels import frames as F


def test_gmst_vallado_example_3_5():
    # Reference: Vallado, Fundamentals of Astrodynamics, Example 3-5:
    # 1992 Aug 20 12:14 UT1 (JD 2448855.0097222) -> GMST = 152.578787886 deg
    assert math.degrees(F.gmst_rad(2448854.5 + (12 + 14 / 60) / 24)) == pytest.approx(152.578787886, abs=2e-5)


def test_gmst_j2000_epoch():
    # Reference: the Astronomical Almanac, GMST at 2000-01-01 0h UT1 = 6h 39m 52.2707s
    assert math.degrees(F.gmst_rad(2451544.5)) == pytest.approx((6 + 39 / 60 + 52.2707 / 3600) * 15, abs=1e-5)


def test_rotation_round_trip_and_sense():
    v = np.array([1.0, 2.0, 3.0])
    th = 0.7
    np.testing.assert_allclose(F.ecef_to_eci(F.eci_to_ecef(v, th), th), v, atol=1e-15)
    # the Earth-fixed x axis points to longitude theta in the inertial frame
    np.testing.assert_allclose(F.ecef_to_eci(np.array([1.0, 0, 0]), th), [math.cos(th), math.sin(th), 0], atol=1e-15)


def test_geodetic_inverts_the_closed_form_forward_map():
    # Reference: the closed-form geodetic -> ECEF map of WGS-84
    rng = np.random.default_rng(1)
    a, f = C.WGS84_A_M, C.WGS84_F
    e2 = f * (2 - f)
    for _ in range(200):
        lat, lon, h = rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1), rng.uniform(100e3, 3000e3)
        n = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
        x = (n + h) * math.cos(lat) * math.cos(lon)
        y = (n + h) * math.cos(lat) * math.sin(lon)
        z = (n * (1 - e2) + h) * math.sin(lat)
        lat2, lon2, h2 = F.geodetic_from_ecef(x, y, z, a, f)
        assert abs(lat2 - lat) < 1e-11 and abs(lon2 - lon) < 1e-12 and abs(h2 - h) < 1e-5


def test_elements_round_trip():
    rng = np.random.default_rng(2)
    mu = C.MU_EARTH_M3_S2
    for _ in range(200):
        el = (rng.uniform(6.7e6, 4e7), rng.uniform(1e-4, 0.9), rng.uniform(0.01, 3.1),
              rng.uniform(0, 6.28), rng.uniform(0, 6.28), rng.uniform(0, 6.28))
        r, v = F.state_from_elements(*el, mu)
        back = F.osculating_elements(r, v, mu)
        assert back[0] == pytest.approx(el[0], rel=1e-11)
        assert back[1] == pytest.approx(el[1], rel=1e-9, abs=1e-12)
        for x, y in zip(back[2:], el[2:]):
            assert abs((x - y + math.pi) % (2 * math.pi) - math.pi) < 1e-8
    # energy and vis-viva: |v|^2 = mu (2/r - 1/a)
    r, v = F.state_from_elements(7e6, 0.1, 0.5, 0.1, 0.2, 0.3, mu)
    assert np.dot(v, v) == pytest.approx(mu * (2 / np.linalg.norm(r) - 1 / 7e6), rel=1e-13)


def test_equatorial_circular_conventions():
    # RAAN = argp = 0 on an equatorial circular orbit; the true anomaly carries the true longitude
    r, v = F.state_from_elements(7e6, 0.0, 0.0, 0.0, 0.0, 1.0, C.MU_EARTH_M3_S2)
    a, e, i, raan, argp, ta = F.osculating_elements(r, v, C.MU_EARTH_M3_S2)
    assert raan == 0.0 and argp == 0.0 and ta == pytest.approx(1.0, abs=1e-9)
