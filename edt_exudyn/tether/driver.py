"""The flexible tether as a run mode: ``tether.attitude = "lumped_mass" | "ancf"``.

``run_flexible(ctx, y0)`` (ctx: the run's context.RunContext) builds the exudyn system from the
case (model.py), runs it with solve.py, the libration switch (control.py) and the bodies'
torques (bodies.py) evaluated at every step, and returns a :class:`~edt_exudyn.status.Trajectory`
(``t_s``, ``y`` the centre-of-mass state, ``status``, ``message``, ``nfev``, ``wall_s``,
``columns``, ``arrays`` saved as nodes.npz, ``details`` the solve.TetherRun).

Solver (``simulation.flex_solver``, default ``generalized_alpha``): implicit at
``simulation.flex_step_s`` (0: 0.5 s; explicit solvers: 0 is the stable step) with spectral radius
``simulation.flex_spectral_radius`` (unset: 0.6 for the chain, 1.0 for ANCF, solve.py), full Newton; the chain is tension-only under every
solver (tension.py). The run is sampled every ``simulation.output_step_s``, shortened if needed so
that the samples end at the duration; ``simulation.stop_altitude_km`` (and the models' floor) is
checked on the centre of mass at every output step. Ctrl-C ends the run cleanly with what was
computed.

Start: straight along the local vertical (or at the initial libration angles), pre-stretched and
turning with the orbit; ``electric.current_ramp_s`` ramps the current from zero so that the
Lorentz load does not hit the tether at once (a sudden load overshoots the static bow about
twofold, and without lateral damping, ``tether.lateral_damping_ratio``, the string modes it
excites never decay); ``tether.initial_shape = "equilibrium"`` starts from the static bow instead
(statics.py).

Guards: besides solve.py's strain and stretch bounds, the tether's internal energy (kinetic
relative to the centre of mass plus elastic) is checked at every output step against
``ENERGY_BOUND`` times I n^2 (I the moment of inertia about the centre of mass, n the orbit
rate): a rigid tether librating in the gravity-gradient well, even at the tumbling limit
(libration energy 3/2), has a relative kinetic energy of at most 1/2 I ((1 + sqrt 3) n)^2 =
3.7 I n^2, and its elastic energy at the gravity-gradient tension is ~1e-6 I n^2. Above the
bound the run stops as STATUS_UNPHYSICAL (the row that passed it is not kept).

Streaming and checkpoints (``on_rows``, ``checkpoint``, ``resume``: simulation.run_case with a
checkpoint.RunStream): the rows are handed on in chunks of about ``FLUSH_WALL_S`` of wall time
as the run goes, and at each chunk a checkpoint is written when due, holding the exudyn solver
state (solve.simulate ``solver_state``), the loads' state (current switch, OML warm start), the
libration switch's state (current factor, hysteresis mode, duty sums) and the nodes.npz arrays
so far; the environment tables' windows are functions of the time, rebuilt on resume. A
resumed generalized-alpha run repeats the uninterrupted one bit for bit from most rows, and
within round-off (~1e-14 of the orbit radius) from others (tests/test_resume.py).
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..kernels.forces import geodetic_position
from ..kernels.layout import BLK_FORCE, FORCE_GMST0, FORCE_OMEGA
from ..kernels.status import STATUS_ALTITUDE, STATUS_DONE, STATUS_IMPACT, STATUS_INTERRUPTED, \
    STATUS_OML_FAILED, STATUS_UNPHYSICAL
from ..kernels.tether_loads import D_IAV, D_LSTAR, L_ENERGY, L_MEAN_MOTION, S_CURRENT_ON
from ..status import Trajectory, message as status_message
from .columns import flexible_columns, node_arrays
from .consistency import ComConsistency
from .control import LibrationSwitch, amplitude_of_energy_deg
from .model import build_case_system
from .solve import simulate

ENERGY_BOUND = 50.0      # internal energy / (I n^2) beyond which a run is unphysical (module docstring)
FLUSH_WALL_S = 1.0       # wall time between streamed chunks of rows
SWITCH_FIELDS = ("factor", "t_prev", "sums", "state", "measure", "_last")


@dataclasses.dataclass
class FlexibleTrajectory(Trajectory):
    """status.Trajectory with ``run`` (the solve.TetherRun, also ``details``) and ``consistency``
    (the consistency.ComConsistency that checked the run, None when off: its max_deviation_m)."""

    consistency: object = None

    @property
    def run(self):
        return self.details


def internal_energy_ratio(x, v, mass, tension_N, element_length_m, axial_stiffness_N, mean_motion):
    """(kinetic energy relative to the centre of mass + elastic energy) / (I n^2) of load points
    x, v (n, 3) with masses (n,) and element tensions (N), I = sum m |x - x_c|^2."""
    m = mass / mass.sum()
    xc, vc = m @ x, m @ v
    inertia = float(mass @ np.einsum("ij,ij->i", x - xc, x - xc))
    kinetic = 0.5 * float(mass @ np.einsum("ij,ij->i", v - vc, v - vc))
    elastic = 0.5 * element_length_m / axial_stiffness_N * float(np.sum(np.square(tension_N)))
    return (kinetic + elastic) / (inertia * mean_motion ** 2)


def _rows(run, i, j):
    """The TetherRun of samples i..j-1 of ``run``."""
    rows = run.time_s.size
    return dataclasses.replace(run, **{f.name: getattr(run, f.name)[i:j] for f in dataclasses.fields(run)
                                       if isinstance(getattr(run, f.name), np.ndarray)
                                       and getattr(run, f.name).ndim and getattr(run, f.name).shape[0] == rows})


def _concatenate(parts):
    """Row-wise concatenation of dicts of arrays (0-d entries, the same in every part, kept once)."""
    return {k: (np.concatenate([p[k] for p in parts]) if np.ndim(v) else v) for k, v in parts[0].items()}


def _check_explicit_step(case, tether, solver, step_s):
    """An explicit solver beyond its stable step diverges within steps (RK44 at the implicit
    0.5 s ended in a NaN LinAlgError): refuse the case's step, naming the stable one."""
    if solver == "generalized_alpha" or step_s is None:
        return
    from ..errors import CaseError
    from .solve import stable_step_s
    stable = stable_step_s(tether, solver)
    if step_s > stable:
        raise CaseError(case.path, "simulation.flex_step_s",
                        f"{step_s:g} s is above the stable step of the explicit solver {solver!r} for this tether "
                        f"({stable:.3g} s, from its highest axial frequency): use 0 (the stable step), a smaller "
                        "step, or simulation.flex_solver = \"generalized_alpha\"")


