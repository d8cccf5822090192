"""Frame and time kernels: GMST, ECI <-> ECEF rotation, WGS-84 geodetic coordinates,
osculating Keplerian elements.

The inertial frame has J2000 axes; precession and nutation (< 0.02 deg over the benchmark
spans) are neglected, and the Earth turns about the inertial z axis. GMST follows IAU-82
(Aoki et al. 1982) at the epoch, then advances at omega_E (Table 1), the same rate the
co-rotating plasma and atmosphere use, with UTC taken for UT1.
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.jit import njit

TWO_PI = 2.0 * math.pi


@njit
def gmst_rad(jd_ut1):
    """Greenwich mean sidereal time (rad) at Julian date ``jd_ut1`` (IAU-82)."""
    t = (jd_ut1 - 2451545.0) / 36525.0
    gmst_s = 67310.54841 + (876600.0 * 3600.0 + 8640184.812866) * t + 0.093104 * t * t - 6.2e-6 * t * t * t
    return (gmst_s % 86400.0) / 86400.0 * TWO_PI


@njit
def earth_angle_rad(t_s, gmst0_rad, omega_rad_s):
    """Earth rotation angle ``t_s`` seconds after the epoch whose GMST is ``gmst0_rad``."""
    return gmst0_rad + omega_rad_s * t_s


@njit
def eci_to_ecef(vec, theta):
    """Rotate an inertial vector (3,) into the Earth-fixed frame at Earth angle ``theta`` (rad)."""
    c = math.cos(theta)
    s = math.sin(theta)
    out = np.empty(3)
    out[0] = c * vec[0] + s * vec[1]
    out[1] = -s * vec[0] + c * vec[1]
    out[2] = vec[2]
    return out


@njit
def ecef_to_eci(vec, theta):
    """Rotate an Earth-fixed vector (3,) into the inertial frame at Earth angle ``theta`` (rad)."""
    c = math.cos(theta)
    s = math.sin(theta)
    out = np.empty(3)
    out[0] = c * vec[0] - s * vec[1]
    out[1] = s * vec[0] + c * vec[1]
    out[2] = vec[2]
    return out


@njit
def geodetic_from_ecef(x, y, z, a_m, f):
    """WGS-84 geodetic latitude (rad), longitude (rad) and height (m) of an ECEF point (m).

    Bowring's method through the parametric latitude; two passes are exact to round-off
    from the surface to beyond GEO (tested against the closed-form forward map), and the
    height formula has no division by cos(lat), so the poles are regular.
    """
    e2 = f * (2.0 - f)
    b = a_m * (1.0 - f)
    ep2 = e2 / (1.0 - e2)
    lon = math.atan2(y, x)
    p = math.sqrt(x * x + y * y)
    beta = math.atan2(z, (1.0 - f) * p)
    lat = 0.0
    for _ in range(2):
        sb = math.sin(beta)
        cb = math.cos(beta)
        lat = math.atan2(z + ep2 * b * sb * sb * sb, p - e2 * a_m * cb * cb * cb)
        beta = math.atan2((1.0 - f) * math.sin(lat), math.cos(lat))
    sl = math.sin(lat)
    h = p * math.cos(lat) + z * sl - a_m * math.sqrt(1.0 - e2 * sl * sl)
    return lat, lon, h


@njit
def osculating_elements(r, v, mu):
    """Osculating elements of an inertial state: (a m, e, i, raan, argp, true anomaly), angles in rad.

    Conventions for the degenerate cases the benchmark hits (circular and equatorial orbits):
    RAAN = 0 when the orbit is equatorial, and the argument of perigee is 0 when it is
    circular, so the true anomaly then carries the argument of latitude or true longitude.
    """
    rn = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    hx = r[1] * v[2] - r[2] * v[1]
    hy = r[2] * v[0] - r[0] * v[2]
    hz = r[0] * v[1] - r[1] * v[0]
    hn = math.sqrt(hx * hx + hy * hy + hz * hz)
    rv = r[0] * v[0] + r[1] * v[1] + r[2] * v[2]
    ex = ((v2 - mu / rn) * r[0] - rv * v[0]) / mu
    ey = ((v2 - mu / rn) * r[1] - rv * v[1]) / mu
    ez = ((v2 - mu / rn) * r[2] - rv * v[2]) / mu
    e = math.sqrt(ex * ex + ey * ey + ez * ez)
    a = 1.0 / (2.0 / rn - v2 / mu)
    inc = math.acos(min(1.0, max(-1.0, hz / hn)))
    nx = -hy
    ny = hx
    nn = math.sqrt(nx * nx + ny * ny)
    eps = 1e-11
    if nn > eps * hn:
        raan = math.atan2(ny, nx)
        # unit vectors of the node line and of its normal in the orbit plane
        ux = nx / nn
        uy = ny / nn
        wx = (hy * 0.0 - hz * uy) / hn
        wy = (hz * ux - hx * 0.0) / hn
        wz = (hx * uy - hy * ux) / hn
        arg_lat = math.atan2(r[0] * wx + r[1] * wy + r[2] * wz, r[0] * ux + r[1] * uy)
        if e > eps:
            argp = math.atan2(ex * wx + ey * wy + ez * wz, ex * ux + ey * uy)
        else:
            argp = 0.0
        ta = arg_lat - argp
    else:
        raan = 0.0
        sgn = 1.0 if hz >= 0.0 else -1.0
        lon_r = math.atan2(sgn * r[1], r[0])
        if e > eps:
            argp = math.atan2(sgn * ey, ex)
        else:
            argp = 0.0
        ta = lon_r - argp
    raan = raan % TWO_PI
    argp = argp % TWO_PI
    ta = ta % TWO_PI
    return a, e, inc, raan, argp, ta


@njit
def state_from_elements(a, e, inc, raan, argp, ta, mu):
    """Inertial position (m) and velocity (m/s) from Keplerian elements (angles in rad)."""
    p = a * (1.0 - e * e)
    rn = p / (1.0 + e * math.cos(ta))
    rp = np.array([rn * math.cos(ta), rn * math.sin(ta), 0.0])
    vp = np.array([-math.sqrt(mu / p) * math.sin(ta), math.sqrt(mu / p) * (e + math.cos(ta)), 0.0])
    cO, sO = math.cos(raan), math.sin(raan)
    ci, si = math.cos(inc), math.sin(inc)
    cw, sw = math.cos(argp), math.sin(argp)
    m = np.array([
        [cO * cw - sO * sw * ci, -cO * sw - sO * cw * ci, sO * si],
        [sO * cw + cO * sw * ci, -sO * sw + cO * cw * ci, -cO * si],
        [sw * si, cw * si, ci],
    ])
    return m @ rp, m @ vp
