"""The point-mass propagator: an integrator registry and the driver around it.

``INTEGRATORS`` maps a name to an :class:`Integrator`; each wraps one compiled loop
(kernels/integrators.py) behind the same ``advance`` contract, so a new method is one
kernel and one registry entry. The driver (:func:`propagate`), not the method, samples
the output every ``output_step_s``, checks the stop conditions and turns SIGINT and SIGTERM
into a clean stop: it calls the compiled loop chunk by chunk and keeps what was computed.
"""
from __future__ import annotations

import functools
import time

import numpy as np

from . import status as S
from .interrupt import stop_requests
from .kernels import integrators as K
from .kernels.loops import loop_kernel

STATUS_INTERRUPTED = S.STATUS_INTERRUPTED
MESSAGES = dict(S.MESSAGES)
CHUNK_WALL_S = 0.2       # wall time per compiled chunk: signals are acted on within about this


@functools.lru_cache(maxsize=1)
def _dop853_tableau():
    # the published Dormand-Prince 8(5,3) coefficients (Hairer, Norsett & Wanner), shipped in
    # data/ (scipy keeps them in a private module that may move); read once per process: the
    # read cost ~1 ms, 15 % of a 5-day Kepler run (the arrays are only read by the kernels)
    from importlib import resources
    with resources.files("edt_exudyn.data").joinpath("dop853_tableau.npz").open("rb") as fh:
        d = np.load(fh)
        return K.Dop853Tableau(*(np.ascontiguousarray(d[k], dtype=np.float64) for k in K.Dop853Tableau._fields))


def attitude_of(blocks) -> str:
    """The name of the compiled attitude model that ``blocks`` describe (forces.compose): the
    index's name in the generated dispatch, which forces.compose checks against attitude.ATTITUDES."""
    from .kernels._generated_attitudes import COMPILED_NAMES
    from .kernels.layout import BLK_FORCE, FORCE_ATTITUDE
    return COMPILED_NAMES[int(blocks[BLK_FORCE][FORCE_ATTITUDE])]


class Integrator:
    """Base class: holds ``t, y, nfev`` and the step size between chunks. ``loop`` names the
    compiled loop (``module.function`` of kernels/loops.py), compiled for the attitude model
    of ``blocks`` alone when first called."""

    loop = ""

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

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.tableau = _dop853_tableau()
        self.h = min(60.0, self.sim.output_step_s)

    def _args(self, t_end, out_t, out_y, i_out, stop_alt_m, max_steps):
        return (self.t, self.y, self.h, t_end, self.sim.rtol, self.sim.atol, out_t, out_y, i_out, stop_alt_m,
                max_steps, self.blocks, self.tableau)


class RK4(Integrator):
    """Classic fixed-step Runge-Kutta of order 4 (step_s)."""

    loop = "integrators.rk4"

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
    """Adaptive Dormand-Prince 5(4) with its quartic dense output (rtol, atol; kernels/rk45.py)."""

    loop = "rk45.rk45"


class Radau(_Adaptive):
    """Implicit Radau IIA of order 5, adaptive (rtol, atol), for stiff cases (kernels/radau.py)."""

    loop = "radau.radau"


