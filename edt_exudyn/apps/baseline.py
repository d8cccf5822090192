"""Baselines a run is compared with on its figures: ``edt-exudyn plot RUN --baseline drag`` runs
(or reuses) the same case without the Lorentz force, the deorbit the satellite would have with
air drag alone, and the figures give the tether's gain in deorbit time.

The baseline run lives beside the run, in ``<RUN>.drag-baseline/``, with the run's case file
and overrides plus ``perturbations.lorentz=false`` recorded in its ``baseline.json``; a later
plot reuses it while those match, and runs it again when they don't.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

BASELINES = {"drag": ["perturbations.lorentz=false"]}


def baseline_run(rundir, kind="drag"):
    """(label, (columns, summary)) of the ``kind`` baseline of the run in ``rundir``."""
    from edt_exudyn.errors import CaseError
    from edt_exudyn.engine.outputs import find_timeseries, read_summary, read_timeseries
    from edt_exudyn.engine.simulation import run_case
    rundir = Path(rundir)
    if kind not in BASELINES:
        raise CaseError("--baseline", kind, f"unknown baseline (known: {', '.join(BASELINES)})")
    summary = read_summary(rundir / "summary.json")
    if not isinstance(summary.get("case_file"), str):
        raise CaseError(rundir / "summary.json", "case_file", "missing: the run cannot be repeated without the Lorentz force")
    overrides = list(summary.get("overrides", [])) + BASELINES[kind]
    out = rundir.with_name(f"{rundir.name}.{kind}-baseline")
    record = {"case_file": summary["case_file"], "overrides": overrides}
    done = out / "summary.json"
    try:
        if done.is_file() and find_timeseries(out) is not None and \
                json.loads((out / "baseline.json").read_text()) == record:
            return _label(kind), (read_timeseries(out), read_summary(done))
    except (OSError, ValueError):
        pass                          # no record, or a damaged one: run it again
    result = run_case(summary["case_file"], overrides)
    result.summary["case"] = out.name
    result.case = dataclasses.replace(result.case, name=out.name)     # written as <RUN>.<kind>-baseline/
    result.write(out.parent)
    (out / "baseline.json").write_text(json.dumps(record) + "\n")
    return _label(kind), (result.columns, read_summary(done))


def _label(kind) -> str:
    return {"drag": "drag only (no Lorentz force)"}[kind]
