"""Issue 20, first contact: the README's first command on empty caches, the kernel-cache test
against numba's own behaviour, short runs, Ctrl-C during the compile, progress that counts
the deorbit."""
import importlib.util
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from edt_exudyn import constants as C
from edt_exudyn.engine.compilation import is_cached
from edt_exudyn.engine.progress import RunProgress, descent_fraction, perigee_altitude_m
from edt_exudyn.engine.simulation import run_case

CLI = [sys.executable, "-m", "edt_exudyn"]


def _cold_env(tmp_path):
    return dict(os.environ, EDT_EXUDYN_CACHE=str(tmp_path / "cache"))


def check_first_command(stderr: str, run_dir: Path, second_cmd, env):
    """The first command's promises: it compiled and said so, printed no traceback and wrote the
    run into ``run_dir``; ``second_cmd`` then finds everything compiled and says nothing of it."""
    assert "compiling the kernels of this run" in stderr, stderr[-2000:]
    assert "Traceback" not in stderr
    for name in ("timeseries.csv", "summary.json", "elements.png"):
        assert (run_dir / name).is_file(), name
    second = subprocess.run(second_cmd, env=env, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr[-2000:]
    assert "compiling" not in second.stderr


# slow (92 s, most of it the compile): .ci/run makes the same check on its own first command, the
# README's `make run` on empty caches (python -m tests.test_first_run --ci-log LOG results/PER1)
@pytest.mark.slow
def test_first_command_on_empty_caches_compiles_says_so_and_writes_the_files(tmp_path):
    """`edt-exudyn run` (the README's `make run`), shortened, in a child with an empty
    EDT_EXUDYN_CACHE: it compiles, says so, exits 0 and writes the run; the second run finds
    everything compiled and says nothing of compiling."""
    env = _cold_env(tmp_path)
    cmd = CLI + ["run", "--set", "simulation.duration_days=0.02", "-o", str(tmp_path / "out")]
    first = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stderr[-2000:]
    check_first_command(first.stderr, tmp_path / "out" / "PER1", cmd + ["--force"], env)


_PROBE = textwrap.dedent('''
    import json, sys, importlib.util
    import numba
    numba.config.CACHE_DIR = sys.argv[2]
    spec = importlib.util.spec_from_file_location("probe_kernel", sys.argv[1])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    from edt_exudyn.engine.compilation import is_cached
    before = is_cached(mod.twice)
    mod.twice(2.0)
    print(json.dumps({"predicted": before, "numba_loaded": mod.twice.stats.cache_hits.total() > 0}))
''')


def _probe(source: Path, cache: Path) -> dict:
    import json
    out = subprocess.run([sys.executable, "-c", _PROBE, str(source), str(cache)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_is_cached_predicts_what_numba_loads(tmp_path):
    """Reference: numba's own cache statistics in a fresh process. The prediction is made
    before the call; numba then loads from the cache or compiles. Covered: nothing cached,
    cached, the same source at another path (a second clone or a wheel install), the same
    path with the source changed (an update)."""
    source = tmp_path / "a" / "kernel.py"
    source.parent.mkdir()
    source.write_text("import numba\n\n@numba.njit(cache=True)\ndef twice(x):\n    return 2.0 * x\n")
    cache = tmp_path / "numba"
    assert _probe(source, cache) == {"predicted": False, "numba_loaded": False}
    assert _probe(source, cache) == {"predicted": True, "numba_loaded": True}
    clone = tmp_path / "b" / "kernel.py"
    clone.parent.mkdir()
    clone.write_text(source.read_text())
    assert _probe(clone, cache) == {"predicted": False, "numba_loaded": False}
    source.write_text(source.read_text().replace("2.0 * x", "x + x + 0.0"))     # an update of the file
    assert _probe(source, cache) == {"predicted": False, "numba_loaded": False}
    assert _probe(source, cache) == {"predicted": True, "numba_loaded": True}


def test_is_cached_is_false_for_a_kernel_never_compiled(tmp_path, monkeypatch):
    import numba
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    source = tmp_path / "fresh_kernel.py"
    source.write_text("import numba\n\n@numba.njit(cache=True)\ndef thrice(x):\n    return 3.0 * x\n")
    spec = importlib.util.spec_from_file_location("fresh_kernel", source)
    mod = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, mod)
    spec.loader.exec_module(mod)
    assert not is_cached(mod.thrice)
    assert mod.thrice(1.0) == 3.0
    assert is_cached(mod.thrice)


@pytest.mark.parametrize("case, short_s", [("OPE1", 86.4), ("EM1-tape", 30.0)])
def test_a_run_shorter_than_its_output_step_has_the_start_and_final_rows(case, short_s):
    """Reference: a longer run of the same case sampled at short_s (its row there)."""
    short = run_case(case, {"simulation.duration_days": short_s / 86400.0, "simulation.output_step_s": 600.0})
    assert short.summary["success"]
    t = short.columns["t_s"]
    assert t.size == 2 and t[0] == 0.0 and t[1] == pytest.approx(short_s, abs=1e-9)
    longer = run_case(case, {"simulation.duration_days": 4 * short_s / 86400.0, "simulation.output_step_s": short_s})
    k = int(np.argmin(np.abs(longer.columns["t_s"] - short_s)))
    assert longer.columns["t_s"][k] == pytest.approx(short_s, abs=1e-9)
    for name in ("x_m", "y_m", "z_m"):
        assert short.columns[name][0] == longer.columns[name][0]
        # two step sequences of one adaptive integrator at rtol ~1e-8..1e-10 on a 7e6 m radius
        assert short.columns[name][1] == pytest.approx(longer.columns[name][k], abs=0.05)
    for name in ("vx_m_s", "vy_m_s", "vz_m_s"):
        assert short.columns[name][1] == pytest.approx(longer.columns[name][k], abs=1e-4)


def test_ctrl_c_during_the_first_compile_exits_130_at_once(tmp_path):
    env = _cold_env(tmp_path)
    proc = subprocess.Popen(CLI + ["run", "-o", str(tmp_path / "out")], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = ""
        deadline = time.monotonic() + 120
        while "compiling" not in line and time.monotonic() < deadline:
            line = proc.stderr.readline()
            assert line or proc.poll() is None, "the run ended before compiling"
        assert "compiling" in line
        time.sleep(2.0)                     # inside the compile, the helper process running
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=30)
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert rc == 130
    assert elapsed < 15.0                  # "at once": not after the minute the compile takes
    assert not (tmp_path / "out" / "PER1" / "summary.json").exists()
    # the helper process ended with it
    time.sleep(0.5)
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue
            assert not ("edt_exudyn.engine.compilation" in cmd and str(tmp_path) in Path(f"/proc/{pid}/environ")
                        .read_bytes().decode(errors="replace")), "the compile helper outlived its run"


def test_perigee_altitude_matches_the_recorded_elements():
    """Reference: the recorder's osculating a and e (physics/kernels/frames.osculating_elements)."""
    res = run_case("PER1", {"simulation.duration_days": 0.05})
    cols = res.columns
    for k in range(0, cols["t_s"].size, 7):
        y = [cols[n][k] for n in ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s")]
        expected = cols["a_m"][k] * (1.0 - cols["e"][k]) - C.R_EARTH_M
        assert perigee_altitude_m(y) == pytest.approx(expected, abs=1e-3)


def test_descent_fraction_limits():
    assert descent_fraction(600e3, 600e3, 200e3) == 0.0
    assert descent_fraction(600e3, 400e3, 200e3) == pytest.approx(0.5)
    assert descent_fraction(600e3, 150e3, 200e3) == 1.0
    assert descent_fraction(600e3, 400e3, 0.0) == 0.0            # no stop altitude: time only
    assert descent_fraction(600e3, math.inf, 200e3) == 0.0       # escaping: nothing fell


def test_deorbit_progress_ends_full_when_the_stop_altitude_comes_first(tmp_path):
    """PER1 reaches 200 km at ~29 of its 400 days: the bar counts the perigee's descent, so it
    ends full (it ended at 7 % counting days)."""
    from edt_exudyn.engine.case import load_case
    case = load_case("PER1", {"simulation.stop_altitude_km": 500.0, "simulation.duration_days": 400.0})
    with open(tmp_path / "bar.txt", "w") as fh:
        bar = RunProgress(case, file=fh, delay_s=0.0)
        res = run_case(case, progress=bar)
        bar.close()
    assert res.summary["deorbit_days"] is not None and res.summary["deorbit_days"] < 40.0
    assert bar.bar.n == RunProgress.STEPS
    assert res.summary["simulated_days"] / 400.0 < 0.1


if __name__ == "__main__":
    # .ci/run, after the README's first command on empty caches: python -m tests.test_first_run
    # --ci-log LOG RUN_DIR (LOG: that command's output; RUN_DIR: the run it wrote)
    import argparse
    import tempfile
    parser = argparse.ArgumentParser()
    parser.add_argument("--ci-log", required=True, type=Path)
    parser.add_argument("run_dir", type=Path)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        check_first_command(args.ci_log.read_text(errors="replace"), args.run_dir,
                            CLI + ["run", "--set", "simulation.duration_days=0.02", "-o", tmp], dict(os.environ))
    print(f"tests.test_first_run: the first command compiled, said so and wrote {args.run_dir}; "
          "a second run compiled nothing")
