"""From sampled states to named columns with SI units (the time-series contract).

``record`` is the one place that decides which columns a run has. Every column name
carries its unit (``t_s``, ``vx_m_s``, ``rho_kg_m3``); angles leave the package in
degrees, as ``_deg`` says. Columns are computed for all output rows at once
from the states, with the same kernels the right-hand side uses.
"""
from __future__ import annotations

import math

import numpy as np

from . import constants as C
from .kernels.frames import geodetic_from_ecef, osculating_elements
from .kernels.jit import njit

ENVIRONMENT_COLUMNS = ("Bx_T", "By_T", "Bz_T", "ne_m3", "rho_kg_m3", "Em_V_m")
TETHER_COLUMNS = ("Lstar_m", "xi_t", "phi_c", "i_av", "I_C_A", "Fx_N", "Fy_N", "Fz_N",
                  "R_ohm", "W_e_W", "P_harvest_W", "P_lorentz_W", "law_feasible")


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


def environment_columns(t_s, y, u_rows, blocks, tether_on: bool, tables=None) -> dict:
    """B (inertial), N0, rho, E_m along ``u_rows`` (n, 3) and, with a tether, its electrical state
    and Lorentz force (a straight tether along u_t). ``tables`` (environment.DensityTables, the
    run context's): the windows of the tables that grow with the run, at each row; None: every
    row from ``blocks`` as they are."""
    from .kernels.forces import sample_environment

    t_s = np.ascontiguousarray(t_s, dtype=np.float64)
    y = np.ascontiguousarray(y[:, 0:6], dtype=np.float64)
    out = np.full((t_s.size, len(ENVIRONMENT_COLUMNS) + len(TETHER_COLUMNS)), np.nan)
    u_rows = np.ascontiguousarray(u_rows, dtype=np.float64)
    windows = [(slice(0, t_s.size), blocks)] if tables is None else tables.windows(t_s, blocks)
    for rows, window in windows:
        sample_environment(t_s[rows], y[rows], u_rows[rows], window, tether_on, out[rows])
    names = ENVIRONMENT_COLUMNS + (TETHER_COLUMNS if tether_on else ())
    cols = {n: out[:, j].copy() for j, n in enumerate(names)}
    if tables is not None:
        cols.update(tables.direct_columns(t_s, y, blocks))
    return cols


# the straight-tether columns that scale with the libration control's current factor, linearly and
# quadratically (the flexible path's kernels/tether_forces.scale_current, the same on every model)
LINEAR_IN_CURRENT = ("i_av", "I_C_A", "Fx_N", "Fy_N", "Fz_N", "P_lorentz_W", "W_e_W")
QUADRATIC_IN_CURRENT = ("P_harvest_W",)


def controlled_current(env: dict, factor) -> dict:
    """The straight-tether columns of ``env`` with the current the libration control delivers:
    the current law's profile scaled by ``factor`` (the model's current_on column), as the
    right-hand side applies it (kernels/attitude_rigid_bar.evaluate)."""
    out = dict(env)
    for name in LINEAR_IN_CURRENT:
        if name in out:
            out[name] = out[name] * factor
    for name in QUADRATIC_IN_CURRENT:
        if name in out:
            out[name] = out[name] * (factor * factor)
    return out


def _merge(into: dict, new: dict, source: str):
    clash = sorted(set(into) & set(new))
    if clash:
        raise RuntimeError(f"columns {clash} produced twice ({source}): each column has one producer")
    into.update(new)


def record(ctx, traj) -> dict:
    """Every time-series column of a run (``ctx``: its context.RunContext), each from one
    producer: the orbit (all runs), the environment along the attitude model's tether direction
    (when the case needs it; the straight-tether electrical columns unless the model computes its
    own), then the model's own columns."""
    from .kernels.layout import BLK_FORCE, FORCE_GMST0

    case, model, blocks = ctx.case, ctx.model, ctx.blocks
    cols = orbit_columns(traj.t_s, traj.y[:, 0:6], blocks[BLK_FORCE][FORCE_GMST0])
    own = model.columns(traj, case, blocks)
    if case.needs_environment:
        env = environment_columns(traj.t_s, traj.y, model.tether_directions(traj, case), blocks,
                                  case.tether.enabled and not model.electrical_columns, ctx.tables)
        if model.electrical_columns:
            env = {k: env[k] for k in ENVIRONMENT_COLUMNS if k != "Em_V_m"}
        elif "current_on" in own:        # I_C_A and the rest: the delivered current, control included
            env = controlled_current(env, own["current_on"])
        _merge(cols, env, "environment")
    _merge(cols, own, "attitude model")
    return cols
