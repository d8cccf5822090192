"""``edt-exudyn bench`` entries of the flexible tether: simulated days per CPU day on one core at
the default settings, side by side with the explicit reference run in the same process, and the
accuracy the default reaches against that reference.

Models (the issue's): EM1-tape (passive tape, 4x4 EGM2008 harmonics, which include J2; IGRF,
IRI and MSIS tables; segment-wise OML at every right-hand-side evaluation) with
- 41 mass points: the lumped-mass chain with N = 40 elements (39 free points and two rigid bodies),
- 10 ANCF cable elements;
and PER1-flexible's 20-element chain (issue 23 item 4's target: full loads, drag, lateral damping,
the libration switch, rows every 600 s).
Each model runs three ways in one process: in the centre-of-mass frame (``simulation.flex_frame =
"com_relative"`` at its default step, issue 23 item 4: the default), in the inertial frame at
generalized-alpha's 0.5 s (the old default), and the explicit RK44 reference (inertial); the first two
measured against the third. Common: a Newton Jacobian per step (solve.py), the later iterations of a step
on the first one's OML solution (model.FlexibleLoads), the tension-only active set (chain), the
bodies' gravity-gradient torques and the libration switch's measure at every step.

Speed: the integration's CPU time (``time.process_time``, one thread; the machine is shared, so
CPU time is less noisy than wall time, which is reported too), median of ``repeat`` runs of
``speed_days`` after a warm-up run (compiled kernels and tables loaded). Reference: explicit RK44
at its stable step (solve.stable_step_s: 0.8 of the stability limit of the highest axial mode,
2.7 ms for the chain, 5.4 ms for ANCF) over ``accuracy_days`` (0.05; 0.005 with ``quick``);
accuracy: centre of mass, end mass, shape (largest point offset from the centre of mass) and
tension (largest element difference; ANCF: the force the elements transmit to their nodes) at the end and at worst.

Published (the paper, Section 6): EDTSim, 41 mass points, 2.4 days per day (3.40 GHz CPU); DYNAT,
10 continuous elements, 1.2 days per day (4.2 GHz CPU).
"""
from __future__ import annotations

import statistics
import time

import numpy as np

PUBLISHED = {"lumped_mass": (2.4, "EDTSim, 41 mass points, 3.40 GHz"),
             "ancf": (1.2, "DYNAT, 10 continuous elements, 4.2 GHz")}
MODELS = (("EM1-tape", "lumped_mass", 40, "41 mass points (lumped, N = 40)", 600.0),
          ("EM1-tape", "ancf", 10, "10 ANCF elements", 600.0),
          ("PER1-flexible", "lumped_mass", 20, "PER1-flexible, 20-element chain", 600.0))
REFERENCE_SOLVER = "rk44"
# the variants run side by side: label, case overrides, step (None: the default)
VARIANTS = (("centre-of-mass frame, its default step (the default)", ("simulation.flex_frame=com_relative",), None),
            ("inertial frame, 0.5 s (the old default)", ("simulation.flex_frame=inertial",), 0.5))


def _case(name, attitude, elements, extra=()):
    from edt_exudyn.engine.case import load_case
    # the case's own step setting is replaced by the default (0) so that the frame's default step applies
    return load_case(name, [f"tether.attitude={attitude}", f"tether.elements={elements}", "simulation.flex_step_s=0",
                            *extra])


def _run(ctx, y0, duration_s, step_s=None, solver=None, output_step_s=600.0):
    from edt_exudyn.engine.flexible_driver import run_flexible
    cpu0, wall0 = time.process_time(), time.perf_counter()
    traj = run_flexible(ctx, y0, solver=solver, step_s=step_s, duration_s=duration_s,
                        output_step_s=min(output_step_s, duration_s))
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    if not traj.success:
        raise RuntimeError(f"flexible bench run failed: {traj.message}")
    return traj, cpu, wall


