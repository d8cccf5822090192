"""The on-disk cache of built environment tables, bounded in size.

Files live in ``$EDT_EXUDYN_CACHE`` (default ``~/.cache/edt_exudyn``), one ``.npy`` file
per table anchor (ionosphere.py, atmosphere.py), named ``<kind>-<digest>.npy`` after a
hash of everything that determines its content, so the runs of a sweep, and later runs
that reach the same anchors, share them. The compiled kernels sit in the ``numba/``
subdirectory (physics/kernels/jit.py) and are not counted here.

Size cap: ``$EDT_EXUDYN_CACHE_MB`` (default 1024 MB). After every write the least recently
used files (modification time, refreshed at every read) are deleted until the tables fit,
skipping files in use. A file is in use while some live process holds a pin on it: an
empty ``<file>.inuse.<pid>`` beside it, made when a process reads or writes the file and
removed when it lets the anchor go (or at its exit); pins of processes that no longer
exist are ignored and cleared.

Writes go through a temporary file and an atomic rename, so parallel runs race safely; an
unwritable cache only costs the rebuild.
"""
from __future__ import annotations

import atexit
import hashlib
import json
import math
import os
import time
import warnings
from pathlib import Path

import numpy as np

DEFAULT_CAP_MB = 1024.0
SUFFIX = ".npy"
_PIN = ".inuse."
_pinned: set = set()


def cache_dir() -> Path:
    """Directory of built environment tables: $EDT_EXUDYN_CACHE or ~/.cache/edt_exudyn."""
    return Path(os.environ.get("EDT_EXUDYN_CACHE") or Path.home() / ".cache" / "edt_exudyn")


def cap_bytes() -> float:
    """The size cap from $EDT_EXUDYN_CACHE_MB (MB), default 1024."""
    from edt_exudyn.errors import CaseError
    raw = os.environ.get("EDT_EXUDYN_CACHE_MB", "")
    try:
        mb = float(raw) if raw.strip() else DEFAULT_CAP_MB
    except ValueError:
        mb = math.nan
    if not (math.isfinite(mb) and mb >= 0.0):
        raise CaseError("EDT_EXUDYN_CACHE_MB", raw, "must be a size in megabytes, a finite number >= 0 "
                        f"(0 keeps no tables; unset: {DEFAULT_CAP_MB:g})")
    return mb * 1e6


def path_for(kind: str, inputs) -> Path:
    """The file that holds the array built from ``inputs`` (JSON-able)."""
    digest = hashlib.sha256(json.dumps([kind, inputs], sort_keys=True).encode()).hexdigest()[:24]
    return cache_dir() / f"{kind}-{digest}{SUFFIX}"


# ---------------------------------------------------------------- pins (files in use)

def _pin_path(path: Path, pid: int) -> Path:
    return path.with_name(f"{path.name}{_PIN}{pid}")


def pin(path: Path) -> None:
    """Mark ``path`` as in use by this process (eviction skips it)."""
    path = Path(path)
    if path in _pinned:
        return
    try:
        _pin_path(path, os.getpid()).touch()
        _pinned.add(path)
    except OSError:
        pass


def unpin(path: Path) -> None:
    path = Path(path)
    _pinned.discard(path)
    try:
        _pin_path(path, os.getpid()).unlink()
    except OSError:
        pass


@atexit.register
def _unpin_all():
    for path in list(_pinned):
        unpin(path)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def in_use(path: Path) -> bool:
    """Whether a live process holds a pin on ``path`` (stale pins are removed)."""
    path = Path(path)
    held = False
    for p in path.parent.glob(f"{path.name}{_PIN}*"):
        try:
            pid = int(p.name.rsplit(".", 1)[1])
        except ValueError:
            continue
        if _alive(pid):
            held = True
        else:
            try:
                p.unlink()
            except OSError:
                pass
    return held


# ---------------------------------------------------------------- read, write, evict

def load(path: Path):
    """The cached array at ``path`` or None; a hit counts as a use (LRU order) and pins it."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        array = np.load(path)
    except (OSError, ValueError):
        return None                  # a damaged file: the caller rebuilds and overwrites it
    pin(path)
    try:
        os.utime(path)
    except OSError:
        pass
    return array


def store(path: Path, array: np.ndarray) -> None:
    """Write ``array`` at ``path`` (atomic rename), pin it, then enforce the size cap."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp{SUFFIX}")
        np.save(tmp, array)
        os.replace(tmp, path)
    except OSError as exc:
        warnings.warn(f"could not cache {path.name} in {path.parent}: {exc}", stacklevel=2)
        return
    pin(path)
    evict()


def entries(directory: Path | None = None) -> list:
    """(path, bytes, last use as a POSIX time) of every table file, least recently used first."""
    d = Path(directory) if directory is not None else cache_dir()
    out = []
    for p in d.glob(f"*{SUFFIX}"):
        if ".tmp" in p.name:
            continue
        try:
            st = p.stat()
        except OSError:
            continue
        out.append((p, st.st_size, st.st_mtime))
    out.sort(key=lambda e: e[2])
    return out


def evict(cap: float | None = None) -> list:
    """Delete least-recently-used table files, never one in use, until the total fits the
    cap (bytes; default ``cap_bytes()``). Returns the deleted paths."""
    cap = cap_bytes() if cap is None else cap
    files = entries()
    total = sum(size for _, size, _ in files)
    removed = []
    for path, size, _ in files:
        if total <= cap:
            break
        if in_use(path):
            continue
        try:
            path.unlink()
        except OSError:
            continue
        total -= size
        removed.append(path)
    return removed


def clear() -> tuple:
    """Delete every table file not in use; returns (files deleted, bytes freed, files kept in use)."""
    n = freed = kept = 0
    for path, size, _ in entries():
        if in_use(path):
            kept += 1
            continue
        try:
            path.unlink()
        except OSError:
            continue
        n += 1
        freed += size
    for tmp in cache_dir().glob(f"*.tmp{SUFFIX}"):
        try:
            if time.time() - tmp.stat().st_mtime > 3600.0:     # left by a killed writer
                tmp.unlink()
        except OSError:
            pass
    return n, freed, kept


def report() -> str:
    """What ``edt-exudyn cache`` prints: the tables by kind, their size against the cap."""
    d = cache_dir()
    files = entries()
    by_kind: dict = {}
    for path, size, mtime in files:
        kind = path.name.split("-", 1)[0]
        n, total, last = by_kind.get(kind, (0, 0, 0.0))
        by_kind[kind] = (n + 1, total + size, max(last, mtime))
    lines = [f"table cache: {d}"]
    for kind, (n, total, last) in sorted(by_kind.items()):
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(last))
        lines.append(f"  {kind:6s} {n:5d} files {total / 1e6:9.1f} MB   last used {when}")
    total = sum(size for _, size, _ in files)
    n_use = sum(in_use(p) for p, _, _ in files)
    lines.append(f"  total  {len(files):5d} files {total / 1e6:9.1f} MB of {cap_bytes() / 1e6:.0f} MB "
                 f"(EDT_EXUDYN_CACHE_MB), {n_use} in use")
    numba_dir = d / "numba"
    if numba_dir.is_dir():
        size = sum(f.stat().st_size for f in numba_dir.rglob("*") if f.is_file())
        lines.append(f"compiled kernels: {numba_dir} {size / 1e6:.1f} MB (not counted in the cap, kept by --clear)")
    return "\n".join(lines)
