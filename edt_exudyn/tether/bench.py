"""``edt-exudyn bench`` entries of the flexible tether: simulated days per CPU day on one core, each
with the accuracy it reaches at that speed, side by side with the paper's published figures.

Models (the issue's): EM1-tape (passive tape, 4x4 EGM2008 harmonics, which include J2; IGRF,
IRI and MSIS tables; segment-wise OML at every right-hand-side evaluation) with
- 41 mass points: the lumped-mass chain with N = 40 elements (39 free points and two rigid bodies),
- 10 ANCF cable elements.
Both run with generalized-alpha at the default 0.5 s step (full Newton, solve.py) and material
damping 0.01; ``steps`` adds other steps (e.g. 1 s) for the speed/accuracy trade-off.

Speed: the integration's CPU time (``time.process_time``, one thread; the machine is shared, so
CPU time is less noisy than wall time, which is reported too), median of ``repeat`` runs of
``speed_days`` after a warm-up run (compiled kernels and tables loaded). Accuracy: centre-of-mass
and end-mass positions after ``accuracy_days`` (1 day; 0.05 with ``quick``) against a run of the
same model at 0.125 s, whose own error is ~16x smaller (second order; tests/test_flexible.py checks
generalized-alpha at 0.125 s against RK44 on the ANCF tether, where exudyn's modified Newton and
steps below 0.1 s go wrong, see solve.py).

Published (the paper, Section 6): EDTSim, 41 mass points, 2.4 days per day (3.40 GHz CPU); DYNAT,
10 continuous elements, 1.2 days per day (4.2 GHz CPU).
"""
from __future__ import annotations

import statistics
import time

import numpy as np

PUBLISHED = {"lumped_mass": (2.4, "EDTSim, 41 mass points, 3.40 GHz"),
             "ancf": (1.2, "DYNAT, 10 continuous elements, 4.2 GHz")}
MODELS = (("lumped_mass", 40, "41 mass points (lumped, N = 40)"), ("ancf", 10, "10 ANCF elements"))
REFERENCE_STEP_S = 0.125


def _case(attitude, elements):
    from ..case import load_case
    return load_case("EM1-tape", [f"tether.attitude={attitude}", f"tether.elements={elements}",
                                  "simulation.flex_solver=generalized_alpha"])


def _run(case, blocks, y0, duration_s, step_s, output_step_s=600.0):
    from .run import run_flexible
    cpu0, wall0 = time.process_time(), time.perf_counter()
    traj = run_flexible(case, blocks, y0, solver="generalized_alpha", step_s=step_s, duration_s=duration_s,
                        output_step_s=min(output_step_s, duration_s))
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    if not traj.success:
        raise RuntimeError(f"flexible bench run failed: {traj.message}")
    return traj, cpu, wall


def measure(attitude, elements, *, repeat=3, speed_days=0.05, accuracy_days=1.0, steps=(0.5,)):
    """Speed (sim days per CPU day) and accuracy (m) of one model at each step; a dict per step."""
    from ..forces import compose
    from ..simulation import initial_state
    case = _case(attitude, elements)
    blocks = compose(case)
    y0 = initial_state(case)
    _run(case, blocks, y0, 120.0, 0.5)        # warm-up: compiled kernels, tables
    reference, ref_cpu, _ = _run(case, blocks, y0, accuracy_days * 86400.0, REFERENCE_STEP_S)
    out = []
    for step in steps:
        cpus, walls = [], []
        for _ in range(repeat):
            traj, cpu, wall = _run(case, blocks, y0, speed_days * 86400.0, step)
            cpus.append(cpu)
            walls.append(wall)
        acc, acc_cpu, _ = _run(case, blocks, y0, accuracy_days * 86400.0, step)
        run, ref = acc.run, reference.run
        cm_err = np.linalg.norm(run.cm_position_m - ref.cm_position_m, axis=1)
        end_err = np.linalg.norm(run.body_positions_m[:, 1] - ref.body_positions_m[:, 1], axis=1)
        shape_err = np.max(np.linalg.norm((run.positions_m - run.cm_position_m[:, None])
                                          - (ref.positions_m - ref.cm_position_m[:, None]), axis=2), axis=1)
        steps_done = traj.run.solver_stats["steps"] if traj.run.solver_stats else 0
        out.append({
            "step_s": step, "days_per_cpu_day": speed_days * 86400.0 / statistics.median(cpus),
            "days_per_wall_day": speed_days * 86400.0 / statistics.median(walls),
            "days_per_cpu_day_long": accuracy_days * 86400.0 / acc_cpu,
            "cm_error_m": float(cm_err[-1]), "end_error_m": float(end_err[-1]),
            "cm_error_max_m": float(cm_err.max()), "shape_error_m": float(shape_err.max()),
            "accuracy_days": accuracy_days, "loads_per_step": traj.nfev / max(steps_done, 1),
            "reference_days_per_cpu_day": accuracy_days * 86400.0 / ref_cpu,
        })
    return out


def bench_flexible(repeat=3, quick=False, *, steps=(0.5,)):
    """Bench lines [(label, value)] for the 41-mass-point chain and the 10-element ANCF tether."""
    speed_days = 0.01 if quick else 0.05
    accuracy_days = 0.05 if quick else 1.0
    lines = []
    for attitude, elements, label in MODELS:
        published, who = PUBLISHED[attitude]
        for r in measure(attitude, elements, repeat=repeat, speed_days=speed_days, accuracy_days=accuracy_days,
                         steps=steps):
            lines += [
                (f"EM1-tape flexible, {label}, generalized-alpha {r['step_s']:g} s",
                 f"{r['days_per_cpu_day']:,.0f} sim days/CPU day (wall {r['days_per_wall_day']:,.0f}; "
                 f"{r['loads_per_step']:.1f} load calls/step)"),
                (f"  accuracy after {r['accuracy_days']:g} day(s) vs a {REFERENCE_STEP_S:g} s run",
                 f"centre of mass {r['cm_error_m']:.3g} m, end mass {r['end_error_m']:.3g} m, "
                 f"shape {r['shape_error_m']:.3g} m"),
                (f"  published ({who})", f"{published:g} sim days/day -> this is "
                 f"{r['days_per_cpu_day'] / published:,.0f}x (target 100x)"),
            ]
    return lines