def _errors(run, ref):
    """Centre of mass, end mass, shape, tension and in-plane libration of ``run`` against ``ref``."""
    cm_err = np.linalg.norm(run.cm_position_m - ref.cm_position_m, axis=1)
    end_err = np.linalg.norm(run.body_positions_m[:, 1] - ref.body_positions_m[:, 1], axis=1)
    shape_err = np.max(np.linalg.norm((run.positions_m - run.cm_position_m[:, None])
                                      - (ref.positions_m - ref.cm_position_m[:, None]), axis=2), axis=1)
    return {"cm_error_m": float(cm_err[-1]), "end_error_m": float(end_err[-1]), "cm_error_max_m": float(cm_err.max()),
            "shape_error_m": float(shape_err.max()),
            "tension_error_N": float(np.max(np.abs(run.tension_N - ref.tension_N))),
            "libration_error_deg": float(np.max(np.abs(run.libration_inplane_deg - ref.libration_inplane_deg))),
            "tension_max_N": float(ref.tension_N.max())}


def measure(name, attitude, elements, *, repeat=3, speed_days=0.05, accuracy_days=0.05, output_step_s=600.0):
    """Speed (sim days per CPU day) and accuracy (m, N, deg) of one model in each of VARIANTS against
    the explicit reference (its own speed in ``reference_days_per_cpu_day``); a dict per variant."""
    from edt_exudyn.engine.context import build_context
    from edt_exudyn.physics.orbit import orbit_state
    contexts = [build_context(_case(name, attitude, elements, extra)) for _, extra, _ in VARIANTS]
    y0 = orbit_state(_case(name, attitude, elements))
    for ctx, (_, _, step) in zip(contexts, VARIANTS):
        _run(ctx, y0, 120.0, step)        # warm-up: compiled kernels, tables
    output = min(output_step_s, accuracy_days * 86400.0 / 10)
    reference, ref_cpu, _ = _run(contexts[1], y0, accuracy_days * 86400.0, solver=REFERENCE_SOLVER,
                                 output_step_s=output)
    out = []
    for ctx, (label, _, step) in zip(contexts, VARIANTS):
        cpus, walls = [], []
        for _ in range(repeat):
            traj, cpu, wall = _run(ctx, y0, speed_days * 86400.0, step, output_step_s=output_step_s)
            cpus.append(cpu)
            walls.append(wall)
        acc, _, _ = _run(ctx, y0, accuracy_days * 86400.0, step, output_step_s=output)
        steps_done = traj.run.solver_stats["steps"] if traj.run.solver_stats else 0
        out.append(dict(_errors(acc.run, reference.run), label=label, frame=ctx.case.simulation.flex_frame,
                        step_s=traj.run.step_s, days_per_cpu_day=speed_days * 86400.0 / statistics.median(cpus),
                        days_per_wall_day=speed_days * 86400.0 / statistics.median(walls),
                        accuracy_days=accuracy_days, loads_per_step=traj.nfev / max(steps_done, 1),
                        reference_step_s=reference.run.step_s,
                        reference_days_per_cpu_day=accuracy_days * 86400.0 / ref_cpu))
    return out


def bench_flexible(repeat=3, quick=False):
    """Bench lines [(label, value)] for each of MODELS in each of VARIANTS, with the RK44 reference."""
    speed_days = 0.01 if quick else 0.05
    accuracy_days = 0.005 if quick else 0.05
    lines = []
    for name, attitude, elements, label, output_step_s in MODELS:
        results = measure(name, attitude, elements, repeat=repeat, speed_days=speed_days,
                          accuracy_days=accuracy_days, output_step_s=output_step_s)
        first = results[0]
        lines.append((f"{name} flexible, {label}: explicit {REFERENCE_SOLVER} at "
                      f"{first['reference_step_s'] * 1e3:.2g} ms (reference)",
                      f"{first['reference_days_per_cpu_day']:,.0f} sim days/CPU day"))
        for r in results:
            lines += [
                (f"  {r['label']} ({r['frame']} frame, generalized-alpha {r['step_s']:g} s)",
                 f"{r['days_per_cpu_day']:,.0f} sim days/CPU day (wall {r['days_per_wall_day']:,.0f}; "
                 f"{r['loads_per_step']:.1f} load calls/step) -> "
                 f"{r['days_per_cpu_day'] / r['reference_days_per_cpu_day']:,.0f}x the reference, "
                 f"{r['days_per_cpu_day'] / results[-1]['days_per_cpu_day']:.2g}x the inertial 0.5 s"),
                (f"    accuracy after {r['accuracy_days']:g} days vs the explicit run",
                 f"centre of mass {r['cm_error_m']:.3g} m (max {r['cm_error_max_m']:.3g}), end mass "
                 f"{r['end_error_m']:.3g} m, shape {r['shape_error_m']:.3g} m, tension {r['tension_error_N']:.3g} N "
                 f"(of {r['tension_max_N']:.3g} N), in-plane libration {r['libration_error_deg']:.3g} deg"),
            ]
        if attitude in PUBLISHED and name == "EM1-tape":
            published, who = PUBLISHED[attitude]
            lines.append((f"  published ({who})", f"{published:g} sim days/day -> the centre-of-mass frame is "
                          f"{first['days_per_cpu_day'] / published:,.0f}x (target 100x)"))
    return lines


