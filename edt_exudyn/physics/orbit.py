"""The centre of mass's initial orbit state, shared by every attitude model (attitude.py and
the case-side modules it registers, such as rigid_bar.py, which sit below the registry), and the
orbit columns of sampled states (recorder.py and environment.py)."""
from __future__ import annotations

import math

import numpy as np

from edt_exudyn import constants as C
from edt_exudyn.physics.kernels.frames import geodetic_from_ecef, osculating_elements, state_from_elements
from edt_exudyn.physics.kernels.jit import njit


def orbit_state(case) -> np.ndarray:
    """The centre of mass's initial inertial [r, v] from the case's orbital elements."""
    o = case.orbit
    r, v = state_from_elements(o.semi_major_axis_m, o.eccentricity, o.inclination_rad, o.raan_rad, o.argp_rad,
                               o.ta_rad, C.MU_EARTH_M3_S2)
    return np.concatenate([r, v])


@njit
def _orbit_rows(t_s, y, mu, gmst0, omega, a_wgs, f_wgs, out):
    for k in range(t_s.size):
        el = osculating_elements(y[k, 0:3], y[k, 3:6], mu)
        out[k, 0] = el[0]
        out[k, 1] = el[1]
        for j in range(2, 6):
            out[k, j] = math.degrees(el[j])
        theta = gmst0 + omega * t_s[k]
        c, s = math.cos(theta), math.sin(theta)
        xe = c * y[k, 0] + s * y[k, 1]
        ye = -s * y[k, 0] + c * y[k, 1]
        lat, lon, h = geodetic_from_ecef(xe, ye, y[k, 2], a_wgs, f_wgs)
        out[k, 6] = h
        out[k, 7] = math.degrees(lat)
        out[k, 8] = math.degrees(lon)


def orbit_columns(t_s, y, gmst0_rad) -> dict:
    """Inertial state, osculating elements and geodetic position for every row."""
    t_s = np.ascontiguousarray(t_s, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    derived = np.empty((t_s.size, 9))
    _orbit_rows(t_s, y, C.MU_EARTH_M3_S2, gmst0_rad, C.OMEGA_EARTH_RAD_S, C.WGS84_A_M, C.WGS84_F, derived)
    cols = {"t_s": t_s}
    for j, name in enumerate(("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s")):
        cols[name] = y[:, j].copy()
    for j, name in enumerate(("a_m", "e", "inc_deg", "raan_deg", "argp_deg", "ta_deg", "alt_m", "lat_deg", "lon_deg")):
        cols[name] = derived[:, j].copy()
    return cols
