"""The point-mass propagator: an integrator registry and the run driver's stepper around it.

``INTEGRATORS`` maps a name to an :class:`Integrator`; each wraps one compiled loop
(physics/kernels/integrators.py) behind the same ``advance`` contract, so a new method is one
kernel and one registry entry. :class:`PointMassStepper` holds an integrator and the output
rows; the run driver (run_driver.drive, which :func:`propagate` calls), not the method, runs it
chunk by chunk, checks the stop conditions, streams the rows, writes checkpoints and turns
SIGINT and SIGTERM into a clean stop that keeps what was computed.
"""
from __future__ import annotations

import numpy as np

from edt_exudyn import constants as C
from edt_exudyn.engine import status as S
from edt_exudyn.errors import CaseError
from edt_exudyn.physics.kernels.dop853_arc import dop853_tableau
from edt_exudyn.physics.kernels.loops import loop_kernel
from edt_exudyn.engine.run_driver import LOCATED, Stepper, StopAltitude, drive


def attitude_of(blocks) -> str:
    """The name of the compiled attitude model that ``blocks`` describe (forces.compose): the
    index's name in the generated dispatch, which forces.compose checks against attitude.ATTITUDES."""
    from edt_exudyn.physics.kernels._generated_attitudes import COMPILED_NAMES
    from edt_exudyn.physics.kernels.layout import BLK_FORCE, FORCE_ATTITUDE
    return COMPILED_NAMES[int(blocks[BLK_FORCE][FORCE_ATTITUDE])]


class Integrator:
    """Base class: holds ``t, y, nfev`` and the step size between chunks. ``loop`` names the
    compiled loop (``module.function`` of physics/kernels/loops.py), compiled for the attitude model
    of ``blocks`` alone when first called."""

    loop = ""
    case_keys: dict = {}     # its own keys ("section.key" -> keys.Key; case.schema), read as self.sim's attributes
    steps_temperature = False     # its loop steps the tether temperature (physics/kernels/thermal_loop.py)

    @classmethod
    def check_case(cls, path, values: dict):
        """The method's own cross-key checks at case load (CaseError): none by default."""

    def __init__(self, t0, y0, blocks, sim, attitude=None):
        self.kernel = loop_kernel(attitude or attitude_of(blocks), self.loop)
        self.t = float(t0)
        self.y = np.array(y0, dtype=np.float64)
        self.blocks = blocks
        self.sim = sim
        self.nfev = 0
        self.h = 0.0

    def advance(self, t_end, out_t, out_y, i_out, stop_alt_m, max_steps):
        status, self.t, self.y, self.h, i_out, nfev = self.kernel(*self._args(t_end, out_t, out_y, i_out,
                                                                              float(stop_alt_m), int(max_steps)))
        self.nfev += nfev
        return status, i_out

    def _args(self, t_end, out_t, out_y, i_out, stop_alt_m, max_steps) -> tuple:
        """The compiled loop's arguments for a chunk (its signature is theirs: compile_loop)."""
        raise NotImplementedError

    def compile_loop(self, output_rows=2):
        """Compile the loop (or load it from numba's cache) for the arguments ``advance`` passes,
        without running it (compilation.py compiles it so in a process of its own)."""
        import numba
        out_t = np.zeros(output_rows)
        out_y = np.zeros((output_rows, self.y.size))
        args = self._args(self.t, out_t, out_y, 1, -np.inf, 16)
        self.kernel.compile(tuple(numba.typeof(a) for a in args))


class Dop853(Integrator):
    """Adaptive 8th-order Dormand-Prince with 7th-order dense output (rtol, atol)."""

    loop = "integrators.dop853"
    steps_temperature = True

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.tableau = dop853_tableau()
        self.h = min(60.0, self.sim.output_step_s)

    def _args(self, t_end, out_t, out_y, i_out, stop_alt_m, max_steps):
        return (self.t, self.y, self.h, t_end, self.sim.rtol, self.sim.atol, out_t, out_y, i_out, stop_alt_m,
                max_steps, self.blocks, self.tableau)