def slack_episodes(days=0.3, output_step_s=600.0, overrides=()):
    """PER1-flexible as shipped (20-element chain, centre-of-mass frame, generalized-alpha at 20 s,
    lateral damping 0) over ``days``: wall and CPU time (``time.process_time``, after a warm-up run that
    compiles), the slack episodes (switches to RK44), their simulated span on RK44, the smallest and largest
    row tension and the mean slack fraction; and RK44's own cost per step on the same system (60 s from the
    start at its stable step). A documented measurement (docs/flexible-convergence.md, "Slack episodes"),
    run as ``python -m edt_exudyn.apps.bench_flexible [days]`` on any tree of the package: an A/B of two
    trees is two processes, so the load they ran under is printed with them."""
    import math
    import os
    from edt_exudyn.engine.flexible_solver import stable_step_s
    from edt_exudyn.engine.simulation import run_case
    from edt_exudyn.physics.tether.model import tether_model
    sets = dict({"simulation.duration_days": days, "simulation.output_step_s": output_step_s}, **dict(overrides))
    run_case("PER1-flexible", {"simulation.duration_days": 1200.0 / 86400.0})          # compile, tables
    load0 = os.getloadavg()[0]
    w0, c0 = time.perf_counter(), time.process_time()
    res = run_case("PER1-flexible", sets)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    switches = res.summary.get("flex_solver_switches") or []
    to_rk = [w for w in switches if w["to"] == REFERENCE_SOLVER]
    backs = [w for w in switches if w["to"] != REFERENCE_SOLVER]
    on_rk_s = sum(b["time_s"] - a["time_s"] for a, b in zip(to_rk, backs))
    if len(to_rk) > len(backs):
        on_rk_s += float(res.columns["t_s"][-1]) - to_rk[-1]["time_s"]
    c1 = time.process_time()
    rk = run_case("PER1-flexible", {"simulation.flex_solver": REFERENCE_SOLVER, "simulation.duration_days": 60.0 / 86400.0,
                                    "simulation.output_step_s": 60.0})
    rk_cpu = time.process_time() - c1
    rk_step_s = 60.0 / math.ceil(60.0 / stable_step_s(tether_model(rk.case), REFERENCE_SOLVER) - 1e-9)
    assert rk.summary["success"], rk.summary["stop_reason"]
    cols = res.columns
    return {"days": days, "wall_s": wall, "cpu_s": cpu, "load_average": (load0, os.getloadavg()[0]),
            "success": res.summary["success"], "stop_reason": res.summary["stop_reason"],
            "episodes": len(to_rk), "rk44_sim_s": on_rk_s, "switches": switches,
            "tension_min_N": float(np.min(cols["tension_min_N"])), "tension_peak_N": float(np.max(cols["tension_max_N"])),
            "slack_fraction_mean": float(np.mean(cols["slack_fraction"])),
            "rk44_step_s": rk_step_s, "rk44_us_per_step": 1e6 * rk_cpu * rk_step_s / 60.0}


if __name__ == "__main__":
    import sys
    found = slack_episodes(float(sys.argv[1]) if len(sys.argv) > 1 else 0.3)
    for key, value in found.items():
        if key != "switches":
            print(f"{key}: {value}")
    for w in found["switches"]:
        print(f"  {w['time_s']:.1f} s {w['from']} -> {w['to']} ({w['step_s']:.4g} s): {w['reason']}")
