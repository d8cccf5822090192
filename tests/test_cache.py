"""cache.py: the size cap, least-recently-used eviction that spares files in use, the CLI."""
import os
import subprocess
import sys

import numpy as np
import pytest

from edt_exudyn.physics import cache
from edt_exudyn.apps import cli


@pytest.fixture
def cache_root(tmp_path, monkeypatch):
    monkeypatch.setenv("EDT_EXUDYN_CACHE", str(tmp_path))
    monkeypatch.delenv("EDT_EXUDYN_CACHE_MB", raising=False)
    yield tmp_path
    for p in list(cache._pinned):
        if p.parent == tmp_path:
            cache.unpin(p)


def _file(root, name, mb, last_use):
    path = root / f"{name}.npy"
    np.save(path, np.zeros(int(mb * 1e6 / 8)))
    os.utime(path, (last_use, last_use))
    return path


def test_cap_evicts_least_recently_used_first(cache_root, monkeypatch):
    # Reference: the order of last use set by hand; 4 files of 1 MB under a 2.5 MB cap.
    files = [_file(cache_root, f"msis-{i}", 1.0, 1e9 + i) for i in range(4)]
    cache.load(files[0])                            # a read is a use: now the most recent
    cache.unpin(files[0])
    monkeypatch.setenv("EDT_EXUDYN_CACHE_MB", "2.5")
    removed = cache.evict()
    assert removed == [files[1], files[2]]
    assert [p.exists() for p in files] == [True, False, False, True]


def test_cap_never_evicts_a_file_in_use(cache_root):
    # Reference: pins held by this process and by another live process; a stale pin (of a
    # process that has exited) does not protect its file.
    files = [_file(cache_root, f"iri-{i}", 1.0, 1e9 + i) for i in range(4)]
    cache.pin(files[0])                                                   # in use here
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        cache._pin_path(files[1], other.pid).touch()                      # in use by another process
        dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                              text=True).stdout.strip()
        cache._pin_path(files[2], int(dead)).touch()                      # its process has exited
        removed = cache.evict(cap=0.0)
        assert removed == [files[2], files[3]]
        assert files[0].exists() and files[1].exists()
        assert not cache._pin_path(files[2], int(dead)).exists()          # stale pin cleared
    finally:
        other.kill()
        other.wait()
    cache.unpin(files[0])
    assert cache.evict(cap=0.0) == [files[0], files[1]]                   # no live pins left


def test_store_enforces_the_cap_and_keeps_what_it_wrote(cache_root, monkeypatch):
    # Reference: sizes. 3 x 1 MB + 0.4 MB under a 1.5 MB cap: the two oldest go.
    old = [_file(cache_root, f"msis-old{i}", 1.0, 1e9 + i) for i in range(3)]
    monkeypatch.setenv("EDT_EXUDYN_CACHE_MB", "1.5")
    new = cache.path_for("msis", {"x": 1})
    cache.store(new, np.zeros(50_000))
    assert new.exists() and not any(p.exists() for p in old[:2]) and old[2].exists()
    # the file just written is in use by its writer: it survives a cap smaller than itself
    big = cache.path_for("msis", {"x": 2})
    cache.store(big, np.zeros(250_000))
    assert big.exists() and not old[2].exists()


def test_cache_command_shows_and_clears(cache_root, capsys):
    _file(cache_root, "iri-a", 2.0, 1e9)
    kept = _file(cache_root, "msis-b", 1.0, 1e9)
    cache.pin(kept)
    assert cli.main(["cache"]) == 0
    out = capsys.readouterr().out
    assert "iri" in out and "msis" in out and "of 1024 MB" in out and "1 in use" in out
    assert cli.main(["cache", "--clear"]) == 0
    out = capsys.readouterr().out
    assert "removed 1 table files" in out and "kept 1 in use" in out
    assert kept.exists() and not (cache_root / "iri-a.npy").exists()


@pytest.mark.parametrize("raw", ["garbage", "-5", "nan", "inf"])
def test_a_bad_cache_cap_is_refused_before_any_work(raw, monkeypatch, capsys):
    # Reference: the contract for bad input (exit 2, one line naming the setting and the reason)
    from edt_exudyn.apps import cli
    monkeypatch.setenv("EDT_EXUDYN_CACHE_MB", raw)
    assert cli.main(["cache"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: EDT_EXUDYN_CACHE_MB: ") and "megabytes" in err
