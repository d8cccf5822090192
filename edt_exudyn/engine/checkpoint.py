"""What a run leaves on disk is always usable: run directories, flushed time series, checkpoints.

- :func:`prepare_run_dir` checks the output path before anything runs (a file, an unwritable
  place: exit 2 at once, not after the run), refuses to replace a run already there unless
  ``force`` (or ``resume``), and clears every file a run writes, so nothing stale (a flexible
  run's ``nodes.npz`` under a point-mass run) survives into the new one.
- :class:`RunStream` streams the time series through the writer of ``simulation.output_format``
  (outputs.WRITERS) as the integration goes, so a killed run leaves the rows so far on disk (all
  of them as CSV, through the last checkpoint as Parquet), and writes ``checkpoint.npz`` every
  ``simulation.checkpoint_every_s`` of wall time: the integrator state (t, y, step size,
  evaluations, output row) and the number of rows on disk. ``edt-exudyn run CASE --resume``
  cuts the time series back to the checkpoint's rows (the writer's ``resume``) and continues
  from its state; since the compiled loops' step sequence does not depend on where a run is cut
  (physics/kernels/integrators.py), the resumed files equal an uninterrupted run's.
- :func:`case_fingerprint`: the case file's hash, its overrides and the hash of the resolved
  inputs; a checkpoint (and a sweep, sweep.py) refuses to continue under another one.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import numpy as np

from edt_exudyn.errors import CaseError

CHECKPOINT = "checkpoint.npz"
ENGINE_FILES = ("summary.json", "nodes.npz", CHECKPOINT)


def run_files(d: Path) -> list:
    """Every file of a run that directory ``d`` holds: the time series of any writer (segments
    included), the engine's files and the figures (outputs.RUN_FIGURES)."""
    from edt_exudyn.engine.outputs import RUN_FIGURES, WRITERS, timeseries_name
    names = [p for fmt, w in WRITERS.items() for p in w.run_files(d / timeseries_name(fmt))]
    names += [d / f for f in ENGINE_FILES]
    names += [d / f"{stem}.{ext}" for stem, formats in RUN_FIGURES for ext in formats]
    return [p for p in names if p.exists()]


def file_sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def case_fingerprint(case) -> dict:
    """The identity of a run's inputs: case file hash, overrides, hash of the resolved inputs."""
    inputs = json.dumps(case.to_dict(), sort_keys=True, default=str)
    return {"case_file": str(case.path), "case_file_sha256": file_sha256(case.path),
            "overrides": [str(o) for o in case.overrides],
            "inputs_sha256": hashlib.sha256(inputs.encode()).hexdigest()}


def check_output_dir(outdir, name) -> Path:
    """OUTDIR/NAME created and writable, or a CaseError naming ``-o`` (before the run starts)."""
    outdir = Path(outdir)
    d = outdir / name
    for p in (outdir, d):
        if p.exists() and not p.is_dir():
            raise CaseError("-o", str(p), "is a file, not a directory")
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / f".write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise CaseError("-o", str(d), f"cannot write there ({exc.strerror or exc})") from None
    return d


def _why_no_checkpoint(d: Path) -> str:
    """Why a run directory has no checkpoint, from its summary: no run, a run that ended, or one
    stopped before its first checkpoint (simulation.checkpoint_every_s of wall after the start)."""
    try:
        stop = str(json.loads((d / "summary.json").read_text()).get("stop_reason", ""))
    except (OSError, ValueError):
        return "no run there"
    if stop.startswith("interrupted"):
        return ("the run there was interrupted before its first checkpoint, written after "
                "simulation.checkpoint_every_s of wall: --force starts it again")
    return "the run there finished"


def prepare_run_dir(outdir, name, *, force=False, resume=False) -> Path:
    """The run directory OUTDIR/NAME, checked and cleared for a new run (module docstring)."""
    d = check_output_dir(outdir, name)
    present = [p.name for p in run_files(d)]
    if resume:
        if not (d / CHECKPOINT).exists():
            raise CaseError(d, "--resume", f"nothing to resume: no {CHECKPOINT} ({_why_no_checkpoint(d)})")
        return d
    if present and not force:
        raise CaseError(d, "", f"holds a run ({', '.join(present)}): use --force to replace it"
                        + (" or --resume to continue it" if CHECKPOINT in present else ""))
    for f in present:
        (d / f).unlink()
    for f in d.glob("*.part"):
        f.unlink()
    return d


