"""Parameter sweeps: a grid of overrides of one case, run in parallel on local processes or
on a Dask distributed cluster, recorded row by row in ``OUTDIR/NAME/sweep.csv``.

Rows are appended (and flushed) as runs finish, so an interrupted sweep loses nothing;
started again with the same command it skips the rows already recorded. A run that fails
is recorded as failed with its message and does not stop the sweep.
"""
from __future__ import annotations

import csv
import itertools
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

from .case import load_case, parse_override
from .errors import CaseError

RESULT_COLUMNS = ("status", "deorbit_days", "stop_reason", "simulated_days", "final_alt_m", "wall_time_s", "message")


def parse_vary(text: str) -> tuple[str, list]:
    """``KEY=START:STOP:STEP`` (STOP included) or ``KEY=V1,V2,...`` -> (key, values)."""
    if "=" not in text:
        raise CaseError("--vary", text, "expected KEY=START:STOP:STEP or KEY=V1,V2,...")
    key, spec = text.split("=", 1)
    key = key.strip()
    spec = spec.strip()
    if spec.count(":") == 2:
        try:
            start, stop, step = (float(x) for x in spec.split(":"))
        except ValueError:
            raise CaseError("--vary", key, f"START:STOP:STEP must be numbers, got {spec!r}") from None
        if step <= 0 or stop < start:
            raise CaseError("--vary", key, f"needs STEP > 0 and STOP >= START, got {spec!r}")
        n = int(math.floor((stop - start) / step + 1e-9))
        return key, [round(start + k * step, 12) for k in range(n + 1)]
    values = [parse_override(f"{key}={v}")[1] for v in spec.split(",") if v.strip()]
    if not values:
        raise CaseError("--vary", key, "no values given")
    return key, values


def grid(varies: list[tuple[str, list]]) -> list[dict]:
    keys = [k for k, _ in varies]
    return [dict(zip(keys, combo)) for combo in itertools.product(*(v for _, v in varies))]


def _label(value) -> str:
    return repr(value) if isinstance(value, str) else f"{value:g}" if isinstance(value, float) else str(value)


def run_point(case_path: str, base_overrides: list, point: dict) -> dict:
    """One run of the sweep (module level, so that process pools and Dask can ship it)."""
    from .simulation import run_case

    t0 = time.perf_counter()
    row = {k: v for k, v in point.items()}
    try:
        case = load_case(case_path, list(base_overrides) + [(k, v) for k, v in point.items()])
        res = run_case(case)
        s = res.summary
        row.update(status="ok" if s["success"] else "failed", deorbit_days=s["deorbit_days"],
                   stop_reason=s["stop_reason"], simulated_days=s["simulated_days"],
                   final_alt_m=s["final_state"]["alt_m"], message="")
    except Exception as exc:  # a failed run is a row, not the end of the sweep
        row.update(status="failed", deorbit_days=None, stop_reason="error", simulated_days=None,
                   final_alt_m=None, message=f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def _done_points(path: Path, keys: list[str]) -> set:
    if not path.exists():
        return set()
    with open(path, newline="") as fh:
        return {tuple(r[k] for k in keys) for r in csv.DictReader(fh)}


def run_sweep(case, varies, *, outdir="results", base_overrides=(), jobs=None, scheduler=None, progress=True):
    """Run the grid; returns the path of sweep.csv. See the module docstring."""
    base = load_case(case, list(base_overrides))  # fails early on a bad case or override
    points = grid(varies)
    for p in points:  # and on a bad varied key, before anything runs
        load_case(base.path, list(base_overrides) + list(p.items()))
    keys = [k for k, _ in varies]
    out = Path(outdir) / base.name
    out.mkdir(parents=True, exist_ok=True)
    path = out / "sweep.csv"
    done = _done_points(path, keys)
    todo = [p for p in points if tuple(_label(p[k]) for k in keys) not in done]
    new_file = not path.exists()
    fields = keys + list(RESULT_COLUMNS)
    bar = None
    if progress:
        from tqdm import tqdm
        import sys
        bar = tqdm(total=len(points), initial=len(points) - len(todo), unit="run", desc=base.name, file=sys.stderr)
    with open(path, "a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        if new_file:
            writer.writeheader()
            fh.flush()

        def record(row):
            writer.writerow({k: (_label(row[k]) if k in keys else ("" if row.get(k) is None else row[k])) for k in fields})
            fh.flush()
            os.fsync(fh.fileno())
            if bar is not None:
                bar.update(1)

        args = [(str(base.path), list(base_overrides), p) for p in todo]
        if scheduler:
            from dask.distributed import Client, as_completed as dask_completed
            client = scheduler if not isinstance(scheduler, str) else Client(scheduler)
            futures = [client.submit(run_point, *a, pure=False) for a in args]
            for fut in dask_completed(futures):
                record(fut.result())
        elif (jobs or os.cpu_count() or 1) == 1 or len(args) <= 1:
            for a in args:
                record(run_point(*a))
        else:
            with ProcessPoolExecutor(max_workers=jobs or os.cpu_count(), mp_context=get_context("spawn")) as pool:
                futures = [pool.submit(run_point, *a) for a in args]
                for fut in as_completed(futures):
                    record(fut.result())
    if bar is not None:
        bar.close()
    return path


def read_sweep(path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))
