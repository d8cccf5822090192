"""Files a scientist opens elsewhere: timeseries.csv (one header row, SI units in the
names) and summary.json (resolved inputs, versions, wall time, final state, stop reason)."""
from __future__ import annotations

import json
import math
import os
from importlib import metadata
from pathlib import Path

import numpy as np

DEPENDENCIES = ("numpy", "scipy", "numba", "exudyn", "pymsis", "PyIRI", "matplotlib")


def versions() -> dict:
    out = {}
    for name in ("edt_exudyn",) + DEPENDENCIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def write_timeseries(path: Path, columns: dict):
    """CSV with one header row; written to a temporary name first so a crash leaves no half file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=np.float64) for n in names]) if names else np.empty((0, 0))
    tmp = path.with_suffix(".csv.part")
    np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="", fmt="%.15g")
    os.replace(tmp, path)


def read_timeseries(path: Path) -> dict:
    path = Path(path)
    with open(path) as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, j] for j, n in enumerate(names)}


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, Path):
        return str(x)
    return x


def write_summary(path: Path, summary: dict):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.part")
    tmp.write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    os.replace(tmp, path)
