"""``edt-exudyn bench``: speeds measured side by side with a baseline in the same run.

The machine is noisy, so every figure is the median of ``--repeat`` runs and the speed-ups
are ratios of medians taken in the same process. Each entry says what it measures.
"""
from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
import time

import numpy as np

from edt_exudyn import constants as C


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

    from edt_exudyn.physics.gravity import egm2008_coefficients
    from edt_exudyn.physics.kernels.frames import gmst_rad
    from edt_exudyn.engine.simulation import initial_state

    nmax = case.perturbations.gravity_degree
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

    sim = case.simulation
    t_eval = np.arange(0.0, duration_s + 1e-9, sim.output_step_s)
    sol = solve_ivp(rhs, (0.0, duration_s), initial_state(case), method="DOP853", rtol=sim.rtol,
                    atol=sim.atol, t_eval=t_eval)
    return sol


def bench_ope9(repeat, quick):
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.simulation import run_case

    days = 5.0
    case = load_case("OPE9", {"simulation.duration_days": days})
    run_case(case)  # warm-up: compiled kernels load from the cache
    integ = []
    for _ in range(repeat):
        r = run_case(case)
        integ.append(r.summary["integration_wall_time_s"])
    t_ours = statistics.median(integ)
    base_days = 0.05 if quick else 0.2
    t_base = _median_time(lambda: _scipy_baseline(case, base_days * C.SECONDS_PER_DAY), max(1, repeat // 2))
    # accuracy of the baseline against ours over its span (same physics, same tolerances)
    sol = _scipy_baseline(case, base_days * C.SECONDS_PER_DAY)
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


def _rhs_loop(rhs):
    from edt_exudyn.physics.kernels.jit import njit

    @njit
    def loop(y0, blocks, n):
        # the state moves a little each call, so that no call can be hoisted
        dy = np.empty(y0.size)
        y = y0.copy()
        acc = 0.0
        for i in range(n):
            y[0] = y0[0] + 1e-3 * i
            rhs(1.0 * i, y, blocks, dy)
            acc += dy[3]
        return acc
    return loop


def bench_rhs(repeat, quick):
    """ns per right-hand-side call (CPU time, the machine being shared), each called from a compiled
    loop built in this process, as an integrator calls it: the registered engine
    (physics/kernels/rhs.derivative: attitude dispatch, force context, the sum of the registered terms,
    generated by edt_exudyn/engine/dispatch.py) against the right-hand side written without registries
    (the pre-registry physics/kernels/forces.derivative of commit 7b32b21: gravity with the drag and
    Lorentz switches written in) and against a hand-written Kepler + J2 kernel on scalars, the floor."""
    from edt_exudyn.physics.kernels.rhs import derivative

    without_registries, floor = _unregistered_rhs()
    kernels = {"registered engine": derivative, "without registries": without_registries, "hand-written floor": floor}
    loops = {name: _rhs_loop(f) for name, f in kernels.items()}
    n = 200_000 if quick else 1_000_000
    rows = []
    for gravity in ("kepler", "j2"):
        ns = _rhs_ns(kernels, loops, gravity, n, repeat)
        rows += [(f"RHS call, ALV {gravity} (OPE1): registered engine", f"{ns['registered engine']:,.0f} ns"),
                 ("  written without registries (7b32b21's structure), same run",
                  f"{ns['without registries']:,.0f} ns (engine / it: "
                  f"{ns['registered engine'] / ns['without registries']:.2f})"),
                 ("  hand-written Kepler + J2 on scalars (the floor), same run",
                  f"{ns['hand-written floor']:,.0f} ns (engine / floor: "
                  f"{ns['registered engine'] / ns['hand-written floor']:.1f})")]
    return rows


def _unregistered_rhs():
    """bench_rhs's two baselines, compiled in this process: the right-hand side written without
    registries (7b32b21's structure) and the hand-written Kepler + J2 floor."""
    import math

    from edt_exudyn.engine.attitude import ATTITUDES
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.forces import compose
    from edt_exudyn.physics.kernels import forces as kforces
    from edt_exudyn.physics.kernels import layout as L
    from edt_exudyn.physics.kernels.force_sum import force_context
    from edt_exudyn.physics.kernels.gravity_sh import HEADER, KIND_J2, gravity_accel_eci
    from edt_exudyn.physics.kernels.jit import njit
    from edt_exudyn.physics.kernels.rhs import derivative

    @njit
    def without_registries(t, y, blocks, dy):
        fb = blocks[L.BLK_FORCE]
        theta = fb[L.FORCE_GMST0] + fb[L.FORCE_OMEGA] * t
        r = y[0:3]
        v = y[3:6]
        a = gravity_accel_eci(r, theta, blocks[L.BLK_GRAVITY])
        drag = fb[L.FORCE_DRAG_ON] != 0.0 or fb[L.FORCE_TETHER_DRAG_ON] != 0.0
        if drag or blocks[L.BLK_TERMS][2] != 0.0:
            k = fb[L.FORCE_TETHER_SIGN] / math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
            ctx = force_context(t, r, k * y[0], k * y[1], k * y[2], blocks)
            if drag:
                a += kforces.accel_drag(t, r, v, ctx, blocks)
            if blocks[L.BLK_TERMS][2] != 0.0:
                a += kforces.accel_lorentz(t, r, v, ctx, blocks)
        dy[0] = y[3]
        dy[1] = y[4]
        dy[2] = y[5]
        dy[3] = a[0]
        dy[4] = a[1]
        dy[5] = a[2]

    @njit
    def floor(t, y, blocks, dy):
        # Kepler + J2 (the arithmetic of physics/kernels/gravity_sh._zonal_accel_xyz) on scalars
        g = blocks[L.BLK_GRAVITY]
        mu = g[L.GRAVITY_MU]
        R = g[L.GRAVITY_RADIUS]
        j2 = -math.sqrt(5.0) * g[HEADER + 3] if g[L.GRAVITY_KIND] == KIND_J2 else 0.0
        x, yy, z = y[0], y[1], y[2]
        r2 = x * x + yy * yy + z * z
        k = -mu / (r2 * math.sqrt(r2))
        q = 1.5 * j2 * R * R / r2
        s = 5.0 * z * z / r2
        kxy = k * (1.0 + q * (1.0 - s))
        dy[0] = y[3]
        dy[1] = y[4]
        dy[2] = y[5]
        dy[3] = kxy * x
        dy[4] = kxy * yy
        dy[5] = k * (1.0 + q * (3.0 - s)) * z

    return without_registries, floor


def _rhs_ns(kernels, loops, gravity, n, repeat) -> dict:
    """Median ns per call of each of ``kernels`` on OPE1 with ``gravity``, each from its compiled
    loop, interleaved; first checks that they compute the same derivative."""
    from edt_exudyn.engine.attitude import ATTITUDES
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.forces import compose

    case = load_case("OPE1", {"perturbations.gravity": gravity, "environment.enabled": False})
    blocks = compose(case)
    y0 = np.ascontiguousarray(ATTITUDES["alv"].initial_state(case), dtype=np.float64)
    dys = {}
    for name, f in kernels.items():       # the three compute the same derivative
        dys[name] = np.empty(6)
        f(0.0, y0, blocks, dys[name])
        loops[name](y0, blocks, 10)
    for name in kernels:
        np.testing.assert_allclose(dys[name], dys["registered engine"], rtol=1e-14)
    times: dict[str, list] = {name: [] for name in kernels}
    for _ in range(max(3, repeat)):            # interleaved
        for name, loop in loops.items():
            t0 = time.process_time()
            loop(y0, blocks, n)
            times[name].append((time.process_time() - t0) / n * 1e9)
    return {name: statistics.median(v) for name, v in times.items()}


def _run_speed(name, overrides, repeat):
    """Median simulated days per wall second of the integration (compiled kernels and
    environment tables warm, as in every run after the first)."""
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.simulation import run_case

    case = load_case(name, overrides)
    run_case(case)
    res = [run_case(case) for _ in range(repeat)]
    days = res[0].summary["simulated_days"]
    return days / statistics.median(r.summary["integration_wall_time_s"] for r in res), res[0]


def bench_environment(repeat, quick):
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.forces import compose
    from edt_exudyn.physics.kernels import layout as L
    from edt_exudyn.physics.kernels.jit import njit
    from edt_exudyn.physics.kernels import forces as kforces
    from edt_exudyn.physics.kernels.env_tables import electron_density_table_m3, neutral_density_table_kg_m3
    from edt_exudyn.physics.kernels.magnetic_sh import field_eci_T
    from edt_exudyn.engine.simulation import run_case

    @njit
    def env_loop(t, y, blocks):
        fb = blocks[L.BLK_FORCE]
        acc = 0.0
        for k in range(t.size):
            r = y[k, 0:3]
            theta = fb[L.FORCE_GMST0] + fb[L.FORCE_OMEGA] * t[k]
            B = field_eci_T(t[k], r, theta, blocks[L.BLK_MAGNETIC])
            lat, lon, h = kforces.geodetic_position(r, theta, fb)
            acc += B[0] + electron_density_table_m3(t[k], lat, lon, h, blocks[L.BLK_IONOSPHERE])
            acc += neutral_density_table_kg_m3(t[k], lat, lon, h, blocks[L.BLK_ATMOSPHERE])
        return acc

    case = load_case("OPE9", {"simulation.duration_days": 1.0, "simulation.output_step_s": 2.0})
    blocks = compose(case)
    res = run_case(case)
    t = np.ascontiguousarray(res["t_s"])
    y = np.ascontiguousarray(np.column_stack([res[c] for c in ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s")]))
    env_loop(t[:10], y[:10], blocks)
    dt = _median_time(lambda: env_loop(t, y, blocks), repeat)
    rate = t.size / dt
    # baseline: the reference libraries called directly, vectorised over the same points
    from edt_exudyn.physics.atmosphere import density_kg_m3
    from edt_exudyn.physics.environment import space_weather
    from edt_exudyn.physics.ionosphere import electron_density_m3
    n = 200 if quick else 1000
    jd = case.epoch_jd + t[:n] / 86400.0
    lat, lon, alt_km = res["lat_deg"][:n], res["lon_deg"][:n], res["alt_m"][:n] / 1e3
    sw = space_weather(case)
    t_direct = _median_time(lambda: (density_kg_m3(jd, lat, lon, alt_km, sw),
                                     electron_density_m3(jd, lat, lon, alt_km, sw)), 1)
    speed, _ = _run_speed("OPE9", {}, repeat)
    return [
        ("B (IGRF-13) + N0 + rho at one point, compiled kernels", f"{rate:,.0f} evaluations/s"),
        ("N0 + rho by direct PyIRI + pymsis calls (vectorised)", f"{n / t_direct:,.0f} evaluations/s"),
        ("  speed-up", f"{rate * t_direct / n:,.0f}x"),
        ("OPE9 with the full environment on (5 days)", f"{speed:,.0f} sim days/s"),
    ]


def bench_electrical(repeat, quick):
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.physics.environment import electrical_block
    from edt_exudyn.physics.kernels import oml
    from edt_exudyn.physics.kernels.jit import njit

    @njit
    def fast_loop(em, n0, blk):
        acc = 0.0
        for k in range(em.size):
            acc += oml.oml_fast(em[k], n0[k], blk)[0]
        return acc

    @njit
    def accurate_loop(em, n0, blk, rtol):
        acc = 0.0
        for k in range(em.size):
            acc += oml.oml_accurate(em[k], n0[k], blk, rtol)[0]
        return acc

    blk = electrical_block(load_case("EM1-tape"))
    rng = np.random.default_rng(0)
    n = 200_000
    em = rng.uniform(0.01, 0.25, n)
    n0 = 10 ** rng.uniform(9.5, 12.3, n)
    fast_loop(em[:10], n0[:10], blk)
    accurate_loop(em[:10], n0[:10], blk, 1e-8)
    t_fast = _median_time(lambda: fast_loop(em, n0, blk), repeat)
    m = 2000
    t_acc = _median_time(lambda: accurate_loop(em[:m], n0[:m], blk, 1e-8), 1)
    em1, _ = _run_speed("EM1-tape", {}, repeat)
    ope9, _ = _run_speed("OPE9", {"simulation.duration_days": 1.0}, repeat)
    return [
        ("OML fast path (EM1 tape, random LEO E_m and N0)", f"{n / t_fast:,.0f} solves/s"),
        ("OML accurate compiled shooting solver (rtol 1e-8)", f"{m / t_acc:,.0f} solves/s"),
        ("  speed-up", f"{(n / t_fast) / (m / t_acc):,.0f}x"),
        ("EM1-tape, 1 day, rtol 1e-10", f"{em1:,.0f} sim days/s"),
        ("OPE9 with environment, 1 day (same run)", f"{ope9:,.0f} sim days/s"),
        ("  EM1 / OPE9 ratio (target >= 0.5)", f"{em1 / ope9:.2f}"),
    ]


def bench_current_laws(repeat, quick):
    """One row per current law and tether type on the fast path (solves/s against the standard
    law on the same inputs), and PER1's deorbit speed with a 2 A current limit against PER1's."""
    import math

    from edt_exudyn.physics import current_laws as CL
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.physics.kernels import oml

    rng = np.random.default_rng(1)
    n = 20_000 if quick else 100_000
    em = rng.uniform(0.01, 0.25, n)
    n0 = 10 ** rng.uniform(9.5, 12.3, n)
    sun = np.ones(n)
    a_m = np.full(n, math.nan)

    def rate(case, overrides, sign, sunlit=sun, a=a_m, m=n):
        blk = CL.electrical_block(load_case(case, overrides))
        oml.bench_law(sign * em[:10], n0[:10], blk, sunlit[:10], a[:10])
        return m / _median_time(lambda: oml.bench_law(sign * em[:m], n0[:m], blk, sunlit[:m], a[:m]), repeat)

    passive = rate("EM1-tape", {}, 1.0)
    active = rate("EM4-round", {}, -1.0)
    rows = [("standard law, EM1 tape (passive)", f"{passive:,.0f} solves/s"),
            ("standard law, EM4 round (active)", f"{active:,.0f} solves/s")]
    laws = [("current_limit 2 A", "EM1-tape", {"electric.control": "current_limit", "electric.current_limit_A": 2.0},
             1.0, passive, n),
            ("harvest 100 ohm", "EM1-tape", {"electric.control": "harvest", "electric.load_resistance_ohm": 100.0},
             1.0, passive, n),
            ("harvest_optimal", "EM1-tape", {"electric.control": "harvest_optimal"}, 1.0, passive, n // 50),
            ("constant_current 1 A (passive)", "EM1-tape",
             {"electric.control": "constant_current", "electric.current_set_A": 1.0}, 1.0, passive, n),
            ("constant_current 0.1 A (active)", "EM4-round",
             {"electric.control": "constant_current", "electric.current_set_A": 0.1}, -1.0, active, n // 50),
            ("constant_power 30 W (active)", "EM4-round",
             {"electric.control": "constant_power", "electric.power_set_W": 30.0}, -1.0, active, n)]
    for label, case, over, sign, ref, m in laws:
        r = rate(case, over, sign, m=m)
        rows.append((f"{label}", f"{r:,.0f} solves/s ({r / ref:.2f} of standard)"))
    sk_a = np.full(n, 6972.0e3) + rng.uniform(-600.0, 600.0, n)
    r = rate("SK-600km", {}, -1.0, a=sk_a, m=n // 10)
    rows.append(("station_keeping (active, throttled)", f"{r:,.0f} solves/s ({r / active:.2f} of standard)"))
    r = rate("LWT-deorbit", {}, 1.0, m=n // 100)
    rows.append(("lwt tether (compiled solver, no tables)", f"{r:,.0f} solves/s ({r / passive:.2f} of bare standard)"))
    lit = rng.choice([0.0, 1.0], n)
    r = rate("BPT-thrust", {}, -1.0, sunlit=lit)
    rows.append(("bpt tether (sun and umbra)", f"{r:,.0f} solves/s ({r / active:.2f} of standard)"))
    per1, _ = _run_speed("PER1", {}, repeat)
    per1_cl, _ = _run_speed("EM1-current-limit", {}, repeat)
    rows.append(("PER1 deorbit, standard", f"{per1:,.0f} sim days/s"))
    rows.append(("PER1 deorbit with a 2 A current limit (EM1-current-limit)",
                 f"{per1_cl:,.0f} sim days/s ({per1_cl / per1:.2f} of standard; target >= 0.7)"))
    return rows


def bench_deorbit(repeat, quick):
    import os
    import tempfile

    from edt_exudyn.apps.sweep import parse_vary, read_sweep, run_sweep

    speed, res = _run_speed("PER1", {}, repeat)
    step = "15" if quick else "5"
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        path = run_sweep("PER1", [parse_vary(f"orbit.inclination_deg=0:90:{step}")], outdir=d,
                         jobs=os.cpu_count(), progress=False)
        wall = time.perf_counter() - t0
        rows = read_sweep(path)
    total_days = sum(float(r["simulated_days"] or 0) for r in rows)
    return [
        (f"PER1 at 60 deg (deorbit in {res.summary['deorbit_days']:.1f} days)", f"{speed:,.0f} sim days/s"),
        (f"full PER1 map 0:90:{step} deg on {os.cpu_count()} processes ({total_days:,.0f} sim days)", f"{wall:.1f} s wall"),
    ]


def bench_thermal(repeat, quick):
    """tether.thermal's cost (issue 26: < 20 % of a PER1 run): PER1 at 60 deg with and without the
    thermal model, on ALV and on the rigid bar (under the libration control at 20 deg, which keeps it
    from tumbling to the deorbit), and a short span of PER1-flexible (the element temperatures),
    interleaved in this process (kernels and tables warm), per simulated day (the deorbit times
    differ: the conductivity follows the temperature)."""
    from edt_exudyn.engine.case import load_case

    span = {"simulation.duration_days": 20.0} if quick else {}
    rows = []
    for label, model in (("PER1 at 60 deg", {}),
                         ("rigid bar PER1 at 60 deg, control 20 deg",
                          {"tether.attitude": "rigid_bar", "electric.libration_limit_deg": 20.0})):
        cases = {on: load_case("PER1", dict(span, **model, **{"tether.thermal": on})) for on in (False, True)}
        rows += _thermal_pairs(label, cases, max(3, repeat))
    # the flexible tether's element temperatures: PER1-flexible (20-element chain, lateral damping 0.2,
    # the inertial frame at 0.5 s) under the standard law, which tether.thermal runs with
    flexible = {"simulation.duration_days": 0.02 if quick else 0.05, "electric.control": "standard"}
    cases = {on: load_case("PER1-flexible", dict(flexible, **{"tether.thermal": on})) for on in (False, True)}
    rows += _thermal_pairs("PER1-flexible (20-element chain, damping 0.2, inertial, 0.5 s)", cases, max(3, repeat))
    return rows


def _thermal_pairs(label, cases, pairs):
    """Rows of bench_thermal for one model: ``pairs`` interleaved runs of cases[False] and cases[True]."""
    from edt_exudyn.engine.simulation import run_case

    for case in cases.values():
        run_case(case)                                   # compile and build the tables
    per_day: dict = {False: [], True: []}
    last = {}
    for _ in range(pairs):                               # interleaved A/B
        for on, case in cases.items():
            res = run_case(case)
            per_day[on].append(res.summary["integration_wall_time_s"] / res.summary["simulated_days"])
            last[on] = res
    off, on = (statistics.median(per_day[k]) for k in (False, True))
    ratio = statistics.median(b / a for a, b in zip(per_day[False], per_day[True]))
    days = {k: (r.summary.get("deorbit_days") or r.summary["simulated_days"]) for k, r in last.items()}
    T = last[True].columns["T_tether_mean_K"]
    return [
        (f"{label}, thermal off ({days[False]:.1f} days)", f"{1e3 * off:.3f} ms wall per sim day"),
        (f"{label}, thermal on ({days[True]:.1f} days; T {T.min():.0f}-{T.max():.0f} K)",
         f"{1e3 * on:.3f} ms wall per sim day"),
        (f"  thermal on / off (median of {pairs} interleaved pairs)", f"{ratio:.3f}"),
    ]


def bench_montecarlo(repeat, quick):
    """Issue 25: 200 samples of PER1 (ALV) in under 5 minutes on 2 cores with warm caches. The
    baseline in the same run: the deterministic PER1 deorbit (the sample's work without the
    sweep engine), scaled to the samples over the processes."""
    import os
    import tempfile

    from edt_exudyn.apps.montecarlo import montecarlo

    samples = 20 if quick else 200
    jobs = os.cpu_count() or 1
    from edt_exudyn.engine.simulation import run_case
    run_case("PER1")                            # warm: kernels, tables
    one_s = _median_time(lambda: run_case("PER1"), repeat)     # the baseline: one whole run's wall time
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        summary_path = montecarlo("PER1", samples=samples, seed=0, outdir=d, jobs=jobs, progress=False)
        wall = time.perf_counter() - t0
        summary = json.loads(summary_path.read_text())
    ideal = one_s * samples / jobs
    median = summary["deorbit_days"]["median"]["value"]
    return [
        (f"PER1 montecarlo, {samples} samples on {jobs} processes (target 200 in < 300 s; load {load:.1f})",
         f"{wall:.1f} s wall, {wall / samples:.2f} s a sample"),
        (f"  the same work as deterministic runs, {one_s:.2f} s x {samples} / {jobs} (baseline)",
         f"{ideal:.1f} s: montecarlo/ideal {wall / ideal:.2f}"),
        ("  deorbit days: median, 5-95 %",
         f"{median:.2f}, {summary['deorbit_days']['p05']['value']:.2f}-{summary['deorbit_days']['p95']['value']:.2f}"
         if median is not None else "beyond the span"),
    ]


def bench_rigid_bar(repeat, quick):
    """The rigid bar (issue 13 targets: PER1 at 60 deg >= 20 sim days/s; the whole rigid-bar PER1 map
    under 2 minutes on 2 cores), with ALV measured in the same run as the baseline."""
    import os
    import tempfile

    from edt_exudyn.apps.sweep import parse_vary, read_sweep, run_sweep

    alv, _ = _run_speed("PER1", {}, repeat)
    bar, res = _run_speed("PER1", {"tether.attitude": "rigid_bar"}, repeat)
    control = {"tether.attitude": "rigid_bar", "electric.libration_limit_deg": 20.0}
    held, res_held = _run_speed("PER1", control, repeat)
    step = "15" if quick else "5"
    rows_out = [
        (f"rigid bar PER1 at 60 deg, free ({res.summary['stop_reason'].split(':')[0]} after "
         f"{res.summary['simulated_days']:.1f} days)", f"{bar:,.1f} sim days/s"),
        (f"rigid bar PER1 at 60 deg, libration control (energy_rate_smooth) at 20 deg (deorbit {res_held.summary['deorbit_days']:.1f} "
         f"days, current duty {res_held.summary['current_duty']:.2f})",
         f"{held:,.1f} sim days/s"),
        ("  ALV PER1 at 60 deg in the same run", f"{alv:,.1f} sim days/s"),
    ]
    for label, sets in (("free", ["tether.attitude=rigid_bar"]),
                        ("libration control 20 deg", ["tether.attitude=rigid_bar",
                                                      "electric.libration_limit_deg=20"])):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            path = run_sweep("PER1", [parse_vary(f"orbit.inclination_deg=0:90:{step}")], outdir=d, base_overrides=sets,
                             jobs=os.cpu_count(), progress=False)
            wall = time.perf_counter() - t0
            rows = read_sweep(path)
        days = sum(float(r["simulated_days"] or 0) for r in rows)
        tumbled = sum(r.get("tumbled") == "True" for r in rows)
        rows_out.append((f"rigid-bar PER1 map 0:90:{step}, {label} ({days:,.0f} sim days, {tumbled}/{len(rows)} "
                         f"tumbled) on {os.cpu_count()} processes", f"{wall:.1f} s wall"))
    return rows_out


def _bench_flexible(repeat, quick):
    from edt_exudyn.apps.bench_flexible import bench_flexible
    return bench_flexible(repeat, quick)


def bench_startup(repeat):
    """A second `edt-exudyn run` (kernels and tables cached), each into its own temporary
    directory that is removed afterwards (bench writes nowhere else)."""
    import os
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "edt_exudyn", "run", "OPE9", "-o", os.path.join(d, "out"), "--force",
               "--set", "simulation.duration_days=0.1"]
        subprocess.run(cmd, capture_output=True, check=True)  # fills the on-disk kernel cache
        t = _median_time(lambda: subprocess.run(cmd, capture_output=True, check=True), repeat)
    return [("second `edt-exudyn run` of OPE9 for 0.1 days (whole process)", f"{t:.2f} s")]


def _timed_child(cmd, env):
    """(wall s, CPU s, peak resident memory in bytes, the run's own wall s from its output) of a
    child `edt-exudyn run`."""
    import os
    import re
    import tempfile
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)          # this child's own CPU time and peak memory
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        out, err = out.read(), err.read()
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {err.decode()[-2000:]}")
    run_wall = re.search(r"\(([0-9.]+) s wall\)", out.decode())
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss * 1024.0, float(run_wall[1]) if run_wall else math.nan


def _table_cache_env(directory):
    """The environment of a child with an empty table cache in ``directory`` that still finds
    the compiled kernels (kernels cached, tables not)."""
    import os
    from pathlib import Path

    from edt_exudyn.physics.cache import cache_dir
    numba_dir = cache_dir() / "numba"
    if numba_dir.is_dir():
        (Path(directory) / "numba").symlink_to(numba_dir)
    return dict(os.environ, EDT_EXUDYN_CACHE=str(directory))


def _table_bytes(directory):
    from edt_exudyn.physics.cache import entries
    return sum(size for _, size, _ in entries(directory))


def bench_cold_start(repeat, quick):
    """Issue 9: runs whose environment tables are not cached (the kernels are), and the cost
    of writing the time series, against numpy.savetxt in the same run. Rows are yielded as
    they are measured."""
    import os
    import random
    import tempfile

    from edt_exudyn.engine import outputs
    from edt_exudyn.engine.simulation import run_case

    cli = [sys.executable, "-m", "edt_exudyn", "run"]
    with tempfile.TemporaryDirectory() as d:
        wall, cpu, rss, run_wall = _timed_child(cli + ["-o", os.path.join(d, "out")], _table_cache_env(d))
        yield ("default run (PER1 at 60 deg), table cache empty (target <= 15 s)",
               f"{wall:.1f} s wall ({cpu:.1f} s CPU; the run {run_wall:.1f} s, the rest start-up, files and "
               f"figures), {rss / 1e9:.2f} GB peak, {_table_bytes(d) / 1e6:.0f} MB cached")
    # a start date no run has used: nothing of it can be in any cache
    epoch = f"20{random.randint(5, 25):02d}-{random.randint(1, 12):02d}-{random.randint(1, 28):02d}T00:00:00Z"
    days = 200 if quick else 1000
    with tempfile.TemporaryDirectory() as d:
        wall, cpu, rss, _ = _timed_child(cli + ["OPE9", "-o", os.path.join(d, "out"), "--set", f'case.epoch="{epoch}"',
                                           "--set", f"simulation.duration_days={days}",
                                           "--set", "simulation.output_step_s=3600"], _table_cache_env(d))
        yield (f"OPE9 {days} days, hourly rows, new start date (target <= 20 s, 1 GB, 200 MB)",
               f"{wall:.1f} s wall ({cpu:.1f} s CPU), {rss / 1e9:.2f} GB peak, {_table_bytes(d) / 1e6:.0f} MB cached")
    # time from the process start to the first finished chunk of a 3000-day run
    script = ("import os, sys, time; t0 = time.perf_counter(); import edt_exudyn as edt\n"
              "def first(t, y=None):\n    print(f'{time.perf_counter() - t0:.2f}', flush=True); os._exit(0)\n"
              f"edt.run_case('OPE9', {{'simulation.duration_days': 3000.0, 'case.epoch': '{epoch}'}}, progress=first)\n")
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run([sys.executable, "-c", script], env=_table_cache_env(d), capture_output=True, text=True)
        first = out.stdout.strip().splitlines()[-1] if out.stdout.strip() else f"failed: {out.stderr[-300:]}"
        yield ("OPE9 3000 days, new start date: integrating after (target <= 20 s)", f"{first} s")
    # writing: OPE9 with the environment, 60 s rows
    span = 5.0 if quick else 20.0
    result = run_case("OPE9", {"simulation.duration_days": span})
    cols = result.columns
    n = cols["t_s"].size
    yield (f"OPE9 {span:g} days of 60 s rows ({n} rows x {len(cols)} columns): integrating",
           f"{result.summary['integration_wall_time_s']:.2f} s")
    data = np.column_stack([cols[k] for k in cols])
    with tempfile.TemporaryDirectory() as d:
        t_savetxt = _median_time(lambda: np.savetxt(os.path.join(d, "s.csv"), data, delimiter=",",
                                                    header=",".join(cols), comments="", fmt="%.15g"), repeat)
        t_csv = _median_time(lambda: outputs.write_timeseries(os.path.join(d, "timeseries.csv"), cols), repeat)
        t_pq = _median_time(lambda: outputs.write_timeseries(os.path.join(d, "timeseries.parquet"), cols), repeat)
    yield ("  write CSV (full precision, shortest round-trip digits)", f"{t_csv:.2f} s, {n / t_csv:,.0f} rows/s")
    yield ("  write Parquet (zstd)", f"{t_pq:.2f} s, {n / t_pq:,.0f} rows/s")
    yield ("  baseline: numpy.savetxt %.15g", f"{t_savetxt:.2f} s, {n / t_savetxt:,.0f} rows/s "
                                              f"(CSV {t_savetxt / t_csv:.1f}x, Parquet {t_savetxt / t_pq:.1f}x)")
    if not quick:    # a long run at 60 s rows: the run against writing its time series
        t0 = time.perf_counter()
        result = run_case("OPE9", {"simulation.duration_days": 400.0})
        t_run = time.perf_counter() - t0
        n = result.columns["t_s"].size
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            outputs.write_timeseries(os.path.join(d, "timeseries.csv"), result.columns)
            t_csv = time.perf_counter() - t0
            t0 = time.perf_counter()
            outputs.write_timeseries(os.path.join(d, "timeseries.parquet"), result.columns)
            t_pq = time.perf_counter() - t0
        yield (f"OPE9 400 days of 60 s rows ({n:,} rows): the run (integration "
               f"{result.summary['integration_wall_time_s']:.1f} s)", f"{t_run:.1f} s")
        yield ("  write CSV / Parquet", f"{t_csv:.1f} s / {t_pq:.1f} s")


def _compile_seconds(stderr: bytes) -> float:
    """The compile time that `edt-exudyn run` reports on stderr (compilation.elapsed_line)."""
    import re
    found = re.findall(r"compiling: ([0-9.]+) s\s*$", stderr.decode(errors="replace"), flags=re.M)
    return float(found[-1]) if found else math.nan


def _cold_run(cmd, env):
    """(wall s, compile s reported, exit code) of a child command."""
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True)
    return time.perf_counter() - t0, _compile_seconds(proc.stderr), proc.returncode


def bench_first_run(repeat, quick):
    """Issue 20: the README's first command on empty kernel and table caches, each in a child
    process with its own empty EDT_EXUDYN_CACHE: the compile of the default run's kernels
    (the integration loop of its attitude model alone, in a helper process beside the
    environment kernels) against the baseline of compiling the generic loop over every
    compiled attitude model (as before physics/kernels/loops.py), then the second run on the filled
    cache and, unless quick, `make run` on a fresh clone (venv and pip included)."""
    import os
    import shutil
    import tempfile
    from pathlib import Path

    cli = [sys.executable, "-m", "edt_exudyn", "run"]
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, EDT_EXUDYN_CACHE=os.path.join(d, "cache"))
        wall, compile_s, rc = _cold_run(cli + ["-o", os.path.join(d, "out")], env)
        yield ("default run (PER1), kernel and table caches empty (target: compile <= 60 s)",
               f"{wall:.1f} s wall, of which compiling {compile_s:.1f} s (exit {rc})")
        wall2, compile2, rc2 = _cold_run(cli + ["-o", os.path.join(d, "out"), "--force"], env)
        yield ("  the second run, caches filled (target <= 10 s)",
               f"{wall2:.1f} s wall" + (f", compiled again {compile2:.1f} s" if compile2 == compile2 else "")
               + f" (exit {rc2})")
    script = ("import time; t0 = time.perf_counter()\n"
              "from edt_exudyn.engine.case import load_case\nfrom edt_exudyn.engine.forces import compose\n"
              "from edt_exudyn.physics.kernels import integrators\nfrom edt_exudyn.physics.kernels.dop853_arc import dop853_tableau\n"
              "import numba, numpy as np\n"
              "b = compose(load_case('PER1'))\nt1 = time.perf_counter()\n"
              "args = (0.0, np.zeros(6), 1.0, 0.0, 1e-8, 1e-3, np.zeros(2), np.zeros((2, 6)), 1, -np.inf, 16, b, "
              "dop853_tableau())\n"
              "integrators.dop853.compile(tuple(numba.typeof(a) for a in args))\n"
              "print(time.perf_counter() - t1)\n")
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run([sys.executable, "-c", script], env=dict(os.environ, EDT_EXUDYN_CACHE=d),
                             capture_output=True, text=True)
        generic = float(out.stdout.split()[-1]) if out.returncode == 0 and out.stdout.split() else math.nan
    yield ("  baseline: the generic DOP853 loop over every attitude model, alone",
           f"{generic:.1f} s (the default run's whole compile: {compile_s / generic:.2f}x)")
    root = Path(__file__).resolve().parents[2]   # the repository: edt_exudyn/apps/bench.py
    if quick or not (root / ".git").exists() or shutil.which("make") is None:
        return
    with tempfile.TemporaryDirectory() as d:
        clone = os.path.join(d, "clone")
        subprocess.run(["git", "clone", "-q", str(root), clone], check=True)
        env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
        env.update(EDT_EXUDYN_CACHE=os.path.join(d, "cache"), PATH=os.pathsep.join(
            p for p in os.environ.get("PATH", "").split(os.pathsep) if not p.startswith(sys.prefix)))
        wall, compile_s, rc = _cold_run(["make", "-C", clone, "run"], env)
        yield ("`make run` on a fresh clone of HEAD, venv, pip and caches empty (target <= 150 s)",
               f"{wall:.1f} s wall, of which compiling {compile_s:.1f} s (exit {rc})")


# (title, section(repeat, quick) -> rows): `bench --only` matches the titles
SECTIONS = (("propagator", bench_ope9), ("right-hand side", bench_rhs), ("environment", bench_environment),
            ("electrical", bench_electrical), ("current laws", bench_current_laws), ("deorbit", bench_deorbit),
            ("montecarlo (issue 25)", bench_montecarlo),
            ("rigid bar", bench_rigid_bar), ("thermal", bench_thermal), ("flexible tether", _bench_flexible),
            ("start-up", lambda repeat, quick: bench_startup(repeat)),
            ("cold start and output (issue 9)", bench_cold_start), ("first run: compile (issue 20)", bench_first_run))
SECTION_TITLES = tuple(title for title, _ in SECTIONS)


def main(args):
    repeat = max(1, args.repeat)
    if getattr(args, "against", None):
        from edt_exudyn.apps.bench_ab import bench_against
        sections = [(f"A/B against {args.against}", lambda: bench_against(args.against, repeat))]
        return _print_sections(sections, [])
    sections = [(title, lambda fn=fn: fn(repeat, args.quick)) for title, fn in SECTIONS]
    only = [o.lower() for o in (getattr(args, "only", None) or [])]
    return _print_sections(sections, only)


def _print_sections(sections, only):
    for title, fn in sections:
        if only and not any(o in title.lower() for o in only):
            continue
        print(f"[{title}]")
        for label, value in fn():
            print(f"  {label:62s} {value}")
        sys.stdout.flush()
    return 0
