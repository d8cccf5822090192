"""``edt-exudyn bench``: speeds measured side by side with a baseline in the same run.

The machine is noisy, so every figure is the median of ``--repeat`` runs and the speed-ups
are ratios of medians taken in the same process. Each entry says what it measures.
"""
from __future__ import annotations

import math
import statistics
import subprocess
import sys
import time

import numpy as np

from . import constants as C


def _median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _numpy_harmonics_accel(r_ecef, Cu, Su, nmax, mu, R):
    """Baseline only: Montenbruck & Gill eq. 3.27-3.33 (unnormalised V-W recursion) in numpy,
    what a user writes when the right-hand side is Python code called by scipy."""
    x, y, z = r_ecef
    r2 = x * x + y * y + z * z
    rho = R * R / r2
    x0, y0, z0 = R * x / r2, R * y / r2, R * z / r2
    V = np.zeros((nmax + 2, nmax + 2))
    W = np.zeros((nmax + 2, nmax + 2))
    V[0, 0] = R / math.sqrt(r2)
    for m in range(nmax + 2):
        if m > 0:
            V[m, m] = (2 * m - 1) * (x0 * V[m - 1, m - 1] - y0 * W[m - 1, m - 1])
            W[m, m] = (2 * m - 1) * (x0 * W[m - 1, m - 1] + y0 * V[m - 1, m - 1])
        if m + 1 <= nmax + 1:
            V[m + 1, m] = (2 * m + 1) * z0 * V[m, m]
            W[m + 1, m] = (2 * m + 1) * z0 * W[m, m]
        for n in range(m + 2, nmax + 2):
            V[n, m] = ((2 * n - 1) * z0 * V[n - 1, m] - (n + m - 1) * rho * V[n - 2, m]) / (n - m)
            W[n, m] = ((2 * n - 1) * z0 * W[n - 1, m] - (n + m - 1) * rho * W[n - 2, m]) / (n - m)
    ax = ay = az = 0.0
    for n in range(nmax + 1):
        for m in range(n + 1):
            c, s = Cu[n, m], Su[n, m]
            if m == 0:
                ax -= c * V[n + 1, 1]
                ay -= c * W[n + 1, 1]
            else:
                f = math.factorial(n - m + 2) / math.factorial(n - m)
                ax += 0.5 * ((-c * V[n + 1, m + 1] - s * W[n + 1, m + 1]) + f * (c * V[n + 1, m - 1] + s * W[n + 1, m - 1]))
                ay += 0.5 * ((-c * W[n + 1, m + 1] + s * V[n + 1, m + 1]) + f * (-c * W[n + 1, m - 1] + s * V[n + 1, m - 1]))
            az += (n - m + 1) * (-c * V[n + 1, m] - s * W[n + 1, m])
    return mu / (R * R) * np.array([ax, ay, az])


def _scipy_baseline(case, duration_s):
    """The same physics (4x4 EGM2008, same constants, same tolerances) with solve_ivp."""
    from scipy.integrate import solve_ivp

    from .gravity import egm2008_coefficients
    from .kernels.frames import gmst_rad
    from .simulation import initial_state

    nmax = case["perturbations.gravity_degree"]
    Cn, Sn = egm2008_coefficients()
    Cu = np.zeros((nmax + 1, nmax + 1))
    Su = np.zeros_like(Cu)
    for n in range(nmax + 1):
        for m in range(n + 1):
            norm = math.sqrt((2 - (m == 0)) * (2 * n + 1) * math.factorial(n - m) / math.factorial(n + m))
            Cu[n, m], Su[n, m] = Cn[n, m] * norm, Sn[n, m] * norm
    th0 = gmst_rad(case.epoch_jd)
    mu, R, om = C.MU_EARTH_M3_S2, C.R_EARTH_M, C.OMEGA_EARTH_RAD_S

    def rhs(t, y):
        th = th0 + om * t
        c, s = math.cos(th), math.sin(th)
        re = np.array([c * y[0] + s * y[1], -s * y[0] + c * y[1], y[2]])
        ae = _numpy_harmonics_accel(re, Cu, Su, nmax, mu, R)
        return np.array([y[3], y[4], y[5], c * ae[0] - s * ae[1], s * ae[0] + c * ae[1], ae[2]])

    sim = case.values["simulation"]
    t_eval = np.arange(0.0, duration_s + 1e-9, sim["output_step_s"])
    sol = solve_ivp(rhs, (0.0, duration_s), initial_state(case), method="DOP853", rtol=sim["rtol"],
                    atol=sim["atol"], t_eval=t_eval)
    return sol


def bench_ope9(repeat, quick):
    from .case import load_case
    from .simulation import run_case

    days = 5.0
    case = load_case("OPE9", {"simulation.duration_days": days})
    run_case(case)  # warm-up: compiled kernels load from the cache
    integ = []
    for _ in range(repeat):
        r = run_case(case)
        integ.append(r.summary["integration_wall_time_s"])
    t_ours = statistics.median(integ)
    base_days = 0.05 if quick else 0.2
    t_base = _median_time(lambda: _scipy_baseline(case, base_days * 86400.0), max(1, repeat // 2))
    # accuracy of the baseline against ours over its span (same physics, same tolerances)
    sol = _scipy_baseline(case, base_days * 86400.0)
    ours = run_case(load_case("OPE9", {"simulation.duration_days": base_days}))
    n = min(sol.t.size, ours["t_s"].size)
    diff = np.max(np.hypot(sol.y[0, :n] - ours["x_m"][:n], sol.y[1, :n] - ours["y_m"][:n]))
    ours_speed = days / t_ours
    base_speed = base_days / t_base
    return [
        ("OPE9 4x4, rtol 1e-10: edt_exudyn compiled DOP853", f"{ours_speed:,.0f} sim days/s"),
        ("OPE9 4x4, rtol 1e-10: scipy solve_ivp DOP853 + numpy RHS", f"{base_speed:,.2f} sim days/s"),
        ("  speed-up (ratio of medians)", f"{ours_speed / base_speed:,.0f}x"),
        ("  max position difference between the two", f"{diff:.3g} m over {base_days} days"),
    ]


def bench_startup(repeat):
    cmd = [sys.executable, "-m", "edt_exudyn", "run", "OPE9", "-o", "/tmp/edt_exudyn_bench",
           "--set", "simulation.duration_days=0.1"]
    subprocess.run(cmd, capture_output=True, check=True)  # fills the on-disk kernel cache
    t = _median_time(lambda: subprocess.run(cmd, capture_output=True, check=True), repeat)
    return [("second `edt-exudyn run` of OPE9 for 0.1 days (whole process)", f"{t:.2f} s")]


def main(args):
    repeat = max(1, args.repeat)
    sections = [("propagator", lambda: bench_ope9(repeat, args.quick)),
                ("start-up", lambda: bench_startup(repeat))]
    for title, fn in sections:
        print(f"[{title}]")
        for label, value in fn():
            print(f"  {label:62s} {value}")
        sys.stdout.flush()
    return 0
