"""The run driver's contract (run_driver.drive), independent of any model: a dummy stepper of
uniform descent h(t) = h0 - w t, whose crossing of the stop altitude is known in closed form
(t* = (h0 - h_stop) / w), run through the driver. References: that analytic crossing time, and
the uninterrupted, unstreamed run of the same stepper (interrupt, resume and streaming must give
its rows exactly)."""
import os
import signal

import numpy as np
import pytest

from edt_exudyn.engine import status as S
from edt_exudyn.engine.run_driver import STATUS_PAUSED, Stepper, StopAltitude, drive

H0_M, RATE_M_S = 400e3, 3.0             # start altitude, descent rate
STEP_S, OUTPUT_STEP_S = 0.7, 10.0


class Sim:
    def __init__(self, stop_altitude_m):
        self.stop_altitude_m = stop_altitude_m


class Descent(Stepper):
    """Uniform descent in fixed steps; rows [t, h] every OUTPUT_STEP_S; the crossing of
    ``threshold_m`` located by bisection to 1e-9 s and kept as the last row."""

    budget = (4, 1, 64)

    def __init__(self, threshold_m, resume=None, signal_at_step=None):
        self.threshold_m, self.signal_at_step = threshold_m, signal_at_step
        self.t_s, self.steps, self.t_rows, self.windows = 0.0, 0, [0.0], []
        if resume is not None:
            self.t_s, self.steps = float(resume["t"]), int(resume["steps"])
            self.t_rows = [float(t) for t in resume["t_rows"]]
            self.rows_sent = len(self.t_rows)

    @staticmethod
    def altitude(t):
        return H0_M - RATE_M_S * t

    @property
    def rows_done(self):
        return len(self.t_rows)

    def window(self, tables):
        return tables(self.t_s)

    def advance(self, t_end_s, max_steps):
        self.windows.append(t_end_s)
        for _ in range(max_steps):
            if self.t_s >= t_end_s:
                return S.STATUS_DONE
            t1 = min(self.t_s + STEP_S, t_end_s)
            if self.altitude(t1) < self.threshold_m:
                lo, hi = self.t_s, t1
                while hi - lo > 1e-9:
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if self.altitude(mid) >= self.threshold_m else (lo, mid)
                self._rows_until(hi)
                self.t_s = hi
                self.t_rows.append(hi)
                return S.STATUS_ALTITUDE
            self._rows_until(t1)
            self.t_s, self.steps = t1, self.steps + 1
            if self.steps == self.signal_at_step:
                os.kill(os.getpid(), signal.SIGINT)
        return STATUS_PAUSED

    def _rows_until(self, t1):
        while (len(self.t_rows)) * OUTPUT_STEP_S <= t1 + 1e-12:
            self.t_rows.append(len(self.t_rows) * OUTPUT_STEP_S)

    def rows(self, i, j):
        t = np.array(self.t_rows[i:j])
        return t, self.altitude(t)[:, None]

    def progress_state(self):
        return np.array([self.altitude(self.t_s)])

    def state_for_checkpoint(self):
        return {"t": self.t_s, "steps": self.steps, "t_rows": np.array(self.t_rows)}

    def trajectory(self, status, message, wall_s, streamed):
        t, y = self.rows(0, self.rows_done)
        return S.Trajectory(t, y, status, message, self.steps, wall_s)


def _run(duration_s, stop_m, floor_m=0.0, **kwargs):
    stop = StopAltitude.of(Sim(stop_m), floor_m)
    stepper = Descent(stop.threshold_m, kwargs.pop("resume", None), kwargs.pop("signal_at_step", None))
    return stepper, drive(stepper, duration_s, stop, **kwargs)


def test_stop_at_the_analytic_crossing_time():
    stop_m = 250e3
    t_star = (H0_M - stop_m) / RATE_M_S
    _, traj = _run(1e6, stop_m)
    assert traj.status == S.STATUS_ALTITUDE and traj.success
    assert traj.t_s[-1] == pytest.approx(t_star, abs=2e-9)
    assert np.all(np.diff(traj.t_s) > 0) and traj.t_s[-2] == pytest.approx(np.floor(t_star / 10) * 10)
    # the floor above the stop altitude: the same crossing at the floor is an impact, named so
    _, traj = _run(1e6, stop_m, floor_m=300e3)
    assert traj.status == S.STATUS_IMPACT and not traj.success and "300 km" in traj.message
    assert traj.t_s[-1] == pytest.approx((H0_M - 300e3) / RATE_M_S, abs=2e-9)
    # no crossing within the duration: done, the last row at the duration
    _, traj = _run(1000.0, stop_m)
    assert traj.status == S.STATUS_DONE and traj.t_s[-1] == 1000.0 and traj.t_s.size == 101


def test_chunks_end_at_the_tables_windows():
    # tables valid for 95 s windows: no chunk reaches past the window it started in
    stepper, traj = _run(1000.0, 0.0, tables=lambda t: (np.floor(t / 95.0) + 1) * 95.0)
    assert traj.status == S.STATUS_DONE
    assert all(t_end == 1000.0 or t_end % 95.0 == 0.0 for t_end in stepper.windows)
    assert len(stepper.windows) > 1000.0 / 95.0
    np.testing.assert_array_equal(traj.t_s, _run(1000.0, 0.0)[1].t_s)


def test_streaming_gives_the_rows_of_the_unstreamed_run():
    _, ref = _run(1e6, 250e3)
    parts, progress = [], []
    _, traj = _run(1e6, 250e3, on_rows=lambda t, y: parts.append((t, y)),
                   progress=lambda t, y: progress.append((t, y[0])))
    t = np.concatenate([p[0] for p in parts])
    np.testing.assert_array_equal(t, ref.t_s)
    np.testing.assert_array_equal(np.concatenate([p[1] for p in parts]), ref.y)
    assert len(parts) > 1                      # handed on chunk by chunk, not once at the end
    assert progress[-1][0] == ref.t_s[-1] and progress[-1][1] == Descent.altitude(ref.t_s[-1])


def test_interrupt_keeps_rows_and_resume_continues_to_identical_rows():
    _, ref = _run(1e6, 250e3)
    saved, parts = [], []

    def checkpoint(state, now=False):
        saved.append((state() if callable(state) else state, now))
    _, cut = _run(1e6, 250e3, signal_at_step=5000, on_rows=lambda t, y: parts.append(t), checkpoint=checkpoint)
    assert cut.status == S.STATUS_INTERRUPTED and not cut.success and "interrupted" in cut.message
    assert 0.0 < cut.t_s[-1] < ref.t_s[-1]
    np.testing.assert_array_equal(cut.t_s, ref.t_s[:cut.t_s.size])          # the rows so far kept
    np.testing.assert_array_equal(np.concatenate(parts), cut.t_s)
    state, now = saved[-1]
    assert now and state["steps"] >= 5000                     # saved where it stopped, at once
    more = []
    _, rest = _run(1e6, 250e3, resume=state, on_rows=lambda t, y: more.append(t))
    assert rest.status == S.STATUS_ALTITUDE
    # the resumed run hands on only its new rows; with the interrupted run's they are the reference's
    np.testing.assert_array_equal(np.concatenate([cut.t_s] + more), ref.t_s)
    np.testing.assert_array_equal(rest.y, ref.y)
