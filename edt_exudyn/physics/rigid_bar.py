"""The case side of the compiled rigid-bar and spinning attitudes (edt_exudyn/engine/attitude.py
registers them; the kernels are physics/kernels/attitude_rigid_bar.py and physics/kernels/attitude_spinning.py,
whose docstrings hold the equations).

Mass model of the rigid bar: the mother satellite at the emitter end (s = 0), the tether's mass
rho A L spread uniformly over s in [0, L], the end mass ``tether.end_mass_kg`` at the far tip
(s = L); ``satellite.mass_kg`` is the whole system, as on the flexible path (physics/tether/model.py), so
the mother has M_s - m_tether - m_end. L is the whole conductor (bare plus insulated).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from edt_exudyn.physics.kernels import attitude_rigid_bar as KB
from edt_exudyn.physics.kernels import attitude_spinning as KS
from edt_exudyn.physics.kernels import layout as L
from edt_exudyn.physics.kernels.oml import oml_fast
from edt_exudyn.physics.orbit import orbit_state

GG_STEP_M = 100.0          # central-difference step of the gravity gradient (relative error (step/r)^2 ~ 2e-10)
# the rigid bar's attitude state is (theta, phi, p, q) times this length, so atol bounds the
# libration's local error at atol / STATE_SCALE_M (1e-5 rad at PER1's 1e-3). Shorter than the
# tether (atol at the far tip): fewer steps for a deorbit time that does not move
# (docs/performance.md, "The rigid bar's state scale").
STATE_SCALE_M = 100.0
CENTROID_RTOL = 1e-8       # OML solver tolerance of the centroid table
CENTROID_LN_EM = (math.log(1e-4), math.log(1.0), 41)      # |E_m| from 0.1 V/km to 1 V/m
CENTROID_LN_N0 = (math.log(1e8), math.log(1e13), 51)      # N0 from 1e8 to 1e13 m^-3
SPIN_AVERAGE_POINTS = 36   # spin average: every 10 deg of the turn
TUMBLE_TOLERANCE = 1e-6    # d . e_r below this at a row: the bar reached the horizontal


def mass_properties(case) -> tuple[float, float, float]:
    """(mother mass kg, distance of the centre of mass from the emitter m, transverse moment of
    inertia about the centre of mass kg m^2) of the rigid bar (module docstring)."""
    length = case.tether_total_length_m
    m_tether = case.tether.density_kg_m3 * case.tether_geometry.area_m2 * length
    m_end = case.tether.end_mass_kg
    total = case.satellite.mass_kg
    mother = total - m_tether - m_end
    s_cm = (0.5 * m_tether * length + m_end * length) / total
    inertia = (mother * s_cm ** 2 + m_end * (length - s_cm) ** 2
               + m_tether * (length ** 2 / 3.0 - length * s_cm + s_cm ** 2))
    return mother, s_cm, inertia


@lru_cache(maxsize=8)
def _centroid_tables(eb_bytes: bytes) -> tuple:
    eb = np.frombuffer(eb_bytes, dtype=np.float64).copy()
    xs = np.linspace(*CENTROID_LN_EM)
    ys = np.linspace(*CENTROID_LN_N0)
    tables: list[np.ndarray | None] = []
    for sign in (1.0, -1.0):
        # a polarity that never carries current (passive without a supply) needs no table
        if sign < 0.0 and oml_fast(-0.1, 1e11, eb)[0] == 0.0 and oml_fast(-0.01, 1e10, eb)[0] == 0.0:
            tables.append(None)
            continue
        out = np.empty((xs.size, ys.size))
        KB.tabulate_centroid(xs, ys, sign, eb, CENTROID_RTOL, out)
        tables.append(out)
    return xs, ys, tables[0], tables[1]


def attitude_block(case, blocks) -> np.ndarray:
    """blocks[BLK_ATTITUDE] of a rigid-bar or spinning case (physics/kernels/layout.py, ATT_*)."""
    t = case.tether
    header = np.zeros(L.ATT_SIZE)
    header[L.ATT_LENGTH] = case.tether_total_length_m
    header[L.ATT_Q_POS] = header[L.ATT_Q_NEG] = -1.0
    if t.attitude == "spinning":
        header[L.ATT_SPIN_RATE] = t.spin_rate_rad_s
        header[L.ATT_SPIN_ANGLE0] = t.libration_inplane_rad
        header[L.ATT_SPIN_POINTS] = SPIN_AVERAGE_POINTS if t.spin_averaged else 0.0
        return header
    mother, s_cm, inertia = mass_properties(case)
    header[L.ATT_INERTIA] = inertia
    header[L.ATT_CM_FROM_EMITTER] = s_cm
    header[L.ATT_GG_STEP] = GG_STEP_M
    if case.electric.control == "libration_suppression":
        header[L.ATT_LIMIT_RAD] = case.electric.libration_limit_rad
    header[L.ATT_STOP_ON_TUMBLE] = float(case.simulation.stop_on_tumble)
    header[L.ATT_STATE_SCALE] = STATE_SCALE_M
    parts = [header]
    eb = blocks[L.BLK_ELECTRICAL]
    if case.tether.enabled and eb.size > 1:
        xs, ys, pos, neg = _centroid_tables(np.ascontiguousarray(eb, dtype=np.float64).tobytes())
        header[L.ATT_Q_NX], header[L.ATT_Q_NY] = xs.size, ys.size
        header[L.ATT_Q_X0], header[L.ATT_Q_DX] = xs[0], xs[1] - xs[0]
        header[L.ATT_Q_Y0], header[L.ATT_Q_DY] = ys[0], ys[1] - ys[0]
        offset = L.ATT_SIZE
        for slot, table in ((L.ATT_Q_POS, pos), (L.ATT_Q_NEG, neg)):
            if table is not None:
                header[slot] = offset
                parts.append(table.ravel())
                offset += table.size
    return np.concatenate(parts)


def rigid_bar_initial_state(case) -> np.ndarray:
    """[r, v, S theta0, S phi0, S p0, S q0] (S = STATE_SCALE_M): the bar at the case's libration
    angles, turning with the orbital frame (theta' = phi' = 0: p0 = 0, q0 = n cos phi0, n = |h|/r^2)."""
    y = orbit_state(case)
    r, v = y[0:3], y[3:6]
    n = np.linalg.norm(np.cross(r, v)) / np.dot(r, r)
    theta0, phi0 = case.tether.libration_inplane_rad, case.tether.libration_outplane_rad
    return np.concatenate([y, STATE_SCALE_M * np.array([theta0, phi0, 0.0, n * math.cos(phi0)])])


def _rows(traj, blocks):
    t = np.ascontiguousarray(traj.t_s, dtype=np.float64)
    out = np.full((t.size, 8), np.nan)
    if t.size:
        KB.sample_rows(t, np.ascontiguousarray(traj.y, dtype=np.float64), blocks, out)
    return out


def _sign(case):
    return 1.0 if case.tether.deployment == "up" else -1.0


def _wrap_deg(rad):
    return (np.degrees(rad) + 180.0) % 360.0 - 180.0


def rigid_bar_directions(traj, case) -> np.ndarray:
    y = np.ascontiguousarray(traj.y, dtype=np.float64)
    out = np.empty((y.shape[0], 3))
    KB.bar_directions(y, STATE_SCALE_M, _sign(case), out)
    return out


def rigid_bar_columns(traj, case, blocks) -> dict:
    """libration_inplane_deg (wrapped to [-180, 180)), libration_outplane_deg,
    libration_amplitude_deg (max of the linear-theory A_in, A_out, as on the flexible tether),
    current_on (the libration law's current factor, 1 without control), bar_vertical (d . e_r:
    below 0 the bar has turned past the horizontal)."""
    rows = _rows(traj, blocks)
    return {
        "libration_inplane_deg": _wrap_deg(rows[:, 0]),
        "libration_outplane_deg": np.degrees(rows[:, 1]),
        "libration_amplitude_deg": np.degrees(np.maximum(rows[:, 4], rows[:, 5])),
        "current_on": rows[:, 6],
        "bar_vertical": rows[:, 7],
    }


def rigid_bar_summary(columns) -> dict:
    """tumbled: the bar passed the horizontal at an output row; libration_max_deg; current_duty
    (mean current factor over the rows)."""
    amp = columns.get("libration_amplitude_deg")
    vertical = columns.get("bar_vertical")
    if amp is None or vertical is None or not len(amp):
        return {}
    # the tumble stop's last row sits on the event itself, d . e_r = 0 to the bisection's precision
    return {"tumbled": bool(np.nanmin(vertical) < TUMBLE_TOLERANCE), "libration_max_deg": float(np.nanmax(amp)),
            "current_duty": float(np.nanmean(columns["current_on"]))}


def _spin_angle_rad(traj, case):
    return case.tether.libration_inplane_rad + case.tether.spin_rate_rad_s * np.asarray(traj.t_s, dtype=np.float64)


def spinning_directions(traj, case) -> np.ndarray:
    t = np.ascontiguousarray(traj.t_s, dtype=np.float64)
    out = np.empty((t.size, 3))
    KS.spin_directions(t, np.ascontiguousarray(traj.y, dtype=np.float64), case.tether.libration_inplane_rad,
                       case.tether.spin_rate_rad_s, _sign(case), out)
    return out


def spinning_columns(traj, case, blocks) -> dict:
    """spin_angle_deg: the tether's angle from the local vertical in the orbital plane, [0, 360)."""
    return {"spin_angle_deg": np.degrees(_spin_angle_rad(traj, case)) % 360.0}
