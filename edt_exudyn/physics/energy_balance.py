"""The orbital energy of a recorded run and the work done on it, read from its time series
(the campaign's energy checks and the report's energy-balance figure both use these)."""
from __future__ import annotations

import numpy as np

from edt_exudyn import constants as C


def positions_velocities(ts):
    """(r (n, 3), v (n, 3)) in m and m/s from a time series' inertial state columns."""
    r = np.column_stack([ts["x_m"], ts["y_m"], ts["z_m"]])
    v = np.column_stack([ts["vx_m_s"], ts["vy_m_s"], ts["vz_m_s"]])
    return r, v


def zonal_energy(ts):
    """v^2/2 - U with the J2 potential (J/kg): conserved by a zonal gravity field."""
    r, v = positions_velocities(ts)
    rn = np.linalg.norm(r, axis=1)
    U = C.MU_EARTH_M3_S2 / rn * (1 - C.J2_EGM96 * (C.R_EARTH_M / rn) ** 2 * 0.5 * (3 * (r[:, 2] / rn) ** 2 - 1))
    return 0.5 * np.sum(v * v, axis=1) - U


def energy_and_work(ts, mass_kg):
    """(change of v^2/2 - U_J2, work of the Lorentz force per unit mass, F . v / M_s) along a run."""
    _, v = positions_velocities(ts)
    F = np.column_stack([ts["Fx_N"], ts["Fy_N"], ts["Fz_N"]])
    energy = zonal_energy(ts)
    power = np.sum(F * v, axis=1) / mass_kg
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(ts["t_s"]))])
    return energy - energy[0], work, power
