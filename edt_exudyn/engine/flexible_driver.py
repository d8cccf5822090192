"""The flexible tether as a run mode: ``tether.attitude = "lumped_mass" | "ancf"``.

``run_flexible(ctx, y0)`` (ctx: the run's context.RunContext) builds the exudyn system from the
case (model.py) into a :class:`FlexibleStepper` (solve.TetherStepper with the libration switch,
control.py, and the bodies' torques, bodies.py, evaluated at every step), runs it through the
one run driver (run_driver.drive: chunks, stops, interrupts, streaming, checkpoints, messages)
and returns a :class:`~edt_exudyn.engine.status.Trajectory` (``t_s``, ``y`` the centre-of-mass state,
``status``, ``message``, ``nfev``, ``wall_s``, ``columns``, ``arrays`` saved as nodes.npz,
``details`` the solve.TetherRun).

Solver (``simulation.flex_solver``, default ``generalized_alpha``): implicit at
``simulation.flex_step_s`` (0: in the centre-of-mass frame a fraction of the period of the fastest rotation the loads
drive, at most 20 s, ``frame_step_choice`` and physics/tether/step_rule.py; inertial 0.5 s; explicit solvers: 0 is
the stable step; summary.json's ``flex_step`` says which) with spectral radius
``simulation.flex_spectral_radius`` (unset: 0.6 for the chain, 1.0 for ANCF, solve.py), full Newton; the chain is tension-only under every
solver (tension.py). The run is sampled every ``simulation.output_step_s``, shortened if needed so
that the samples end at the duration; ``simulation.stop_altitude_km`` (and the models' floor) is
checked on the centre of mass at every output step (``FlexibleStepper.checks``). Ctrl-C ends the
run cleanly with what was computed.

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
as the run goes, and at each chunk a checkpoint is written when due (run_driver.drive), holding
the exudyn solver state at the last output sample on generalized-alpha (solve.TetherStepper.solver_state;
during a slack episode on RK44 the row before it, from which a resumed run meets the same slack again;
with the switches so far and the taut hold's back-off), the loads'
state (current switch, OML warm start), the libration switch's state (current factor, hysteresis
mode, duty sums), with tether.thermal the element temperatures (physics/tether/thermal_elements.py), and the
nodes.npz arrays so far; the environment tables' windows are functions of the time, rebuilt on resume. A
resumed generalized-alpha run repeats the uninterrupted one bit for bit from most rows, and
within round-off (~1e-14 of the orbit radius) from others (tests/test_resume.py).
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from edt_exudyn import constants as C
from edt_exudyn.physics.current_laws import libration_control
from edt_exudyn.physics.kernels.forces import geodetic_position
from edt_exudyn.physics.kernels.frames import osculating_elements
from edt_exudyn.physics.kernels.layout import BLK_FORCE, FORCE_GMST0, FORCE_OMEGA
from edt_exudyn.physics.kernels.status import (STATUS_ALTITUDE, STATUS_BROKEN, STATUS_NOT_FINITE, STATUS_OML_FAILED,
                                              STATUS_UNPHYSICAL)
from edt_exudyn.engine.run_driver import StopAltitude, drive
from edt_exudyn.physics.kernels.tether_loads import D_IAV, D_LSTAR, L_ENERGY, L_MEAN_MOTION, S_CURRENT_ON
from edt_exudyn.engine.status import Trajectory, message as status_message
from edt_exudyn.physics.tether.columns import flexible_columns, node_arrays
from edt_exudyn.physics.tether.consistency import ComConsistency, LoadResultant
from edt_exudyn.physics.tether.control import LibrationSwitch, amplitude_of_energy_deg
from edt_exudyn.physics.tether.model import build_case_system
from edt_exudyn.physics.tether import step_rule
from edt_exudyn.physics.tether.relative_frame import RELATIVE_STEP_S, check_frame
from edt_exudyn.physics.tether.thermal_elements import element_temperatures, rest_lengths
from edt_exudyn.engine.flexible_solver import IMPLICIT_STEP_S, TetherStepper

ENERGY_BOUND = 50.0      # internal energy / (I n^2) beyond which a run is unphysical (module docstring)
FLUSH_WALL_S = 1.0       # wall time between streamed chunks of rows
# a tension-only chain on generalized-alpha that goes slack continues on this explicit solver
# (solve.TetherStepper._switch_to_explicit; docs/flexible-convergence.md, "Slack and snap")
SLACK_SOLVER = "rk44"
SWITCH_FIELDS = ("factor", "t_prev", "sums", "state", "measure", "_last")


@dataclasses.dataclass
class FlexibleTrajectory(Trajectory):
    """status.Trajectory with ``run`` (the solve.TetherRun, also ``details``) and ``consistency``
    (the consistency.ComConsistency that checked the run, None when off: its max_deviation_m)."""

    consistency: object = None
    solver_switch: dict = None       # solve.TetherStepper's: the run's first change of solver (a slack tether)
    solver_switches: list = None     # every change of solver, in order (to the slack solver and back)
    step: dict = None                # the integration step and where it came from (FlexibleStepper.step_choice)

    @property
    def summary_fields(self):
        """summary.json's ``flex_solver_switch`` (the first switch: when, from and to which solver, and
        why; null: none), ``flex_solver_switches`` (all of them, in order) and ``flex_step`` (the step the run
        started with and its source: the case's, the frame's rule with its libration rate, or the solver's)."""
        return {"flex_solver_switch": self.solver_switch, "flex_solver_switches": list(self.solver_switches or []),
                "flex_step": self.step}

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


def _copied(value):
    return value.copy() if isinstance(value, np.ndarray) else value


@dataclasses.dataclass(frozen=True)
class ResultantPrefix:
    """The loads' resultant (consistency.LoadResultant) in a rollback at a step's start between the rows:
    the count of its knots then and its next recording time. Until the next row's checks take them its
    knots are only appended to, so the first ``knots`` are those it had (a count, not a copy at every
    step's start)."""
    knots: int
    next_s: float

    @classmethod
    def of(cls, resultant):
        return cls(len(resultant.times), resultant.next_s)

    def restore(self, resultant, times, forces):
        """Put it back into ``resultant`` from ``times``, ``forces``: its knots before the rollback's restore."""
        resultant.times, resultant.forces, resultant.next_s = times[:self.knots], forces[:self.knots], self.next_s


@dataclasses.dataclass(frozen=True)
class ResultantCopy:
    """The loads' resultant in a rollback at a row (after its checks): a copy of its knots and its next
    recording time (a rollback at a switch back's grid point takes this form too)."""
    times: tuple
    forces: tuple
    next_s: float

    @classmethod
    def of(cls, resultant):
        return cls(tuple(resultant.times), tuple(resultant.forces), resultant.next_s)

    def restore(self, resultant, times=None, forces=None):
        resultant.times, resultant.forces, resultant.next_s = list(self.times), list(self.forces), self.next_s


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
    from edt_exudyn.errors import CaseError
    from edt_exudyn.engine.flexible_solver import stable_step_s
    stable = stable_step_s(tether, solver)
    if step_s > stable:
        raise CaseError(case.path, "simulation.flex_step_s",
                        f"{step_s:g} s is above the stable step of the explicit solver {solver!r} for this tether "
                        f"({stable:.3g} s, from its highest axial frequency): use 0 (the stable step), a smaller "
                        "step, or simulation.flex_solver = \"generalized_alpha\"")


def run_flexible(ctx, y0, progress=None, *, exact_fields=False, solver=None, step_s=None,
                 duration_s=None, output_step_s=None, on_rows=None, checkpoint=None, resume=None,
                 **solver_options):
    """Run a case with the flexible tether; returns a ``FlexibleTrajectory``: a
    :class:`FlexibleStepper` through run_driver.drive.

    ``ctx`` the run's context.RunContext (context.build_context(case): the case, its blocks, the
    environment tables that grow with the run, the floor), ``y0`` (6,) the centre of mass's initial
    inertial state, ``progress(t_s)`` after every chunk of steps. solver, step_s, duration_s,
    output_step_s override the case's simulation.flex_solver, flex_step_s, duration_days and
    output_step_s (benchmarks); solver_options go to solve.TetherStepper (spectral_radius,
    newton_jacobian, newton_tolerance). Below ``ctx.floor_m`` (the surface or the environment tables' floor) the run
    stops as an impact.

    ``on_rows(t_rows, y_rows, columns)`` takes the rows in chunks as they are computed (the
    returned trajectory then holds only this call's rows), ``checkpoint(state, now)`` a state
    that ``resume`` continues from (module docstring).
    """
    stop = StopAltitude.of(ctx.case.simulation, ctx.floor_m)
    stepper = FlexibleStepper(ctx, y0, stop.threshold_m, exact_fields=exact_fields, solver=solver, step_s=step_s,
                              duration_s=duration_s, output_step_s=output_step_s, resume=resume,
                              streaming=on_rows is not None, **solver_options)
    if callable(getattr(progress, "write", None)):
        stepper.notify = progress.write      # a line above the CLI's progress bar
    choice = stepper.step_choice
    if choice.get("rule_step_s", math.inf) < choice.get("cap_s", 0.0):     # the rule shortened the frame's step
        stepper.notify(f"flexible tether: generalized-alpha at {stepper.implicit_setup[1]:.3g} s in the centre-of-mass "
                       f"frame (the step rule, step_rule.py: the loads can drive a rotation of period "
                       f"{choice['libration_period_s']:.4g} s, Lorentz torque scale {choice['lorentz_torque_scale_N_m']:.3g} "
                       f"N m; at most {choice['cap_s']:g} s; simulation.flex_step_s sets another)")
    return drive(stepper, stepper.end_s, stop, tables=ctx.tables, progress=progress, on_rows=on_rows,
                 checkpoint=checkpoint)


def _solve_options(sim, solver, step_s, duration_s, output_step_s, options):
    """The case's simulation section with the caller's overrides: (duration, output step, options)."""
    options = dict(options, solver=sim.flex_solver if solver is None else solver)
    if step_s is None:
        step_s = sim.flex_step_s if sim.flex_step_s > 0.0 else None
    options["step_s"] = step_s
    if sim.flex_spectral_radius is not None:       # unset: solve.TetherStepper's per discretisation
        options.setdefault("spectral_radius", sim.flex_spectral_radius)
    duration_s = sim.duration_s if duration_s is None else duration_s
    output_step_s = sim.output_step_s if output_step_s is None else output_step_s
    # uniform samples that end at the duration: the step shrinks to duration / ceil(duration / step)
    return duration_s, duration_s / math.ceil(duration_s / output_step_s - 1e-9), options


def frame_step_choice(case, model, y0):
    """generalized-alpha's default step (s) in the centre-of-mass frame for ``case`` (its tether ``model``, the
    centre of mass's initial state ``y0``) and what it came from: step_rule.py's step for the fastest rotation
    the loads drive (the gravity gradient, and the Lorentz torque's scale at perigee with the ohmic-limit
    current or the law's cap), a fixed phase error per orbit, at most RELATIVE_STEP_S."""
    r, v = np.asarray(y0[:3], dtype=float), np.asarray(y0[3:6], dtype=float)
    mu = C.MU_EARTH_M3_S2
    semi_major, eccentricity = osculating_elements(r, v, mu)[:2]
    perigee = semi_major * (1.0 - eccentricity)
    momentum = math.sqrt(mu * semi_major * (1.0 - eccentricity ** 2))
    e = case.electric
    cap = e.current_limit_A if e.control == "current_limit" and e.current_limit_A > 0.0 else math.inf
    torque = (step_rule.lorentz_torque_scale_N_m(model, perigee, momentum / perigee, case.tether.conductivity_S_m, cap)
              if case.perturbations.lorentz else 0.0)
    n = math.sqrt(mu / semi_major ** 3)
    rate = step_rule.libration_rate_rad_s(model, n, torque)
    step = step_rule.frame_step_s(rate, n, RELATIVE_STEP_S)
    return step, {"source": "centre-of-mass frame rule (step_rule.py)", "libration_rate_rad_s": rate,
                  "libration_period_s": 2.0 * math.pi / rate, "lorentz_torque_scale_N_m": torque,
                  "mean_motion_rad_s": n, "phase_error": step_rule.PHASE_ERROR, "cap_s": RELATIVE_STEP_S,
                  "rule_step_s": step}


def _step_choice(case, model, frame, y0, options):
    """The step to ask the solver for (None: its own default) and its source for the summary: the case's
    simulation.flex_step_s wins; generalized-alpha in the frame takes frame_step_choice."""
    if options["step_s"] is not None:
        return options["step_s"], {"source": "simulation.flex_step_s"}
    if options["solver"] != "generalized_alpha":
        return None, {"source": f"{options['solver']}'s stable step"}
    if frame is None:
        return None, {"source": f"the inertial formulation's {IMPLICIT_STEP_S:g} s"}
    return frame_step_choice(case, model, y0)


def _slack_solver(options, frame):
    """SLACK_SOLVER for a run at generalized-alpha's default step or below (its formulation's: the
    centre-of-mass frame's RELATIVE_STEP_S, the inertial IMPLICIT_STEP_S); None (no switch) for a
    longer step asked for: its rows before the slack would be garbage, so its stops stand."""
    step_s, default_s = options["step_s"], IMPLICIT_STEP_S if frame is None else RELATIVE_STEP_S
    return SLACK_SOLVER if step_s is None or step_s <= default_s else None


class FlexibleStepper(TetherStepper):
    """The flexible tether's run_driver.Stepper: solve.TetherStepper over the case's exudyn
    system (model.build_case_system) with the libration switch (control.py) as a step hook.

    Its per-sample ``checks`` (solve.TetherStepper), in order: :meth:`measure` (the libration
    switch's measure and the logged current, duty and energy: never a stop), then the OML solve
    (:meth:`check_oml`), the breaking load (:meth:`check_breaking`), the internal-energy bound
    (:meth:`check_energy`), the centre of mass's consistency and the stop altitude
    on the centre of mass (:meth:`check_altitude`). A further check is one more entry in the list.
    Rows are handed on with the model's columns (columns.py) and nodes.npz arrays; a checkpoint
    holds the solver state, the loads' and the switch's state and the arrays so far (module
    docstring), taken at every output sample when ``streaming``.
    """

    flush_wall_s = FLUSH_WALL_S

    def __init__(self, ctx, y0, threshold_m, *, exact_fields=False, solver=None, step_s=None, duration_s=None,
                 output_step_s=None, resume=None, streaming=False, **solver_options):
        case, blocks, tables = ctx.case, ctx.blocks, ctx.tables
        duration_s, self.dt, options = _solve_options(case.simulation, solver, step_s, duration_s, output_step_s,
                                                      solver_options)
        self.model, mbs, handles, loads = build_case_system(case, blocks, np.asarray(y0, dtype=float)[:6],
                                                            exact_fields=exact_fields, tables=tables)
        _check_explicit_step(case, handles.model, options["solver"], options["step_s"])
        options["step_s"], self.step_choice = _step_choice(case, handles.model, handles.frame, y0, options)
        self.loads, self.threshold_m, self.fb, self.streaming = loads, threshold_m, blocks[BLK_FORCE], streaming
        e = case.electric
        switch = self.switch = LibrationSwitch(loads, libration_control(case), e.current_ramp_s)
        self.thermal = element_temperatures(case, loads)       # tether.thermal: thermal_elements.py, or None
        self.resumed_calls, solver_resume = 0, None
        self.nodes, self.columns, self.snapshot, self.windowed = [], [], None, None
        if resume is not None:
            solver_resume = self._restore(resume)
        k0 = 0 if solver_resume is None else int(solver_resume["k"])
        if tables is not None:
            loads.blocks = tables.update(k0 * self.dt, loads.blocks, (k0 + 1) * self.dt)[0]
        self.log = {"current_on": [], "duty": [], "energy": []}
        tolerance_m = case.simulation.flex_com_tolerance_m
        # the guard's reference takes the loads' resultant at the steps, not only at the rows (consistency.py)
        resultant = LoadResultant(loads) if tolerance_m > 0 and loads.active else None
        hooks = ((switch,) if switch.enabled else ()) + ((resultant,) if resultant is not None else ())
        hooks += (self.thermal,) if self.thermal is not None else ()
        super().__init__(mbs, handles, duration_s, self.dt, step_hooks=hooks,
                         resume=solver_resume, stop_on_error=True, slack_solver=_slack_solver(options, handles.frame), **options)
        self.com_check = (ComConsistency(blocks, self.model, loads, tolerance_m, resultant=resultant)
                          if tolerance_m > 0 else None)
        expansion = rest_lengths(case, self) if self.thermal is not None else None
        if expansion is not None:        # tether.thermal_expansion: at the (restored) temperatures from here on
            self.thermal.expand(expansion)
        self.breaking_load_N = case.tether.breaking_load_N
        self.checks = [self.measure, self.check_oml, self.check_breaking, self.check_energy, self.check_consistency,
                       self.check_altitude]
        if self.thermal is not None:
            self.checks.insert(self.checks.index(self.check_oml) + 1, self.check_temperature)
        if handles.frame is not None:      # relative coordinates: their centre of mass stays at the frame's origin
            self.checks.insert(self.checks.index(self.check_consistency), self.check_frame)
        if resume is not None and "switches_json" in resume:      # a checkpoint after slack episodes
            self.solver_switches = json.loads(str(resume["switches_json"]))
            self.solver_switch = self.solver_switches[0]
            self.episode.restore_backoff(resume["slack_backoff"])

    def _restore(self, resume):
        """The loads and the switch as they were at the checkpoint; the solver's part of it."""
        self.loads.state[:] = resume["loads_state"]
        for name in SWITCH_FIELDS:
            value = resume["switch_" + name]
            setattr(self.switch, name, tuple(value.tolist()) if name == "_last" else
                    (float(value) if np.ndim(value) == 0 else np.array(value)))
        self.rows_sent = 1          # a resumed run's first sample is the checkpoint's row
        self.nodes.append({k[len("nodes_"):]: v for k, v in resume.items() if k.startswith("nodes_")})
        solver_resume = {k[len("solver_"):]: v for k, v in resume.items() if k.startswith("solver_")}
        self.resumed_calls = int(solver_resume["load_calls"])
        if self.thermal is not None:
            self.thermal.restore({k[len("thermal_"):]: v for k, v in resume.items() if k.startswith("thermal_")})
        return solver_resume

    def window(self, tables):
        # the environment tables grow with the run: at each output sample, cover the next output step
        if self.done == 0 and self.windowed != self.k:
            self.windowed = self.k
            t_s = self.k * self.dt
            self.loads.blocks = tables.update(t_s, self.loads.blocks, t_s + self.dt)[0]
        return math.inf

    def measure(self, sample):
        index = self.handles.ode2_index
        q = self.mbs.systemData.GetODE2Coordinates()[index]
        q_t = self.mbs.systemData.GetODE2Coordinates_t()[index]
        x, v = self.loads.points(q, q_t)
        measure = self.switch.measure_points(x, v)
        self.measured = (x, v, measure)
        if self.thermal is not None:     # the element temperatures at the sample (the next step's hook: no-op)
            self.thermal.advance(sample.time_s, q, q_t)
            self.thermal.record()
        on = self.loads.state[S_CURRENT_ON]
        duty = self.switch.duty_since_last()
        self.log["energy"].append(measure[L_ENERGY])
        self.log["current_on"].append(on)
        self.log["duty"].append(on if math.isnan(duty) else duty)

    def check_oml(self, sample):
        diag = self.loads.diag
        if math.isnan(diag[D_IAV]) or math.isnan(diag[D_LSTAR]):
            # the last load evaluation's segment-wise OML solve failed (a NaN current or length
            # scale; the segment solver turns a NaN length scale into zero current, not a result)
            return STATUS_OML_FAILED, (f"{status_message(STATUS_OML_FAILED)} by t = {sample.time_s:.6g} s "
                                       f"(i_av {diag[D_IAV]:.6g}, L* {diag[D_LSTAR]:.6g} m)")
        return None

    def check_temperature(self, sample):
        """Non-finite element temperatures (tether.thermal) stop the run; the row is not kept."""
        if np.all(np.isfinite(self.thermal.T)):
            return None
        return STATUS_UNPHYSICAL, (f"the element temperatures are not finite at t = {sample.time_s:.6g} s "
                                   f"(heat input {self.thermal.Q.tolist()} W/m)")

    def check_breaking(self, sample):
        """A tension above tether.breaking_load_N at an output sample breaks the tether (kept row)."""
        peak = float(np.max(sample.tension_N)) if np.size(sample.tension_N) else 0.0
        if self.breaking_load_N > 0.0 and peak > self.breaking_load_N:
            return STATUS_BROKEN, (f"{status_message(STATUS_BROKEN)} at t = {sample.time_s:.6g} s (largest element "
                                   f"tension {peak:.6g} N, breaking load {self.breaking_load_N:g} N)")
        return None

    def check_energy(self, sample):
        x, v, measure = self.measured
        model = self.model
        ratio = internal_energy_ratio(x, v, self.loads.mass, sample.tension_N, model.element_length_m,
                                      model.axial_stiffness_N, measure[L_MEAN_MOTION])
        if not ratio <= ENERGY_BOUND:
            return STATUS_UNPHYSICAL, (f"the tether left its physical bounds at t = {sample.time_s:.6g} s (internal "
                                       f"energy {ratio:.3g} I n^2, above {ENERGY_BOUND:g} I n^2: kinetic relative to "
                                       "the centre of mass plus elastic): the step is probably too large for the "
                                       "dynamics (simulation.flex_step_s)")
        return None

    def check_consistency(self, sample):
        """The centre of mass against an independently integrated point-mass orbit (consistency.py)."""
        if self.com_check is None:
            return None
        x, v, _ = self.measured
        return self.com_check.check(sample.time_s, sample.cm_position_m, sample.cm_velocity_m_s, (x, v))

    def check_frame(self, sample):
        """sum m_i x_i ~ 0 in the centre-of-mass frame (relative_frame.check_frame)."""
        return check_frame(self.handles.frame, sample.cm_position_m, sample.time_s)

    def check_altitude(self, sample):
        theta = self.fb[FORCE_GMST0] + self.fb[FORCE_OMEGA] * sample.time_s
        altitude = geodetic_position(np.ascontiguousarray(sample.cm_position_m), theta, self.fb)[2]
        return (STATUS_ALTITUDE, None) if altitude < self.threshold_m else None

    def _sampled(self, raw):
        status = super()._sampled(raw)
        # a row on the run's own solver (before any slack episode, or after the switch back); the slack
        # solver's rows are not: resumed from the last row before an episode, the run meets it again
        if status is None and self.streaming and self.k > self.k0 and not self.episode.on_slack_solver:
            self.snapshot = self._snapshot()
        return status

    def rollback_state(self, done=0, in_step=False):
        state = super().rollback_state(done, in_step)
        # the switch's fields are floats, tuples of floats and flat arrays (control.LibrationSwitch): a
        # copy of each, not a deepcopy (this runs at every step's start)
        state.update(loads_state=self.loads.state.copy(),
                     **{"switch_" + name: _copied(getattr(self.switch, name)) for name in SWITCH_FIELDS})
        state["thermal"] = self.thermal.state() if self.thermal is not None else None
        resultant = self.com_check.resultant if self.com_check is not None else None
        if in_step:
            # a step's start between the rows (solve.TetherStepper._grid_point, at every step): the checks'
            # records are the row's (taken there), the loads' resultant its knots so far (in time order)
            row = self.rollback
            state.update(log_rows=row["log_rows"], com_check=row["com_check"],
                         resultant=None if resultant is None else ResultantPrefix.of(resultant))
            return state
        # a row undone after its checks (solve.TetherStepper._retake_after_slack): their records too
        state["log_rows"] = {name: len(values) for name, values in self.log.items()}
        state["com_check"] = self.com_check.state() if self.com_check is not None else None
        state["resultant"] = ResultantCopy.of(resultant) if resultant is not None else None
        return state

    def restore_rollback(self, state):
        # checkpoints hold a generalized-alpha row: none is written on the slack solver, and a run
        # resumed from the last one before the episode meets the same slack and switches again
        self.snapshot = None
        self.loads.state[:] = state["loads_state"]
        for name in SWITCH_FIELDS:
            setattr(self.switch, name, _copied(state["switch_" + name]))
        for name, rows in state["log_rows"].items():
            del self.log[name][rows:]
        if self.com_check is not None:
            resultant = self.com_check.resultant
            kept = (list(resultant.times), list(resultant.forces)) if resultant is not None else None
            self.com_check.restore(state["com_check"])      # clears the resultant's knots
            if state["resultant"] is not None:
                state["resultant"].restore(resultant, *kept)
        if state["thermal"] is not None:
            self.thermal.restore(state["thermal"])

    def _snapshot(self):
        """Everything that evolves between steps, at the current output sample."""
        state = {"loads_state": self.loads.state.copy()}
        state.update({"switch_" + name: np.array(getattr(self.switch, name), dtype=float) for name in SWITCH_FIELDS})
        state.update({"solver_" + key: value for key, value in self.solver_state().items()})
        if self.solver_switches:     # the episodes so far, for the resumed run's summary, and the taut hold's back-off
            state["switches_json"] = np.str_(json.dumps(self.solver_switches))
            state["slack_backoff"] = self.episode.backoff_fields()
        if self.thermal is not None:
            state.update({"thermal_" + key: value for key, value in self.thermal.state().items() if key != "rows"})
        return state

    @property
    def checkpoint_ready(self):
        return self.snapshot is not None

    def state_for_checkpoint(self):
        state = dict(self.snapshot, t=float(self.snapshot["solver_k"]) * self.dt)
        state.update({"nodes_" + key: value for key, value in _concatenate(self.nodes).items()})
        return state

    def _log_rows(self, i, j):
        def per_row(name, fill):
            # every sample is measured but, after a stop request inside the loads, the last one
            a = np.asarray(self.log[name][i:j], dtype=float)
            last = a[-1] if a.size else (self.log[name][-1] if self.log[name] else fill)
            return np.r_[a, np.full(j - i - a.size, last)]
        energy = per_row("energy", math.nan)
        return per_row("current_on", 1.0), per_row("duty", 1.0), energy, amplitude_of_energy_deg(energy)

    def _columns(self, run, i, j):
        """(columns, nodes.npz arrays) of the rows i..j-1 held in ``run``; with tether.thermal each
        row's OML solve at its element temperatures and the thermal columns (thermal_elements.py)."""
        current_on, duty, energy, amplitude = self._log_rows(i, j)
        if self.thermal is None:
            return (flexible_columns(run, self.loads, current_on, duty, energy, amplitude),
                    node_arrays(run, self.model, current_on))
        try:
            cols = flexible_columns(run, self.loads, current_on, duty, energy, amplitude,
                                    before_row=lambda k: self.thermal.at_row(i + k))
        finally:
            self.thermal.now()
        cols.update(self.thermal.columns(i, j))
        arrays = node_arrays(run, self.model, current_on)
        arrays["element_temperature_K"] = self.thermal.rows_between(i, j)
        return cols, arrays

    def rows(self, i, j):
        run = self.run(i, j)
        cols, arrays = self._columns(run, i, j)
        self.columns.append(cols)
        self.nodes.append(arrays)
        return run.time_s, np.hstack([run.cm_position_m, run.cm_velocity_m_s]), cols

    def advance(self, t_end_s, max_steps):
        status = super().advance(t_end_s, max_steps)
        if (status < 0 and status != STATUS_NOT_FINITE and self.stop_reason.startswith("error")
                and not math.isfinite(self.loads.diag[D_IAV])):
            return STATUS_OML_FAILED     # the solve failed on a non-finite current: that is the cause
        return status

    def detail(self, status):
        if status == STATUS_OML_FAILED and self.stop_reason.startswith("error"):
            # the last load evaluation's OML solve gave a non-finite current: the cause of the failure
            t_s = (self.k0 + len(self.samples) - 1) * self.dt
            return (f"{status_message(STATUS_OML_FAILED)} (a non-finite current) after t = {t_s:.6g} s; "
                    f"the rows up to there are kept ({self.stop_reason})")
        return super().detail(status)

    def trajectory(self, status, message, wall_s, streamed):
        run = super().trajectory(status, message, wall_s, streamed)
        n_out = run.time_s.size
        if not streamed:
            columns, arrays = self._columns(run, 0, n_out)
        else:
            columns = _concatenate(self.columns) if self.columns else {}
            arrays = _concatenate(self.nodes) if self.nodes else {}
            if self.rows_sent and n_out > 1:
                run = _rows(run, 1, n_out)      # this call's rows: the first one was the checkpoint's
        y = np.hstack([run.cm_position_m, run.cm_velocity_m_s])
        return FlexibleTrajectory(run.time_s, y, status, message, run.load_calls + self.resumed_calls, wall_s,
                                  columns, arrays, run, self.com_check, self.solver_switch, self.solver_switches,
                                  dict(self.step_choice, step_s=self.implicit_setup[1]))
