"""The one run driver: the loop every attitude model shares, around a model's :class:`Stepper`.

:func:`drive` owns what is the same for the point-mass models (propagator.PointMassStepper: a
compiled integration loop) and the flexible tether (engine/flexible_driver.FlexibleStepper: an exudyn
solver):

- chunks of about ``CHUNK_WALL_S`` of wall time: the stepper advances by at most ``budget``
  steps per call, and the budget follows the measured speed (within a factor of 4 per chunk),
  so that a signal is acted on within about a chunk; the result does not depend on the chunks;
- the environment tables' window: before each chunk the stepper takes the tables' blocks from
  the time it reached, and the chunk ends where they stop holding;
- the stops: the deorbit altitude and the impact at the floor (:class:`StopAltitude`: the
  stepper locates the crossing and reports ``STATUS_ALTITUDE``, the driver names it an impact
  when the floor is the higher threshold), the model's own stops (a status code: the rigid
  bar's tumble, a torn tether), SIGINT and SIGTERM (``STATUS_INTERRUPTED``, interrupt.py) with
  every finished row kept (inside ``interrupt.abandonable`` the run is dropped: KeyboardInterrupt);
- streaming: ``on_rows(*stepper.rows(i, j))`` with the rows finished since the last call, every
  chunk or, for a stepper whose rows are costly to hand on, every ``stepper.flush_wall_s``;
- progress after every chunk (the time reached, and the state when the stepper has one);
- checkpoints: ``checkpoint(state_fn, now)`` at each streamed chunk (checkpoint.RunStream
  writes when due) and on interrupt, with ``stepper.state_for_checkpoint`` the state at the
  last finished row, which a later stepper built with it as ``resume`` continues from;
- the status -> message mapping (status.py), with the time of the stop.

A stepper implements the small protocol of :class:`Stepper`; a test drives a dummy one
(tests/test_run_driver.py).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

from edt_exudyn.engine import status as S
from edt_exudyn.interrupt import stop_requests
from edt_exudyn.physics.kernels.status import STATUS_DONE, STATUS_PAUSED

CHUNK_WALL_S = 0.2       # wall time per chunk: signals are acted on within about this
LOCATED = (S.STATUS_ALTITUDE, S.STATUS_TUMBLED)


@dataclass(frozen=True)
class StopAltitude:
    """Where a run stops on the way down: ``threshold_m = max(stop altitude, floor)``; ``impact``:
    the floor (the surface, or the lowest altitude of the environment models) is the higher one."""

    threshold_m: float
    impact: bool
    floor_m: float

    @classmethod
    def of(cls, sim, floor_m: float) -> "StopAltitude":
        stop_alt_m = sim.stop_altitude_m if sim.stop_altitude_m > 0 else -math.inf
        return cls(max(stop_alt_m, floor_m), floor_m > stop_alt_m, floor_m)


class Stepper:
    """What :func:`drive` needs of a model (a protocol; the methods say what each must do).

    ``t_s`` the simulated time reached; ``rows_done`` the output rows finished (the row index
    after the last one, counted from the first row this stepper holds); ``rows_sent`` the rows
    the run handed on before this stepper started (a resumed run: the checkpoint's); ``budget``
    ``(first, smallest, largest)`` steps per chunk, ``shrink`` the smallest factor from one chunk's
    steps to the next one's (next_budget); ``flush_wall_s`` the wall time between streamed chunks
    (0: every chunk).
    """

    t_s: float = 0.0
    rows_done: int = 0
    rows_sent: int = 0
    budget: tuple[int, int, int] = (64, 16, 10**7)
    shrink = 0.25
    flush_wall_s = 0.0

    def window(self, tables) -> float:
        """Take the environment tables' blocks that hold from ``t_s`` on; the time until which they hold."""
        raise NotImplementedError

    def advance(self, t_end_s: float, max_steps: int) -> int:
        """At most ``max_steps`` steps towards ``t_end_s``: ``STATUS_PAUSED`` (budget used),
        ``STATUS_DONE`` (at ``t_end_s``), or a stop's status (a located stop's row included)."""
        raise NotImplementedError

    def rows(self, i: int, j: int) -> tuple:
        """The arguments of ``on_rows`` for rows i..j-1: ``(t_s, y)`` or ``(t_s, y, columns)``
        (the driver asks for each range once, in order)."""
        raise NotImplementedError

    def progress_state(self):
        """The state reached for ``progress(t_s, y)``, or None (``progress(t_s)``)."""
        return None

    def state_for_checkpoint(self) -> dict:
        """The state at the last finished row, which the stepper built with ``resume=`` continues from."""
        raise NotImplementedError

    @property
    def checkpoint_ready(self) -> bool:
        """Whether :meth:`state_for_checkpoint` has a state yet."""
        return True

    def detail(self, status: int):
        """The stepper's own message for a stop (a failed check's reason), or None (status.py's)."""
        return None

    def trajectory(self, status: int, message: str, wall_s: float, streamed: bool) -> S.Trajectory:
        """The run's result (``streamed``: the rows went to ``on_rows``, which :meth:`rows` saw)."""
        raise NotImplementedError

    def close(self):
        """Release what the stepper holds (called once, after :meth:`trajectory` or on an error)."""


def next_budget(max_steps: int, wall_s: float, smallest: int, largest: int, shrink: float = 0.25) -> int:
    """The next chunk's steps from this one's speed: at most 4 times this one's, at least
    ``shrink`` times (0: as few as the speed says)."""
    factor = min(4.0, max(shrink, CHUNK_WALL_S / max(wall_s, 1e-6)))
    return int(min(max(max_steps * factor, smallest), largest))


def drive(stepper: Stepper, duration_s: float, stop: StopAltitude, *, tables=None, progress=None, on_rows=None,
          checkpoint=None):
    """Run ``stepper`` to ``duration_s`` (module docstring) and return its trajectory."""
    try:
        with stop_requests() as request:
            wall0 = time.perf_counter()
            status = _chunks(stepper, duration_s, stop, tables, progress, _Streamer(stepper, on_rows, checkpoint),
                             request)
            if request and request.raise_now:
                # inside interrupt.abandonable (the first run's compile, a short copy of the run): the run is
                # dropped, not recorded, whatever it ended on (an exudyn error from a callback the signal hit)
                raise KeyboardInterrupt(request.signal_name)
            wall = time.perf_counter() - wall0
            message = stop_message(status, stepper.detail(status), stepper.t_s, stop.floor_m)
            return stepper.trajectory(status, message, wall, on_rows is not None)
    finally:
        stepper.close()


def _chunks(stepper, duration_s, stop, tables, progress, streamer, request) -> int:
    """The chunks of a run until it stops; its status."""
    max_steps, smallest, largest = stepper.budget
    status = STATUS_PAUSED
    try:
        while status == STATUS_PAUSED:
            t_end = duration_s if tables is None else min(duration_s, stepper.window(tables))
            c0 = time.perf_counter()
            status = stepper.advance(t_end, max_steps)
            max_steps = next_budget(max_steps, time.perf_counter() - c0, smallest, largest, stepper.shrink)
            if status == STATUS_DONE and t_end < duration_s and stepper.t_s < duration_s:
                status = STATUS_PAUSED        # at the end of the tables' window, not of the run
            if status == S.STATUS_ALTITUDE and stop.impact:
                status = S.STATUS_IMPACT
            elif status == STATUS_PAUSED and request:
                status = S.STATUS_INTERRUPTED
            streamer.after_chunk(status)
            if progress is not None:
                state = stepper.progress_state()
                progress(stepper.t_s) if state is None else progress(stepper.t_s, state)
    except KeyboardInterrupt:       # raised by Python code in a chunk (progress, an exudyn callback)
        status = S.STATUS_INTERRUPTED
        streamer.after_chunk(status)
    return status


def stop_message(status: int, detail, t_s: float, floor_m: float) -> str:
    """The message of a run's stop: the stepper's own reason when it gives one, else status.py's
    with the time (``t_s``: the time reached, the stop's row for a located stop)."""
    if detail is not None:
        return detail
    message = S.message(status)
    if status == S.STATUS_IMPACT:
        return (f"impact: the orbit reached the Earth's surface at t = {t_s:.6g} s" if floor_m <= 0.0 else
                f"impact: the orbit fell to {floor_m / 1e3:g} km, the lowest altitude of the environment models, "
                f"at t = {t_s:.6g} s")
    if status in (S.STATUS_STEP_TOO_SMALL, S.STATUS_NOT_FINITE, S.STATUS_NOT_FINITE_FORCE):
        return message + f" at t = {t_s:.6g} s"
    if status == S.STATUS_OML_FAILED:
        return message + f" (a non-finite current) at t = {t_s:.6g} s; the rows up to there are kept"
    return message


class _Streamer:
    """Hands finished rows to ``on_rows`` and the checkpoint state to ``checkpoint`` (drive)."""

    def __init__(self, stepper, on_rows, checkpoint):
        self.stepper, self.on_rows, self.checkpoint = stepper, on_rows, checkpoint
        self.sent = stepper.rows_sent
        self.flushed = time.perf_counter()

    def after_chunk(self, status):
        stepper = self.stepper
        if status == STATUS_PAUSED and time.perf_counter() - self.flushed < stepper.flush_wall_s:
            return
        if self.on_rows is not None and stepper.rows_done > self.sent:
            self.on_rows(*stepper.rows(self.sent, stepper.rows_done))
            self.sent = stepper.rows_done
        self.flushed = time.perf_counter()
        if self.checkpoint is not None and status in (STATUS_PAUSED, S.STATUS_INTERRUPTED) and stepper.checkpoint_ready:
            # an interrupted run saves where it stopped, so that --resume continues from there
            self.checkpoint(stepper.state_for_checkpoint, status == S.STATUS_INTERRUPTED)
