"""Fixed-step DOP853 arcs of a point mass under the case's gravity and a piecewise-linear force, and
the Dormand-Prince 8(5,3) tableau the compiled integrators share.

The flexible run's consistency guard (physics/tether/consistency.py) integrates the orbit of a
point with the system's mass M beside exudyn, under the whole gravity at the point and the
resultant of the tether's loads, known at knots and linear between them:

    r'' = g(r, theta0 + omega t) + F(t) / M.

It was scipy's adaptive DOP853 with a Python right-hand side: 36 % of the CPU of PER1-flexible's
default run (20-element chain in the centre-of-mass frame, 20 s steps; docs/performance.md). Here
the same 8th-order Dormand-Prince stages are compiled and taken at equal substeps of at most
``max_step_s`` (the guard's 10 s: the local error on a 600 km orbit is ~(n h)^9 r, below 1e-9 m)
within each interval between the force's knots, where the force is smooth.
The tableau is scipy's (Hairer, Norsett & Wanner), shipped in data/ (scipy keeps it in a private module).
"""
import functools
import math

import numpy as np

from edt_exudyn.physics.kernels.gravity_sh import gravity_accel_eci
from edt_exudyn.physics.kernels.integrators import Dop853Tableau
from edt_exudyn.physics.kernels.jit import njit

N_STAGES = 12      # DOP853's stages of the 8th-order solution (its tableau's B)


@functools.lru_cache(maxsize=1)
def dop853_tableau():
    """The published Dormand-Prince 8(5,3) coefficients, read once per process from data/ (the read
    costs ~1 ms, 15 % of a 5-day Kepler run; the arrays are only read by the kernels)."""
    from importlib import resources
    with resources.files("edt_exudyn.data").joinpath("dop853_tableau.npz").open("rb") as fh:
        d = np.load(fh)
        return Dop853Tableau(*(np.ascontiguousarray(d[k], dtype=np.float64) for k in Dop853Tableau._fields))


@njit
def _derivative(t, y, t_knot, force_n, force_rate_n_s, inv_mass_kg, theta0, omega, gravity, out):
    """out = (v, g + F(t) / M) at state y (6,), F = force_n + (t - t_knot) force_rate_n_s (one knot interval)."""
    a = gravity_accel_eci(y[:3], theta0 + omega * t, gravity)
    for j in range(3):
        out[j] = y[3 + j]
        out[3 + j] = a[j] + (force_n[j] + (t - t_knot) * force_rate_n_s[j]) * inv_mass_kg


@njit
def gravity_force_arc(times, forces_n, y0, inv_mass_kg, max_step_s, theta0, omega, gravity, A, B, C):
    """The state (6,) at times[-1] from y0 (6,) at times[0] under r'' = g(r) + F(t) / M, F (N) linear
    between the knots (times (k,) s, increasing; forces_n (k, 3)): DOP853 at equal substeps of at most
    max_step_s within each knot interval, so that no substep straddles a kink of F (one that did cost
    ~h^3/6 of the jerk's jump: 0.3 m over an orbit of a force switched at knots 17-400 s apart)."""
    K = np.empty((N_STAGES, 6))
    y, stage = y0.copy(), np.empty(6)
    rate = np.empty(3)
    for k in range(times.size - 1):
        span = times[k + 1] - times[k]
        if not span > 0.0:
            continue
        for j in range(3):
            rate[j] = (forces_n[k + 1, j] - forces_n[k, j]) / span
        n = max(1, int(math.ceil(span / max_step_s - 1e-9)))
        h = span / n
        for i in range(n):
            t = times[k] + i * h
            for s in range(N_STAGES):
                for j in range(6):
                    acc = 0.0
                    for m in range(s):
                        acc += A[s, m] * K[m, j]
                    stage[j] = y[j] + h * acc
                _derivative(t + C[s] * h, stage, times[k], forces_n[k], rate, inv_mass_kg, theta0, omega, gravity, K[s])
            for j in range(6):
                acc = 0.0
                for s in range(N_STAGES):
                    acc += B[s] * K[s, j]
                y[j] += h * acc
    return y