INTEGRATORS = {"dop853": Dop853, "rk4": RK4, "rk45": RK45, "radau": Radau}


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
    case's typed simulation section, ``case.simulation``).

    The compiled loop runs in chunks of about ``CHUNK_WALL_S`` of wall time (a number of
    steps, adapted as the run goes: the result does not depend on it, kernels/integrators.py).
    Between chunks: ``progress(t_s, y)`` (the time and state reached); ``on_rows(t_rows, y_rows)`` with the output rows finished
    since the last call; ``checkpoint(state)`` with the integrator state (a dict: ``t, y, h, nfev,
    i_out``), which a later call continues from as ``resume``. A SIGINT or SIGTERM ends the run
    with ``STATUS_INTERRUPTED`` and the rows so far (interrupt.py). ``tables(t_s, blocks) ->
    (blocks, t_valid_s)`` (environment.DensityTables.update): before each chunk, the blocks with
    the environment tables that hold from t_s until t_valid_s, where the chunk then ends.

    The run stops on the way down at ``max(simulation.stop_altitude_km, floor_m)``: above the
    floor it is the deorbit event (``STATUS_ALTITUDE``), at the floor (the surface, or the lowest
    altitude of the environment models the run uses) an impact (``STATUS_IMPACT``); the compiled
    loop reports a stop on the attitude model's event (the rigid bar's tumble) as
    ``STATUS_TUMBLED``.
    """
    duration_s = sim.duration_s
    out_t = output_times(duration_s, sim.output_step_s)
    out_y = np.full((out_t.size, y0.size), np.nan)
    out_y[0] = y0
    method = INTEGRATORS[sim.integrator](0.0, y0, blocks, sim)
    i_out = 1
    if resume is not None:
        method.t, method.y, method.h = float(resume["t"]), np.array(resume["y"], dtype=np.float64), float(resume["h"])
        method.nfev = int(resume["nfev"])
        i_out = int(resume["i_out"])
    stop_alt_m = sim.stop_altitude_m if sim.stop_altitude_m > 0 else -np.inf
    impact = floor_m > stop_alt_m
    threshold_m = max(stop_alt_m, floor_m)
    i_sent = i_out if resume is not None else 0
    status = K.STATUS_PAUSED
    t_cross = None
    max_steps = 64
    wall0 = time.perf_counter()
    with stop_requests() as stop:
        while True:
            t_end = duration_s
            if tables is not None:
                method.blocks, t_valid = tables(method.t, method.blocks)
                t_end = min(duration_s, t_valid)
            c0 = time.perf_counter()
            status, i_out = method.advance(t_end, out_t, out_y, i_out, threshold_m, max_steps)
            if status == K.STATUS_DONE and method.t < duration_s:
                status = K.STATUS_PAUSED        # at the end of the tables' window, not of the run
            dt = time.perf_counter() - c0
            # the next chunk's steps from this one's speed, within a factor of 4 per chunk
            max_steps = int(min(max(max_steps * min(4.0, max(0.25, CHUNK_WALL_S / max(dt, 1e-6))), 16), 10**7))
            if status in (K.STATUS_ALTITUDE, S.STATUS_TUMBLED):     # a located stop (stop_status)
                t_cross = method.t
                if impact and status == K.STATUS_ALTITUDE:
                    status = S.STATUS_IMPACT
            elif status == K.STATUS_PAUSED and stop:
                status = STATUS_INTERRUPTED
            if on_rows is not None and i_out > i_sent:
                on_rows(out_t[i_sent:i_out], out_y[i_sent:i_out])
                i_sent = i_out
            if progress is not None:
                progress(method.t, method.y)
            if checkpoint is not None and status in (K.STATUS_PAUSED, STATUS_INTERRUPTED):
                # an interrupted run saves where it stopped, so that --resume continues from there
                checkpoint({"t": method.t, "y": method.y.copy(), "h": method.h, "nfev": method.nfev, "i_out": i_out},
                           status == STATUS_INTERRUPTED)
            if status != K.STATUS_PAUSED:
                break
    wall = time.perf_counter() - wall0
    t_rec = out_t[:i_out]
    y_rec = out_y[:i_out]
    if t_cross is not None and (t_rec.size == 0 or t_cross > t_rec[-1]):
        # the crossing itself is the last row: deorbit time is read off the output
        t_rec = np.append(t_rec, t_cross)
        y_rec = np.vstack([y_rec, method.y[None, :]])
        if on_rows is not None:
            on_rows(t_rec[-1:], y_rec[-1:])
    message = MESSAGES[status]
    if status == S.STATUS_IMPACT:
        message = (f"impact: the orbit reached the Earth's surface at t = {t_rec[-1]:.6g} s" if floor_m <= 0.0 else
                   f"impact: the orbit fell to {floor_m / 1e3:g} km, the lowest altitude of the environment models, "
                   f"at t = {t_rec[-1]:.6g} s")
    elif status in (S.STATUS_STEP_TOO_SMALL, S.STATUS_NOT_FINITE, S.STATUS_NOT_FINITE_FORCE):
        message += f" at t = {method.t:.6g} s"
    elif status == S.STATUS_OML_FAILED:
        message += f" (a non-finite current) at t = {method.t:.6g} s; the rows up to there are kept"
    return S.Trajectory(t_rec, y_rec, status, message, method.nfev, wall)
