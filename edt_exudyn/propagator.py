"""The point-mass propagator: an integrator registry and the driver around it.

``INTEGRATORS`` maps a name to an :class:`Integrator`; each wraps one compiled loop
(kernels/integrators.py) behind the same ``advance`` contract, so a new method is one
kernel and one registry entry. The driver (:func:`propagate`), not the method, samples
the output every ``output_step_s``, checks the stop conditions and turns Ctrl-C into a
clean stop: it calls the compiled loop chunk by chunk and keeps what was computed.
"""
from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass

import numpy as np

from .kernels import integrators as K

MESSAGES = {
    K.STATUS_DONE: "duration: reached simulation.duration_days",
    K.STATUS_ALTITUDE: "altitude: fell below simulation.stop_altitude_km",
    K.STATUS_STEP_TOO_SMALL: "error: the step size fell below 1e-6 s",
    K.STATUS_NOT_FINITE: "error: the state became non-finite",
}
STATUS_INTERRUPTED = 2
MESSAGES[STATUS_INTERRUPTED] = "interrupted: stopped by the user (Ctrl-C); the output holds what was computed"


def _dop853_tableau():
    # the published Dormand-Prince 8(5,3) coefficients, as scipy ships them
    from scipy.integrate._ivp import dop853_coefficients as d
    return tuple(np.ascontiguousarray(x, dtype=np.float64) for x in (d.A, d.B, d.C, d.E3, d.E5, d.D))


class Integrator:
    """Base class: holds ``t, y, nfev`` and the step size between chunks."""

    def __init__(self, t0, y0, blocks, sim):
        self.t = float(t0)
        self.y = np.array(y0, dtype=np.float64)
        self.blocks = blocks
        self.sim = sim
        self.nfev = 0
        self.h = 0.0

    def advance(self, t_end, out_t, out_y, i_out, stop_alt_m):
        status, self.t, self.y, self.h, i_out, nfev = self._advance_impl(t_end, out_t, out_y, i_out, stop_alt_m)
        self.nfev += nfev
        return status, i_out

    def _advance_impl(self, t_end, out_t, out_y, i_out, stop_alt_m):
        raise NotImplementedError


class Dop853(Integrator):
    """Adaptive 8th-order Dormand-Prince with 7th-order dense output (rtol, atol)."""

    def __init__(self, *args):
        super().__init__(*args)
        self.tableau = _dop853_tableau()
        self.h = min(60.0, self.sim["output_step_s"])

    def _advance_impl(self, t_end, out_t, out_y, i_out, stop_alt_m):
        return K.dop853(self.t, self.y, self.h, t_end, self.sim["rtol"], self.sim["atol"], out_t, out_y, i_out,
                        stop_alt_m, self.blocks, *self.tableau)


class RK4(Integrator):
    """Classic fixed-step Runge-Kutta of order 4 (step_s)."""

    def _advance_impl(self, t_end, out_t, out_y, i_out, stop_alt_m):
        return K.rk4(self.t, self.y, self.sim["step_s"], t_end, out_t, out_y, i_out, stop_alt_m, self.blocks)


INTEGRATORS = {"dop853": Dop853, "rk4": RK4}


@dataclass
class Trajectory:
    t_s: np.ndarray          # (n,) output times after the epoch
    y: np.ndarray            # (n, 6) inertial states at those times
    status: int
    message: str
    nfev: int
    wall_s: float

    @property
    def success(self):
        return self.status in (K.STATUS_DONE, K.STATUS_ALTITUDE)


class _sigint_as_flag:
    """Turn Ctrl-C into a flag checked between chunks: a KeyboardInterrupt raised inside a
    compiled kernel would surface as a SystemError and lose the run."""

    def __enter__(self):
        self.flag = []
        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, lambda *_: self.flag.append(True))
        return self.flag

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        return False


def output_times(duration_s, output_step_s):
    n = int(np.floor(duration_s / output_step_s + 1e-9))
    t = np.arange(n + 1) * output_step_s
    if t[-1] < duration_s - 1e-9:
        t = np.append(t, duration_s)
    return t


def propagate(y0, blocks, sim: dict, *, progress=None, chunks=200) -> Trajectory:
    """Integrate from ``y0`` at t = 0 over ``sim['duration_days']`` with ``sim['integrator']``.

    ``progress`` is called with the simulated seconds done after every chunk. A
    KeyboardInterrupt ends the run cleanly with status ``STATUS_INTERRUPTED``.
    """
    duration_s = sim["duration_days"] * 86400.0
    out_t = output_times(duration_s, sim["output_step_s"])
    out_y = np.full((out_t.size, y0.size), np.nan)
    out_y[0] = y0
    method = INTEGRATORS[sim["integrator"]](0.0, y0, blocks, sim)
    stop_alt_m = sim["stop_altitude_km"] * 1e3 if sim["stop_altitude_km"] > 0 else -np.inf
    i_out = 1
    status = K.STATUS_DONE
    t_cross = None
    wall0 = time.perf_counter()
    edges = np.linspace(0.0, duration_s, chunks + 1)[1:]
    with _sigint_as_flag() as interrupted:
        for t_end in edges:
            status, i_out = method.advance(t_end, out_t, out_y, i_out, stop_alt_m)
            if progress is not None:
                progress(method.t)
            if status != K.STATUS_DONE:
                if status == K.STATUS_ALTITUDE:
                    t_cross = method.t
                break
            if interrupted:
                status = STATUS_INTERRUPTED
                break
    wall = time.perf_counter() - wall0
    t_rec = out_t[:i_out]
    y_rec = out_y[:i_out]
    if t_cross is not None and (t_rec.size == 0 or t_cross > t_rec[-1]):
        # the crossing itself is the last row: deorbit time is read off the output
        t_rec = np.append(t_rec, t_cross)
        y_rec = np.vstack([y_rec, method.y[None, :]])
    return Trajectory(t_rec, y_rec, status, MESSAGES[status], method.nfev, wall)
