"""Progress of a run that means something: how far it is toward the end it will actually reach.

A deorbit run is capped at ``simulation.duration_days`` (400 days for PER1) but ends when
the orbit falls to ``simulation.stop_altitude_km`` (~29 days): counted in simulated days
its bar would end at 7 %. :class:`RunProgress` counts the larger of two fractions, the
time (t / duration) and the descent of the perigee altitude toward the stop altitude
((h_p0 - h_p) / (h_p0 - h_stop), h_p from the osculating a and e of the centre of mass),
so the bar fills whichever end comes first and tqdm's estimate of the time left follows
it. The descent speeds up as the air thickens, so the estimate errs on the long side.
Bars are ``tqdm.auto``: a widget in a notebook, text on a terminal.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from edt_exudyn import constants as C


def perigee_altitude_m(y) -> float:
    """Perigee altitude above the equatorial radius (m) of the osculating orbit of [r, v] = y[:6]."""
    r = np.asarray(y[0:3], dtype=float)
    v = np.asarray(y[3:6], dtype=float)
    rn = float(np.linalg.norm(r))
    energy = 0.5 * float(v @ v) - C.MU_EARTH_M3_S2 / rn
    if energy >= 0.0:
        return math.inf
    a = -C.MU_EARTH_M3_S2 / (2.0 * energy)
    h = np.cross(r, v)
    e = math.sqrt(max(0.0, 1.0 - float(h @ h) / (C.MU_EARTH_M3_S2 * a)))
    return a * (1.0 - e) - C.R_EARTH_M


def descent_fraction(h_p0_m: float, h_p_m: float, stop_alt_m: float) -> float:
    """How far the perigee has fallen from h_p0 toward the stop altitude, in [0, 1]."""
    span = h_p0_m - stop_alt_m
    if not stop_alt_m > 0.0 or not span > 0.0 or not math.isfinite(h_p_m):
        return 0.0
    return min(1.0, max(0.0, (h_p0_m - h_p_m) / span))


class RunProgress:
    """A progress bar for one run, called as ``progress(t_s, y)`` (y: the state, optional)
    by the run drivers. Hidden for runs that end within ``delay_s``."""

    STEPS = 1000       # the bar counts per mille

    def __init__(self, case, label=None, *, file=None, delay_s=2.0, start_state=None):
        from tqdm.auto import tqdm
        sim = case.simulation
        self.duration_s = sim.duration_s
        self.stop_alt_m = sim.stop_altitude_m
        self.h_p0 = (case.orbit.semi_major_axis_m * (1.0 - case.orbit.eccentricity) - C.R_EARTH_M
                     if start_state is None else perigee_altitude_m(start_state))
        self.deorbit = self.stop_alt_m > 0.0
        self.bar = tqdm(total=self.STEPS, desc=label or case.name, file=file or sys.stderr, delay=delay_s,
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]{postfix}")
        self.t_s = 0.0
        self.h_p = self.h_p0

    def fraction(self, t_s, y=None) -> float:
        f_time = min(1.0, max(0.0, t_s / self.duration_s)) if self.duration_s > 0 else 1.0
        if y is not None and self.deorbit:
            self.h_p = perigee_altitude_m(y)
        return max(f_time, descent_fraction(self.h_p0, self.h_p, self.stop_alt_m) if self.deorbit else 0.0)

    def __call__(self, t_s, y=None):
        self.t_s = float(t_s)
        n = int(self.fraction(self.t_s, y) * self.STEPS)
        text = f"{self.t_s / C.SECONDS_PER_DAY:.2f} of {self.duration_s / C.SECONDS_PER_DAY:g} sim days"
        if self.deorbit:
            text += f", perigee {self.h_p / 1e3:.0f} km -> {self.stop_alt_m / 1e3:g} km"
        self.bar.set_postfix_str(text, refresh=False)
        self.bar.update(max(0, n - self.bar.n))

    def write(self, text):
        """A line above the bar (tqdm.write), e.g. a kernel compiling inside the run."""
        self.bar.write(text, file=sys.stderr)

    def close(self):
        self.bar.close()
