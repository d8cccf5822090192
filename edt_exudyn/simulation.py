"""The engine behind ``edt-exudyn run`` and the Python API: case -> model blocks ->
integrator -> recorder -> :class:`Result` (files only when asked)."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import constants as C
from . import outputs
from .case import Case, load_case
from .forces import compose
from .kernels.frames import state_from_elements
from .kernels.layout import BLK_FORCE, FORCE_GMST0
from .propagator import propagate
from .environment import needs_environment
from .errors import CaseError
from .recorder import environment_columns, orbit_columns


@dataclass
class Result:
    """A finished run: ``columns`` maps a column name to a numpy array, ``summary`` is a dict."""

    case: Case
    columns: dict
    summary: dict
    arrays: dict = field(default_factory=dict)   # saved compressed in nodes.npz (flexible runs)

    def __getitem__(self, name):
        return self.columns[name]

    def write(self, outdir="results") -> Path:
        """Write ``outdir/NAME/timeseries.csv`` and ``summary.json``; returns the run directory."""
        d = Path(outdir) / self.case.name
        outputs.write_timeseries(d / "timeseries.csv", self.columns)
        outputs.write_summary(d / "summary.json", self.summary)
        if self.arrays:
            np.savez_compressed(d / "nodes.npz", **self.arrays)
        return d


def initial_state(case: Case) -> np.ndarray:
    o = case.values["orbit"]
    a, e = case.semi_major_axis_m(), case.eccentricity()
    r, v = state_from_elements(a, e, math.radians(o["inclination_deg"]), math.radians(o["raan_deg"]),
                               math.radians(o["argp_deg"]), math.radians(o["ta_deg"]), C.MU_EARTH_M3_S2)
    return np.concatenate([r, v])


def run_case(case, overrides=(), *, progress=None) -> Result:
    """Run a case (a :class:`Case`, a shipped case name or a path) and return its :class:`Result`."""
    if not isinstance(case, Case):
        case = load_case(case, overrides)
    wall0 = time.perf_counter()
    blocks = compose(case)
    y0 = initial_state(case)
    arrays = {}
    if case["tether.attitude"] == "alv":
        traj = propagate(y0, blocks, case.values["simulation"], progress=progress)
        flexible_columns = {}
    else:
        from .tether.run import run_flexible
        if not case["tether.enabled"]:
            raise CaseError(case.path, "tether.attitude", "a flexible attitude needs a tether (tether.model)")
        traj = run_flexible(case, blocks, y0, progress=progress)
        flexible_columns, arrays = traj.columns, traj.arrays
    cols = orbit_columns(traj.t_s, traj.y, blocks[BLK_FORCE][FORCE_GMST0])
    if needs_environment(case):
        cols.update(environment_columns(traj.t_s, traj.y, blocks, case["tether.enabled"]))
    cols.update(flexible_columns)
    wall = time.perf_counter() - wall0
    stop_alt = case["simulation.stop_altitude_km"]
    deorbit_days = traj.t_s[-1] / 86400.0 if traj.status == 1 else None
    summary = {
        "case": case.name,
        "case_file": str(case.path),
        "overrides": list(case.overrides),
        "inputs": case.to_dict(),
        "versions": outputs.versions(),
        "wall_time_s": wall,
        "integration_wall_time_s": traj.wall_s,
        "function_evaluations": traj.nfev,
        "simulated_days": float(traj.t_s[-1] / 86400.0),
        "stop_reason": traj.message,
        "success": traj.success,
        "deorbit_days": deorbit_days,
        "stop_altitude_km": stop_alt,
        "final_state": {k: float(v[-1]) for k, v in cols.items()},
    }
    return Result(case, cols, summary, arrays)
