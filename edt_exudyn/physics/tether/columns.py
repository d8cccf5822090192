"""Output columns of a flexible-tether run (the recorder adds the orbit and environment ones).

Per row: librations (the mother-to-end line, ``libration_*_deg``), the rigid-mode libration energy
and its in-plane-equivalent amplitude (physics/tether/control.py), tension (largest, smallest, slack
fraction: tension.py), tether length, the current switch at the row and the duty cycle over the
steps since the previous row, the end bodies' attitudes relative to the orbital frame (lumped
chain: quaternions w, x, y, z; bodies.py), and the segment-wise electrics.
"""
from __future__ import annotations

import numpy as np

from edt_exudyn.physics.kernels import oml
from edt_exudyn.physics.kernels.layout import BLK_ELECTRICAL
from edt_exudyn.physics.kernels.tether_loads import (D_EREF, D_FEASIBLE, D_FX, D_FY, D_FZ, D_IAV, D_IC, D_LSTAR, D_PHARVEST,
                                    D_PLORENTZ, D_R_OHM, D_WE, S_CURRENT_ON, S_PHI0)
from edt_exudyn.physics.tether.bodies import orbital_quaternions

ELECTRICAL_COLUMNS = ("Em_V_m", "Lstar_m", "xi_t", "phi_c", "i_av", "I_C_A", "Fx_N", "Fy_N", "Fz_N",
                      "Em_spread", "R_ohm", "W_e_W", "P_harvest_W", "P_lorentz_W", "law_feasible")
# the current law's columns (docs/electrical.md, "Current laws") from the segment solve's diagnostics
LAW_DIAGNOSTICS = {"R_ohm": D_R_OHM, "W_e_W": D_WE, "P_harvest_W": D_PHARVEST, "P_lorentz_W": D_PLORENTZ,
                   "law_feasible": D_FEASIBLE}


def flexible_columns(run, loads, current_on, duty, energy, amplitude):
    """Time-series columns of a solve.TetherRun (module docstring).

    Em_V_m is the length-weighted mean of the segments' E_m (the normalisation of the segment
    solver), Lstar_m and xi_t = L_b/L* follow from it and the mean N0, phi_c = V_C/(|E_m| L*),
    i_av, I_C_A and the total Lorentz force F are those of the current that flows (zero while the
    switch is off, ramped during the start ramp; computed whenever the environment is there, even
    with perturbations.lorentz off); Em_spread = (max E_k - min E_k)/|E_m|; the current law's
    R_ohm, W_e_W, P_harvest_W, law_feasible and the Lorentz power on the moving tether P_lorentz_W
    (physics/kernels/tether_loads.segment_electrics). Each row's OML solve starts cold (not from the
    integration's last solve), so a row's values do not depend on when the rows are computed
    (streamed in chunks or at the end, engine/flexible_driver.py).
    """
    n_out = run.time_s.size
    cols = {
        "libration_inplane_deg": run.libration_inplane_deg,
        "libration_outplane_deg": run.libration_outplane_deg,
        "libration_amplitude_deg": amplitude,
        "libration_energy": energy,
        "tension_max_N": run.tension_N.max(axis=1),
        "tension_min_N": run.tension_min_N,
        "slack_fraction": run.slack_fraction,
        "tether_length_m": run.tether_length_m,
        "current_on": current_on,
        "current_duty": duty,
    }
    if run.body_rotations is not None:
        q = orbital_quaternions(run.body_rotations, run.cm_position_m, run.cm_velocity_m_s)
        for b, body in enumerate(("mother", "end")):
            for i in range(4):
                cols[f"{body}_q{i}"] = q[:, b, i]
    out = {name: np.full(n_out, np.nan) for name in ELECTRICAL_COLUMNS}
    if loads.has_environment:
        eb = loads.blocks[BLK_ELECTRICAL]
        saved, saved_blocks = loads.state.copy(), loads.blocks     # the run may go on (streamed rows)
        tables = loads.tables
        for k in range(n_out):
            loads.state[S_CURRENT_ON], loads.state[S_PHI0] = current_on[k], np.nan
            if tables is not None:       # the environment tables' window at this row
                loads.blocks = tables.covering(run.time_s[k], loads.blocks)[0]
            diag, ek = loads.electrics(run.time_s[k], run.positions_m[k], run.velocities_m_s[k],
                                       (run.cm_position_m[k], run.cm_velocity_m_s[k]))
            eref, lstar = diag[D_EREF], diag[D_LSTAR]
            out["Em_V_m"][k] = eref
            out["Lstar_m"][k] = lstar
            out["xi_t"][k] = eb[oml.H_LB] / lstar
            out["phi_c"][k] = eb[oml.H_VC] / (abs(eref) * lstar) if eref != 0.0 else 0.0
            out["i_av"][k] = diag[D_IAV]
            out["I_C_A"][k] = diag[D_IC]
            out["Fx_N"][k], out["Fy_N"][k], out["Fz_N"][k] = diag[D_FX], diag[D_FY], diag[D_FZ]
            out["Em_spread"][k] = (ek.max() - ek.min()) / abs(eref) if eref != 0.0 else np.nan
            for name, slot in LAW_DIAGNOSTICS.items():
                out[name][k] = diag[slot]
        loads.state[:], loads.blocks = saved, saved_blocks
    cols.update(out)
    return cols


def node_arrays(run, model, current_on):
    """The arrays saved in nodes.npz (plots.py reads them)."""
    arrays = {
        "t_s": run.time_s, "node_positions_m": run.positions_m,
        "node_velocities_m_s": run.velocities_m_s.astype(np.float32),
        "body_positions_m": run.body_positions_m, "cm_position_m": run.cm_position_m,
        "cm_velocity_m_s": run.cm_velocity_m_s, "tension_N": run.tension_N.astype(np.float32),
        "current_on": current_on, "discretisation": np.array(model.discretisation),
        "deployment": np.array(model.deployment), "solver": np.array(run.solver), "step_s": np.array(run.step_s),
    }
    if run.tension_gauss_N is not None:
        arrays["tension_gauss_N"] = run.tension_gauss_N.astype(np.float32)
    if run.body_rotations is not None:
        arrays["body_rotations"] = run.body_rotations
    return arrays