def run_flexible(ctx, y0, progress=None, *, exact_fields=False, solver=None, step_s=None,
                 duration_s=None, output_step_s=None, on_rows=None, checkpoint=None, resume=None,
                 **solver_options):
    """Run a case with the flexible tether; returns a ``FlexibleTrajectory``.

    ``ctx`` the run's context.RunContext (context.build_context(case): the case, its blocks, the
    environment tables that grow with the run, the floor), ``y0`` (6,) the centre of mass's initial
    inertial state, ``progress(t_s)`` after every output step. solver, step_s, duration_s,
    output_step_s override the case's simulation.flex_solver, flex_step_s, duration_days and
    output_step_s (benchmarks); solver_options go to solve.simulate (spectral_radius,
    modified_newton). Below ``ctx.floor_m`` (the surface or the environment tables' floor) the run
    stops as an impact.

    ``on_rows(t_rows, y_rows, columns)`` takes the rows in chunks as they are computed (the
    returned trajectory then holds only this call's rows), ``checkpoint(state, now)`` a state
    that ``resume`` continues from (module docstring).
    """
    case, blocks, tables, floor_m = ctx.case, ctx.blocks, ctx.tables, ctx.floor_m
    sim = case.simulation
    solver = sim.flex_solver if solver is None else solver
    if step_s is None:
        step_s = sim.flex_step_s if sim.flex_step_s > 0.0 else None
    if sim.flex_spectral_radius is not None:       # unset: solve.simulate's per discretisation
        solver_options.setdefault("spectral_radius", sim.flex_spectral_radius)
    duration_s = sim.duration_s if duration_s is None else duration_s
    output_step_s = sim.output_step_s if output_step_s is None else output_step_s
    # uniform samples that end at the duration: the step shrinks to duration / ceil(duration / step)
    output_step_s = duration_s / math.ceil(duration_s / output_step_s - 1e-9)
    model, mbs, handles, loads = build_case_system(case, blocks, np.asarray(y0, dtype=float)[:6],
                                                   exact_fields=exact_fields, tables=tables)
    _check_explicit_step(case, handles.model, solver, step_s)
    fb = blocks[BLK_FORCE]
    switch = LibrationSwitch(loads, case.electric.libration_limit_rad, case.electric.libration_hysteresis_rad,
                             case.electric.current_ramp_s)
    solver_resume = None
    if resume is not None:       # the loads and the switch as they were at the checkpoint
        loads.state[:] = resume["loads_state"]
        for name in SWITCH_FIELDS:
            value = resume["switch_" + name]
            setattr(switch, name, tuple(value.tolist()) if name == "_last" else
                    (float(value) if np.ndim(value) == 0 else np.array(value)))
        solver_resume = {k[len("solver_"):]: v for k, v in resume.items() if k.startswith("solver_")}
    stop_alt_m = sim.stop_altitude_m if sim.stop_altitude_m > 0 else -math.inf
    log = {"current_on": [], "duty": [], "energy": [], "altitude_stop": False, "impact": False,
           "unphysical": None, "oml_failed": None, "inconsistent": None}
    com_check = ComConsistency(blocks, model, loads, sim.flex_com_tolerance_m) if sim.flex_com_tolerance_m > 0 else None
    index = handles.ode2_index      # the environment tables grow with the run: cover each output step

    def at_output(sample):
        if tables is not None:
            loads.blocks = tables.update(sample.time_s, loads.blocks, sample.time_s + output_step_s)[0]
        q = mbs.systemData.GetODE2Coordinates()[index]
        q_t = mbs.systemData.GetODE2Coordinates_t()[index]
        x, v = loads.points(q, q_t)
        measure = switch.measure_points(x, v)
        log["energy"].append(measure[L_ENERGY])
        log["current_on"].append(loads.state[S_CURRENT_ON])
        duty = switch.duty_since_last()
        log["duty"].append(loads.state[S_CURRENT_ON] if math.isnan(duty) else duty)
        if math.isnan(loads.diag[D_IAV]) or math.isnan(loads.diag[D_LSTAR]):
            # the last load evaluation's segment-wise OML solve failed (a NaN current or length
            # scale; the segment solver turns a NaN length scale into zero current, not a result)
            log["oml_failed"] = (f"{status_message(STATUS_OML_FAILED)} by t = {sample.time_s:.6g} s "
                                 f"(i_av {loads.diag[D_IAV]:.6g}, L* {loads.diag[D_LSTAR]:.6g} m)")
            return True
        ratio = internal_energy_ratio(x, v, loads.mass, sample.tension_N, model.element_length_m,
                                      model.axial_stiffness_N, measure[L_MEAN_MOTION])
        if not ratio <= ENERGY_BOUND:
            log["unphysical"] = (f"the tether left its physical bounds at t = {sample.time_s:.6g} s (internal energy "
                                 f"{ratio:.3g} I n^2, above {ENERGY_BOUND:g} I n^2: kinetic relative to the centre "
                                 "of mass plus elastic): the step is probably too large for the dynamics "
                                 "(simulation.flex_step_s)")
            return True
        if com_check is not None:
            log["inconsistent"] = com_check.check(sample.time_s, sample.cm_position_m, sample.cm_velocity_m_s, (x, v))
            if log["inconsistent"] is not None:
                return True
        theta = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * sample.time_s
        altitude = geodetic_position(np.ascontiguousarray(sample.cm_position_m), theta, fb)[2]
        if altitude < max(stop_alt_m, floor_m):
            log["impact" if floor_m > stop_alt_m else "altitude_stop"] = True
            return True
        return False

    k0 = 0 if solver_resume is None else int(solver_resume["k"])
    if tables is not None:
        loads.blocks = tables.update(k0 * output_step_s, loads.blocks, (k0 + 1) * output_step_s)[0]
    streamed = {"sent": 0 if resume is None else 1,    # a resumed run's first sample is the checkpoint's row
                "flushed": time.perf_counter(), "columns": [], "nodes": [], "last_state": None}
    if resume is not None:
        streamed["nodes"].append({k[len("nodes_"):]: v for k, v in resume.items() if k.startswith("nodes_")})

    def log_rows(i, j, fill=1.0):
        def per_row(name, fill):
            # the callback saw every sample but, after a Ctrl-C, the last one: pad with the last value
            a = np.asarray(log[name][i:j], dtype=float)
            return np.r_[a, np.full(j - i - a.size, a[-1] if a.size else (log[name][-1] if log[name] else fill))]
        energy = per_row("energy", math.nan)
        return per_row("current_on", 1.0), per_row("duty", 1.0), energy, amplitude_of_energy_deg(energy)

    def flush(run, i, j):
        """Hand on rows i..j-1 of this call (``run`` holds them from row i on)."""
        if j <= i:
            return
        current_on, duty, energy, amplitude = log_rows(i, j)
        cols = flexible_columns(run, loads, current_on, duty, energy, amplitude)
        streamed["columns"].append(cols)
        streamed["nodes"].append(node_arrays(run, model, current_on))
        on_rows(run.time_s, np.hstack([run.cm_position_m, run.cm_velocity_m_s]), cols)
        streamed["sent"] = j

    def snapshot(solver_state):
        """Everything that evolves between steps, at the current output sample."""
        state = {"loads_state": loads.state.copy()}
        state.update({"switch_" + name: np.array(getattr(switch, name), dtype=float) for name in SWITCH_FIELDS})
        state.update({"solver_" + key: value for key, value in solver_state.items()})
        return state

    def full_state(snap):
        state = dict(snap, t=float(snap["solver_k"]) * output_step_s)
        state.update({"nodes_" + key: value for key, value in _concatenate(streamed["nodes"]).items()})
        return state

    def on_sample(k, rows, solver_state):
        n = k - k0 + 1                 # samples of this call through k
        streamed["last_state"] = (n, snapshot(solver_state()))
        if time.perf_counter() - streamed["flushed"] >= FLUSH_WALL_S:
            flush(rows(streamed["sent"], n), streamed["sent"], n)
            streamed["flushed"] = time.perf_counter()
            if checkpoint is not None:
                snap = streamed["last_state"][1]
                checkpoint(lambda: full_state(snap))

    wall0 = time.perf_counter()
    run = simulate(mbs, handles, duration_s, output_step_s, solver=solver, step_s=step_s, callback=at_output,
                   progress=progress, stop_on_error=True, step_hooks=(switch,) if switch.enabled else (),
                   resume=solver_resume, on_sample=on_sample if on_rows is not None else None, **solver_options)
    wall = time.perf_counter() - wall0
    if run.status == STATUS_INTERRUPTED:
        status, message = STATUS_INTERRUPTED, status_message(STATUS_INTERRUPTED)
    elif run.status < 0 and not math.isfinite(loads.diag[D_IAV]):
        # the last load evaluation's OML solve gave a non-finite current: the cause of the failure
        status = STATUS_OML_FAILED
        message = (f"{status_message(STATUS_OML_FAILED)} (a non-finite current) after t = {run.time_s[-1]:.6g} s; "
                   f"the rows up to there are kept ({run.stop_reason})")
    elif run.status < 0:          # the solve's own failure (solve.TetherRun.status)
        status, message = run.status, run.stop_reason
    elif log["unphysical"] is not None or log["oml_failed"] is not None or log["inconsistent"] is not None:
        status, message = ((STATUS_OML_FAILED, log["oml_failed"]) if log["oml_failed"] is not None
                           else (STATUS_UNPHYSICAL, log["unphysical"]) if log["unphysical"] is not None
                           else log["inconsistent"])
        run = _rows(run, 0, max(run.time_s.size - 1, 1))   # the row that failed the check is not kept
    elif log["impact"]:
        status = STATUS_IMPACT
        message = (f"impact: the centre of mass fell to {floor_m / 1e3:g} km "
                   f"({'the surface' if floor_m <= 0.0 else 'the lowest altitude of the environment models'})")
    elif log["altitude_stop"]:
        status, message = STATUS_ALTITUDE, status_message(STATUS_ALTITUDE)
    else:
        status, message = STATUS_DONE, status_message(STATUS_DONE)
    n_out = run.time_s.size
    if on_rows is None:
        current_on, duty, energy, amplitude = log_rows(0, n_out)
        columns = flexible_columns(run, loads, current_on, duty, energy, amplitude)
        arrays = node_arrays(run, model, current_on)
    else:
        last = streamed["last_state"]
        sent = streamed["sent"]
        if status == STATUS_INTERRUPTED and last is not None:
            # the rows through the last complete sample, then a checkpoint there for --resume
            flush(_rows(run, sent, last[0]), sent, last[0])
            if checkpoint is not None:
                checkpoint(lambda: full_state(last[1]), True)
        sent = streamed["sent"]
        flush(_rows(run, sent, n_out), sent, n_out)
        columns = _concatenate(streamed["columns"]) if streamed["columns"] else {}
        arrays = _concatenate(streamed["nodes"]) if streamed["nodes"] else {}
        if resume is not None and n_out > 1:
            run = _rows(run, 1, n_out)      # this call's rows: the first one was the checkpoint's
    y = np.hstack([run.cm_position_m, run.cm_velocity_m_s])
    calls = run.load_calls + (int(solver_resume["load_calls"]) if solver_resume is not None else 0)
    return FlexibleTrajectory(run.time_s, y, status, message, calls, wall, columns, arrays, run, com_check)