class RK4(Integrator):
    """Classic fixed-step Runge-Kutta of order 4 (step_s)."""

    loop = "integrators.rk4"
    steps_temperature = True
    MAX_STEPS = 1e10            # fixed steps in one run: beyond this a run would take days

    @classmethod
    def check_case(cls, path, values):
        sim = values["simulation"]
        duration_s = sim["duration_days"] * C.SECONDS_PER_DAY
        steps = duration_s / sim["step_s"]
        if steps > cls.MAX_STEPS or duration_s + sim["step_s"] == duration_s:
            raise CaseError(path, "simulation.step_s", f"{steps:.3g} fixed steps over the duration (at most "
                            f"{cls.MAX_STEPS:.0e}; a step below the time's resolution never advances): use a larger step")

    def _args(self, t_end, out_t, out_y, i_out, stop_alt_m, max_steps):
        return (self.t, self.y, self.sim.step_s, t_end, out_t, out_y, i_out, stop_alt_m, max_steps, self.blocks)


class _Adaptive(Integrator):
    """An adaptive compiled loop ``kernel(t, y, h, t_end, rtol, atol, ..., blocks, fixed_step)``."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.h = min(60.0, self.sim.output_step_s)

    def _args(self, t_end, out_t, out_y, i_out, stop_alt_m, max_steps):
        return (self.t, self.y, self.h, t_end, self.sim.rtol, self.sim.atol, out_t, out_y, i_out, stop_alt_m,
                max_steps, self.blocks, False)


class RK45(_Adaptive):
    """Adaptive Dormand-Prince 5(4) with its quartic dense output (rtol, atol; physics/kernels/rk45.py)."""

    loop = "rk45.rk45"
    steps_temperature = True


class Radau(_Adaptive):
    """Implicit Radau IIA of order 5, adaptive (rtol, atol), for stiff cases (physics/kernels/radau.py)."""

    loop = "radau.radau"
    steps_temperature = True


INTEGRATORS = {"dop853": Dop853, "rk4": RK4, "rk45": RK45, "radau": Radau}


def register(name: str, method: type):
    """Add an integrator from its own module: an :class:`Integrator` subclass whose ``loop`` names
    its compiled loop, ``module.function`` (a loop of physics/kernels/ or of the method's own module:
    physics/kernels/loops.loop_kernel compiles it for each attitude model)."""
    if not name.isidentifier() or name in INTEGRATORS:
        raise ValueError(f"integrator name {name!r}: must be a new Python identifier (have {', '.join(INTEGRATORS)})")
    if not (isinstance(method, type) and issubclass(method, Integrator) and method.loop):
        raise ValueError(f"integrator {name!r}: must be an Integrator subclass naming its compiled loop")
    INTEGRATORS[name] = method


def output_times(duration_s, output_step_s):
    n = int(np.floor(duration_s / output_step_s + 1e-9))
    t = np.arange(n + 1) * output_step_s
    if t[-1] < duration_s - 1e-9:
        t = np.append(t, duration_s)
    return t


def run_compiled(ctx, y0, progress, **hooks) -> S.Trajectory:
    """The run of a compiled attitude model (attitude.AttitudeModel.run): :func:`propagate` over
    the case's simulation section, with the run context's (context.RunContext) blocks, floor and
    environment tables, which grow with the run (DensityTables.update). ``hooks``
    (simulation.run_case): on_rows, checkpoint, resume."""
    tables = ctx.tables.update if ctx.tables is not None else None
    return propagate(y0, ctx.blocks, ctx.case.simulation, progress=progress, floor_m=ctx.floor_m, tables=tables,
                     **hooks)


def propagate(y0, blocks, sim, *, progress=None, floor_m=0.0, on_rows=None, checkpoint=None,
              resume=None, tables=None) -> S.Trajectory:
    """Integrate from ``y0`` at t = 0 over ``sim.duration_s`` with ``sim.integrator`` (``sim``: a
    case's typed simulation section, ``case.simulation``): a :class:`PointMassStepper` through
    run_driver.drive, which runs the compiled loop in chunks of about run_driver.CHUNK_WALL_S of
    wall time (the result does not depend on them, physics/kernels/integrators.py).

    Between chunks: ``progress(t_s, y)`` (the time and state reached); ``on_rows(t_rows, y_rows)``
    with the output rows finished since the last call; ``checkpoint(state, now)`` with the
    integrator state (a dict, or a callable returning it: ``t, y, h, nfev, i_out``), which a later
    call continues from as ``resume``. A SIGINT or SIGTERM ends the run with
    ``STATUS_INTERRUPTED`` and the rows so far (interrupt.py). ``tables(t_s, blocks) -> (blocks,
    t_valid_s)`` (environment.DensityTables.update): before each chunk, the blocks with the
    environment tables that hold from t_s until t_valid_s, where the chunk then ends.

    The run stops on the way down at ``max(simulation.stop_altitude_km, floor_m)``: above the
    floor it is the deorbit event (``STATUS_ALTITUDE``), at the floor (the surface, or the lowest
    altitude of the environment models the run uses) an impact (``STATUS_IMPACT``); the compiled
    loop reports a stop on the attitude model's event (the rigid bar's tumble) as
    ``STATUS_TUMBLED``. A located stop's crossing is the last row.
    """
    stop = StopAltitude.of(sim, floor_m)
    stepper = PointMassStepper(y0, blocks, sim, stop.threshold_m, resume)
    return drive(stepper, sim.duration_s, stop, tables=tables, progress=progress, on_rows=on_rows,
                 checkpoint=checkpoint)


class PointMassStepper(Stepper):
    """The compiled models' stepper (run_driver.Stepper): an :class:`Integrator` writing into
    the output rows at ``output_times``, stopping at ``threshold_m`` on the way down."""

    def __init__(self, y0, blocks, sim, threshold_m, resume=None):
        self.out_t = output_times(sim.duration_s, sim.output_step_s)
        self.out_y = np.full((self.out_t.size, y0.size), np.nan)
        self.out_y[0] = y0
        self.method = INTEGRATORS[sim.integrator](0.0, y0, blocks, sim)
        self.i_out = 1
        self.threshold_m = threshold_m
        self.crossing = None          # (t, y) of a located stop after the last output row
        if resume is not None:
            m = self.method
            m.t, m.y, m.h = float(resume["t"]), np.array(resume["y"], dtype=np.float64), float(resume["h"])
            m.nfev = int(resume["nfev"])
            self.i_out = self.rows_sent = int(resume["i_out"])

    @property
    def t_s(self):  # type: ignore[override]   # the protocol's attribute, read from the integrator
        return self.method.t

    @property
    def rows_done(self):  # type: ignore[override]
        return self.i_out + (self.crossing is not None)

    def window(self, tables):
        self.method.blocks, t_valid = tables(self.method.t, self.method.blocks)
        return t_valid

    def advance(self, t_end_s, max_steps):
        m = self.method
        status, self.i_out = m.advance(t_end_s, self.out_t, self.out_y, self.i_out, self.threshold_m, max_steps)
        if status in LOCATED and m.t > self.out_t[self.i_out - 1]:
            # the crossing itself is the last row: deorbit time is read off the output
            self.crossing = (m.t, m.y.copy())
        return status

    def rows(self, i, j):
        t, y = self.out_t[i:min(j, self.i_out)], self.out_y[i:min(j, self.i_out)]
        if j > self.i_out:
            assert self.crossing is not None      # the only row past i_out
            t, y = np.append(t, self.crossing[0]), np.vstack([y, self.crossing[1][None, :]])
        return t, y

    def progress_state(self):
        return self.method.y

    def state_for_checkpoint(self):
        m = self.method
        return {"t": m.t, "y": m.y.copy(), "h": m.h, "nfev": m.nfev, "i_out": self.i_out}

    def trajectory(self, status, message, wall_s, streamed):
        t, y = self.rows(0, self.rows_done)
        return S.Trajectory(t, y, status, message, self.method.nfev, wall_s)
