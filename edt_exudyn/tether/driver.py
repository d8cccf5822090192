"""The flexible tether as a run mode: ``tether.attitude = "lumped_mass" | "ancf"``.

``run_flexible(case, blocks, y0)`` builds the exudyn system from the case (model.py), runs it with
solve.py, the libration switch (control.py) and the bodies' torques (bodies.py) evaluated at every
step, and returns a :class:`~edt_exudyn.status.Trajectory` (``t_s``, ``y`` the centre-of-mass
state, ``status``, ``message``, ``nfev``, ``wall_s``, ``columns``, ``arrays`` saved as nodes.npz,
``details`` the solve.TetherRun).

Solver (``simulation.flex_solver``, default ``generalized_alpha``): implicit at
``simulation.flex_step_s`` (0: 0.5 s; explicit solvers: 0 is the stable step) with spectral radius
``simulation.flex_spectral_radius`` (0.6), full Newton; the chain is tension-only under every
solver (tension.py). The run is sampled every ``simulation.output_step_s``, shortened if needed so
that the samples end at the duration; ``simulation.stop_altitude_km`` (and the models' floor) is
checked on the centre of mass at every output step. Ctrl-C ends the run cleanly with what was
computed.

Start: straight along the local vertical (or at the initial libration angles), pre-stretched and
turning with the orbit; ``electric.current_ramp_s`` ramps the current from zero so that the
Lorentz load does not hit the tether at once (a sudden load overshoots the static bow about
twofold, and without lateral damping, ``tether.lateral_damping_ratio``, the string modes it
excites never decay).
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..kernels.forces import geodetic_position
from ..kernels.layout import BLK_FORCE, FORCE_GMST0, FORCE_OMEGA
from ..kernels.status import STATUS_ALTITUDE, STATUS_DONE, STATUS_ERROR, STATUS_IMPACT, STATUS_INTERRUPTED, \
    STATUS_UNPHYSICAL
from ..kernels.tether_loads import L_ENERGY, S_CURRENT_ON
from ..status import Trajectory, message as status_message
from .columns import flexible_columns, node_arrays
from .control import LibrationSwitch, amplitude_of_energy_deg
from .model import build_case_system
from .solve import simulate


class FlexibleTrajectory(Trajectory):
    """status.Trajectory with ``run`` (the solve.TetherRun, also ``details``)."""

    @property
    def run(self):
        return self.details


def run_flexible(case, blocks, y0, progress=None, *, exact_fields=False, solver=None, step_s=None,
                 duration_s=None, output_step_s=None, floor_m=0.0, **solver_options):
    """Run a case with the flexible tether; returns a ``FlexibleTrajectory``.

    ``blocks`` from forces.compose(case), ``y0`` (6,) the centre of mass's initial inertial state,
    ``progress(t_s)`` after every output step. solver, step_s, duration_s, output_step_s override
    the case's simulation.flex_solver, flex_step_s, duration_days and output_step_s (benchmarks);
    solver_options go to solve.simulate (spectral_radius, modified_newton). Below ``floor_m`` (the
    surface or the environment tables' floor) the run stops as an impact.
    """
    sim = case.simulation
    solver = sim.flex_solver if solver is None else solver
    if step_s is None:
        step_s = sim.flex_step_s if sim.flex_step_s > 0.0 else None
    solver_options.setdefault("spectral_radius", sim.flex_spectral_radius)
    duration_s = sim.duration_s if duration_s is None else duration_s
    output_step_s = sim.output_step_s if output_step_s is None else output_step_s
    # uniform samples that end at the duration: the step shrinks to duration / ceil(duration / step)
    output_step_s = duration_s / math.ceil(duration_s / output_step_s - 1e-9)
    model, mbs, handles, loads = build_case_system(case, blocks, np.asarray(y0, dtype=float)[:6],
                                                   exact_fields=exact_fields)
    fb = blocks[BLK_FORCE]
    switch = LibrationSwitch(loads, case.electric.libration_limit_rad, case.electric.libration_hysteresis_rad,
                             case.electric.current_ramp_s)
    stop_alt_m = sim.stop_altitude_m if sim.stop_altitude_m > 0 else -math.inf
    log = {"current_on": [], "duty": [], "energy": [], "altitude_stop": False, "impact": False}
    index = handles.ode2_index
    from ..environment import tables_of
    tables = tables_of(blocks)      # environment tables grow with the run: cover each output step

    def at_output(sample):
        if tables is not None:
            loads.blocks = tables.update(sample.time_s, loads.blocks, sample.time_s + output_step_s)[0]
        q = mbs.systemData.GetODE2Coordinates()[index]
        q_t = mbs.systemData.GetODE2Coordinates_t()[index]
        x, v = loads.points(q, q_t)
        log["energy"].append(switch.measure_points(x, v)[L_ENERGY])
        log["current_on"].append(loads.state[S_CURRENT_ON])
        duty = switch.duty_since_last()
        log["duty"].append(loads.state[S_CURRENT_ON] if math.isnan(duty) else duty)
        theta = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * sample.time_s
        altitude = geodetic_position(np.ascontiguousarray(sample.cm_position_m), theta, fb)[2]
        if altitude < max(stop_alt_m, floor_m):
            log["impact" if floor_m > stop_alt_m else "altitude_stop"] = True
            return True
        return False

    if tables is not None:
        loads.blocks = tables.update(0.0, loads.blocks, output_step_s)[0]
    wall0 = time.perf_counter()
    run = simulate(mbs, handles, duration_s, output_step_s, solver=solver, step_s=step_s, callback=at_output,
                   progress=progress, stop_on_error=True, step_hooks=(switch,) if switch.enabled else (),
                   **solver_options)
    wall = time.perf_counter() - wall0
    if run.stop_reason == "interrupted":
        status, message = STATUS_INTERRUPTED, status_message(STATUS_INTERRUPTED)
    elif run.stop_reason.startswith("error"):
        status = (STATUS_UNPHYSICAL if "destroyed" in run.stop_reason or "physical bounds" in run.stop_reason
                  else STATUS_ERROR)
        message = run.stop_reason
    elif log["impact"]:
        status = STATUS_IMPACT
        message = (f"impact: the centre of mass fell to {floor_m / 1e3:g} km "
                   f"({'the surface' if floor_m <= 0.0 else 'the lowest altitude of the environment models'})")
    elif log["altitude_stop"]:
        status, message = STATUS_ALTITUDE, status_message(STATUS_ALTITUDE)
    else:
        status, message = STATUS_DONE, status_message(STATUS_DONE)
    n_out = run.time_s.size

    def per_row(name, fill):
        # the callback saw every sample but, after a Ctrl-C, the last one: pad with the last value
        a = np.asarray(log[name][:n_out], dtype=float)
        return np.r_[a, np.full(n_out - a.size, a[-1] if a.size else fill)]
    current_on, duty, energy = per_row("current_on", 1.0), per_row("duty", 1.0), per_row("energy", math.nan)
    columns = flexible_columns(run, loads, current_on, duty, energy, amplitude_of_energy_deg(energy))
    y = np.hstack([run.cm_position_m, run.cm_velocity_m_s])
    return FlexibleTrajectory(run.time_s, y, status, message, run.load_calls, wall, columns,
                              node_arrays(run, model, current_on), run)
