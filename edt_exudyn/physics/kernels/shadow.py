"""Sun direction and the Earth's shadow (docs/electrical.md, "Earth shadow").

Sun: the low-precision solar coordinates of Montenbruck & Gill, Satellite Orbits (2000),
Sec. 3.3.2 (mean anomaly, ecliptic longitude with the equation of centre, distance), rotated
to equatorial axes by the obliquity of J2000; precession is neglected, as for the rest of
the package's J2000 axes (about 0.01 deg of the Sun's direction per year from 2000: far
below the shadow's penumbra width of 0.27 deg seen from LEO).

Shadow function nu (1 sunlit, 0 umbra):
- cylindrical: nu = 0 behind the Earth inside the cylinder of radius R_e along the Sun
  direction, 1 elsewhere;
- conical: Montenbruck & Gill Sec. 3.4.2, the overlap of the apparent discs of the Sun
  (radius a) and the Earth (radius b) at angular separation c, nu = 1 - A/(pi a^2).
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.jit import njit

SHADOW_NONE = 0
SHADOW_CYLINDRICAL = 1
SHADOW_CONICAL = 2

AU_M = 149597870700.0
SUN_RADIUS_M = 6.957e8           # IAU 2015 nominal solar radius
EARTH_RADIUS_M = 6378.136303e3   # the package's R_e (constants.R_EARTH_M)
_OBLIQUITY_J2000 = math.radians(23.43929111)


@njit
def sun_position_m(jd):
    """Geocentric position of the Sun (m) in J2000 equatorial axes at Julian date jd (TT ~ UT)."""
    T = (jd - 2451545.0) / 36525.0
    M = math.radians(357.5256 + 35999.049 * T)
    lam = math.radians(282.9400) + M + math.radians((6892.0 * math.sin(M) + 72.0 * math.sin(2.0 * M)) / 3600.0)
    dist = (149.619e9 - 2.499e9 * math.cos(M) - 0.021e9 * math.cos(2.0 * M))
    ce = math.cos(_OBLIQUITY_J2000)
    se = math.sin(_OBLIQUITY_J2000)
    return np.array([dist * math.cos(lam), dist * math.sin(lam) * ce, dist * math.sin(lam) * se])


@njit
def sunlit_fraction(r, sun, model):
    """Shadow function nu in [0, 1] at inertial position r (m) with the Sun at ``sun`` (m)."""
    if model == SHADOW_NONE:
        return 1.0
    rn = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    if model == SHADOW_CYLINDRICAL:
        sn = math.sqrt(sun[0] * sun[0] + sun[1] * sun[1] + sun[2] * sun[2])
        proj = (r[0] * sun[0] + r[1] * sun[1] + r[2] * sun[2]) / sn
        if proj >= 0.0:
            return 1.0
        perp2 = rn * rn - proj * proj
        return 0.0 if perp2 < EARTH_RADIUS_M * EARTH_RADIUS_M else 1.0
    d = sun - r
    dn = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    a = math.asin(min(1.0, SUN_RADIUS_M / dn))
    b = math.asin(min(1.0, EARTH_RADIUS_M / rn))
    cosc = -(r[0] * d[0] + r[1] * d[1] + r[2] * d[2]) / (rn * dn)
    c = math.acos(max(-1.0, min(1.0, cosc)))
    if c >= a + b:
        return 1.0
    if c < b - a:
        return 0.0
    if c < a - b:                        # Earth's disc inside the Sun's (not from LEO)
        return 1.0 - (b * b) / (a * a)
    x = (c * c + a * a - b * b) / (2.0 * c)
    y = math.sqrt(max(a * a - x * x, 0.0))
    area = a * a * math.acos(max(-1.0, min(1.0, x / a))) + b * b * math.acos(max(-1.0, min(1.0, (c - x) / b))) - c * y
    return 1.0 - area / (math.pi * a * a)


@njit
def sunlit_fraction_at(jd, r, model):
    """Shadow function at Julian date jd and inertial position r (m)."""
    if model == SHADOW_NONE:
        return 1.0
    return sunlit_fraction(r, sun_position_m(jd), model)