def _atomic_savez(path: Path, **arrays):
    """Write an .npz through a temporary name: a failed write keeps the last checkpoint whole."""
    from edt_exudyn.errors import WriteError
    tmp = path.with_name(path.name + ".part")
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise WriteError(path, exc, "the rows written so far and the last checkpoint are kept") from None


def load_checkpoint(path, case) -> dict:
    """The state saved by :meth:`RunStream.checkpoint`, checked: a readable archive holding the
    row count, the fingerprint and a finite time, written for ``case``'s inputs; else one
    CaseError naming the file and the problem (nothing is overwritten before this)."""
    import zipfile
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            state = {k: z[k] for k in z.files}
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise CaseError(path, "", f"not a readable checkpoint ({exc})") from None
    except ValueError:          # numpy's guess at other bytes: "pickled data"
        raise CaseError(path, "", "not a readable checkpoint (not an .npz archive of arrays)") from None
    missing = [k for k in ("rows", "fingerprint", "t") if k not in state]
    if missing:
        raise CaseError(path, "", f"not a run checkpoint: no {', '.join(missing)}")
    try:
        saved = json.loads(str(state.pop("fingerprint")))
        rows, t = int(state["rows"]), float(state["t"])
    except (TypeError, ValueError) as exc:
        raise CaseError(path, "", f"not a run checkpoint ({exc})") from None
    if not isinstance(saved, dict) or rows < 0 or not np.isfinite(t) or t < 0.0:
        raise CaseError(path, "", "not a run checkpoint: its fingerprint, row count or time is invalid")
    now = case_fingerprint(case)
    for key in ("case_file_sha256", "overrides", "inputs_sha256"):
        if saved.get(key) != now[key]:
            raise CaseError(path, "--resume", f"the checkpoint was written for other inputs ({key} differs: "
                            f"{saved.get(key)!r} then, {now[key]!r} now)")
    return state


class RunStream:
    """Time-series rows appended as they are computed, and checkpoints (module docstring).

    ``rows(columns)`` appends a chunk (a dict of equal-length arrays; the first chunk fixes the
    header), ``checkpoint(state, now=False)`` saves the integrator state when
    ``every_s`` of wall time have passed since the last one (or ``now``), ``finish(keep_checkpoint)``
    closes the file. With ``resume``, ``resume_state`` is the saved state and ``prior_columns``
    the rows already on disk.
    """

    def __init__(self, rundir, case, every_s=300.0, *, resume=False):
        from edt_exudyn.engine.outputs import WRITERS, timeseries_name
        fmt = case.simulation.output_format
        self.dir = Path(rundir)
        self.path = self.dir / timeseries_name(fmt)
        self.case = case
        self.every_s = float(every_s)
        self.fingerprint = json.dumps(case_fingerprint(case))
        self.resume_state = None
        self.prior_columns = None
        self.n_rows = 0
        self.names = None
        if resume:
            self.resume_state = load_checkpoint(self.dir / CHECKPOINT, case)
            self.n_rows = int(self.resume_state["rows"])
            self.prior_columns = WRITERS[fmt].resume(self.path, self.n_rows)
            self.names = list(self.prior_columns)
        self.writer = WRITERS[fmt](self.path, self.names, append=resume)
        self.last = time.monotonic()

    def rows(self, columns: dict):
        if self.names is not None and list(columns) != self.names:
            raise RuntimeError(f"time-series columns changed during the run: {list(columns)} after {self.names}")
        self.writer.append(columns)
        self.names = self.writer.names
        self.n_rows += len(columns[self.names[0]])

    def checkpoint(self, state, now=False):
        """Save ``state`` (a dict, or a callable returning it: built only when a checkpoint is due)."""
        if not now and (self.every_s <= 0.0 or time.monotonic() - self.last < self.every_s):
            return
        if callable(state):
            state = state()
        self.writer.sync()
        _atomic_savez(self.dir / CHECKPOINT, rows=np.int64(self.n_rows), fingerprint=np.str_(self.fingerprint),
                      **{k: np.asarray(v) for k, v in state.items()})
        self.last = time.monotonic()

    def abandon(self):
        """The run failed before its end: close the file, and remove it if no row was written."""
        from edt_exudyn.errors import WriteError
        try:
            self.writer.close()
        except WriteError:
            pass                  # the write that failed is being reported: the file ends on whole rows
        if self.resume_state is None and self.n_rows == 0 and self.path.exists():
            self.path.unlink()

    def finish(self, keep_checkpoint=False):
        self.writer.sync()
        self.writer.close()
        if not keep_checkpoint and (self.dir / CHECKPOINT).exists():
            (self.dir / CHECKPOINT).unlink()
