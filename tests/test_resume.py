"""Checkpoints: a run killed with SIGKILL mid-run and continued with ``--resume`` writes the same
files as the run never interrupted (the reference: that uninterrupted run, same case, same
machine). The compiled loops' step sequence does not depend on where a run is cut, so the
equality is exact, well inside the integration tolerance."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from edt_exudyn.errors import CaseError
from edt_exudyn.engine.outputs import read_timeseries

CASE = """description = "resume: 8x8 harmonics, long enough to be killed mid-run"
[orbit]
altitude_km = 600.0
inclination_deg = 51.6
[perturbations]
gravity = "harmonics"
gravity_degree = 8
gravity_order = 8
[simulation]
duration_days = {days}
output_step_s = 1800.0
checkpoint_every_s = 0.2
"""


def _cli(*args):
    return [sys.executable, "-m", "edt_exudyn", *map(str, args)]


def _kill_mid_run(case, outdir, rows_before_kill=200):
    """Start the run, SIGKILL it once a checkpoint and some rows are on disk; returns the run dir."""
    rundir = Path(outdir) / case.stem
    p = subprocess.Popen(_cli("run", case, "-o", outdir), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 300:
        ts = rundir / "timeseries.csv"
        if (rundir / "checkpoint.npz").exists() and ts.exists() and ts.stat().st_size > rows_before_kill * 300:
            break
        if p.poll() is not None:
            break
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)
    p.wait()
    return rundir


# docs/user-guide.md, run: the run's own cost and history; function_evaluations counts the few
# evaluations the restart repeats from the checkpoint (measured: 9 more in 2.09 million)
RESUME_MAY_DIFFER = ("wall_time_s", "integration_wall_time_s", "resumed", "function_evaluations")


def test_sigkill_then_resume_equals_uninterrupted_run(tmp_path):
    case = tmp_path / "resume.toml"
    case.write_text(CASE.format(days=400.0))
    rundir = _kill_mid_run(case, tmp_path / "killed")
    assert not (rundir / "summary.json").exists(), "the run finished before the kill: make it longer"
    # what a kill leaves is a valid file of the rows so far (a torn last line at most)
    lines = (rundir / "timeseries.csv").read_bytes().split(b"\n")
    assert len(lines) > 3 and lines[0].startswith(b"t_s,")
    res = subprocess.run(_cli("run", case, "-o", tmp_path / "killed", "--resume"), capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    assert not (rundir / "checkpoint.npz").exists()          # a finished run keeps no checkpoint
    res = subprocess.run(_cli("run", case, "-o", tmp_path / "ref"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    ref = tmp_path / "ref" / case.stem
    assert (rundir / "timeseries.csv").read_bytes() == (ref / "timeseries.csv").read_bytes()
    a, b = (json.loads((d / "summary.json").read_text()) for d in (rundir, ref))
    assert a["resumed"] and not b["resumed"]
    assert a["final_state"] == b["final_state"] and a["stop_reason"] == b["stop_reason"]
    # the user guide's claim: the same files, summary.json included, but for the fields it names
    assert {k: v for k, v in a.items() if k not in RESUME_MAY_DIFFER} == \
        {k: v for k, v in b.items() if k not in RESUME_MAY_DIFFER}


def test_parquet_run_streams_natively_and_resumes_after_sigkill(tmp_path):
    # Reference: the uninterrupted run written as CSV. The Parquet run streams Parquet segments
    # (no CSV is ever written), is killed with rows on disk, resumes, and reads back equal.
    case = tmp_path / "resume.toml"
    case.write_text(CASE.format(days=400.0) + 'output_format = "parquet"\n')
    rundir = tmp_path / "killed" / case.stem
    p = subprocess.Popen(_cli("run", case, "-o", tmp_path / "killed"), stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 300 and p.poll() is None:
        if (rundir / "checkpoint.npz").exists() and len(list(rundir.glob("timeseries.parquet.segment-*"))) >= 3:
            break
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert not (rundir / "summary.json").exists(), "the run finished before the kill: make it longer"
    assert not (rundir / "timeseries.csv").exists()
    res = subprocess.run(_cli("run", case, "-o", tmp_path / "killed", "--resume"), capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    assert sorted(f.name for f in rundir.glob("timeseries*")) == ["timeseries.parquet"]
    res = subprocess.run(_cli("run", case, "-o", tmp_path / "ref", "--set", 'simulation.output_format="csv"'),
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    got, ref = read_timeseries(rundir), read_timeseries(tmp_path / "ref" / case.stem / "timeseries.csv")
    assert list(got) == list(ref)
    for name in ref:
        np.testing.assert_array_equal(got[name], ref[name], err_msg=name)


def test_interrupted_run_resumes_from_where_it_stopped(tmp_path):
    case = tmp_path / "resume.toml"
    case.write_text(CASE.format(days=250.0))
    rundir = tmp_path / "o" / case.stem
    p = subprocess.Popen(_cli("run", case, "-o", tmp_path / "o"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    while not (rundir / "checkpoint.npz").exists():
        time.sleep(0.02)
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=60)
    assert p.returncode == 143
    first = read_timeseries(rundir / "timeseries.csv")
    assert json.loads((rundir / "summary.json").read_text())["stop_reason"].startswith("interrupted")
    # a plain rerun would replace the interrupted run: refused, --resume continues it
    res = subprocess.run(_cli("run", case, "-o", tmp_path / "o"), capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "--resume" in res.stderr
    res = subprocess.run(_cli("run", case, "-o", tmp_path / "o", "--resume"), capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    full = read_timeseries(rundir / "timeseries.csv")
    n = first["t_s"].size
    assert np.array_equal(full["t_s"][:n], first["t_s"]) and np.all(np.diff(full["t_s"]) > 0)
    assert full["t_s"][-1] == pytest.approx(250.0 * 86400.0)


def test_resume_refuses_other_inputs(tmp_path):
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.checkpoint import RunStream, prepare_run_dir

    case_path = tmp_path / "resume.toml"
    case_path.write_text(CASE.format(days=1.0))
    case = load_case(case_path)
    d = prepare_run_dir(tmp_path / "o", case.name)
    stream = RunStream(d, case, 0.0)
    stream.rows({"t_s": np.array([0.0]), "x_m": np.array([1.0])})
    stream.checkpoint({"t": 0.0, "y": np.zeros(6), "h": 1.0, "nfev": 0, "i_out": 1}, now=True)
    stream.writer.close()
    other = load_case(case_path, ["simulation.rtol=1e-8"])
    with pytest.raises(CaseError, match="other inputs"):
        RunStream(d, other, 0.0, resume=True)
    with pytest.raises(CaseError, match="holds a run"):
        prepare_run_dir(tmp_path / "o", case.name)


def test_resume_without_a_checkpoint_says_why(tmp_path):
    """--resume of a run directory without checkpoint.npz names the reason its summary gives: an
    interrupted run that stopped before its first checkpoint is not called finished."""
    from edt_exudyn.engine.checkpoint import prepare_run_dir
    d = tmp_path / "o" / "run"
    d.mkdir(parents=True)
    for stop, said in (("interrupted: stopped by a signal", "interrupted before its first checkpoint"),
                       ("altitude: fell below simulation.stop_altitude_km", "the run there finished")):
        (d / "summary.json").write_text(json.dumps({"stop_reason": stop}))
        with pytest.raises(CaseError, match=said):
            prepare_run_dir(tmp_path / "o", "run", resume=True)
    (d / "summary.json").unlink()
    with pytest.raises(CaseError, match="no run there"):
        prepare_run_dir(tmp_path / "o", "run", resume=True)


FLEX_CASE = """description = "resume: EM1-tape as a 6-element chain with libration control"
epoch = "2000-01-01T00:00:00Z"
[satellite]
model = "satellite_500kg"
[tether]
model = "tether_tape_2km"
attitude = "lumped_mass"
elements = 6
end_mass_kg = 15.0
[electric]
model = "hardware_em1"
libration_limit_deg = 20.0
libration_hysteresis_deg = 2.0
current_ramp_s = 300.0
[orbit]
altitude_km = 600.0
eccentricity = 0.005
inclination_deg = 60.0
[perturbations]
gravity = "harmonics"
gravity_degree = 4
gravity_order = 4
lorentz = true
[environment]
enabled = true
[simulation]
duration_days = 0.5
output_step_s = 60.0
checkpoint_every_s = 0.3
"""
# long enough that the kill lands mid-run in the default centre-of-mass frame (its 10 s steps, full
# Newton: 0.1 simulated days took 0.95 s of wall, and the run finished before the kill; 0.5 days
# ~5 s), 720 rows of exactly 60 s
FLEX_ROWS = 720


# SIGTERM's flexible variant is slow-marked (the 15-minute budget): SIGKILL is the harder case
# (no handler runs: the checkpoint alone carries the run)
@pytest.mark.parametrize("sig", [signal.SIGKILL, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)])
def test_flexible_killed_then_resume_equals_uninterrupted_run(tmp_path, sig):
    # generalized-alpha carries its algorithmic accelerations between steps; the checkpoint holds
    # them with the system state, the tension-only set, the current switch and the loads' state
    # (in the default centre-of-mass frame also the frame's orbit, relative_frame.ComFrame.state).
    # Resumed at most output rows the run repeats the uninterrupted one bit for bit; at some it
    # differs at round-off (measured 8e-8 m in position, 1e-14 of the orbit radius, growing to
    # ~1e-4 of the tension's 0.1 N through EA ~ 7e4 N): state exudyn keeps but does not expose
    # (probably the Newton Jacobian of the previous step). The bounds below are that round-off
    # with margin, far inside the integration tolerance (Newton's relative residual 1e-8, the
    # 0.5 s step's orbit error of ~1 m). SIGKILL resumes from the last periodic checkpoint,
    # SIGTERM from the one written where it stopped
    import edt_exudyn as edt
    case = tmp_path / "flexresume.toml"
    case.write_text(FLEX_CASE)
    rundir = tmp_path / "killed" / case.stem
    p = subprocess.Popen(_cli("run", case, "-o", tmp_path / "killed"), stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE)
    ts = rundir / "timeseries.csv"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 300 and p.poll() is None:
        if (rundir / "checkpoint.npz").exists() and ts.exists() and ts.read_bytes().count(b"\n") > 12:
            break
        time.sleep(0.01)
    p.send_signal(sig)
    p.wait(timeout=60)
    if sig == signal.SIGKILL:
        assert not (rundir / "summary.json").exists(), "the run finished before the kill: make it longer"
    else:
        assert p.returncode == 143
        assert json.loads((rundir / "summary.json").read_text())["stop_reason"].startswith("interrupted")
        assert (rundir / "checkpoint.npz").exists()
    # the kill leaves a valid file of the rows so far, streamed as they were computed
    rows = read_timeseries(ts)
    assert 12 <= rows["t_s"].size < FLEX_ROWS and np.allclose(np.diff(rows["t_s"]), 60.0, rtol=1e-12)
    assert np.all(np.isfinite(rows["tension_max_N"])) and np.all(np.isfinite(rows["I_C_A"]))
    res = subprocess.run(_cli("run", case, "-o", tmp_path / "killed", "--resume"), capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    assert not (rundir / "checkpoint.npz").exists()
    ref = edt.run_case(case)          # uninterrupted, not streamed: the same rows
    full = read_timeseries(ts)
    assert set(full) == set(ref.columns) and np.array_equal(full["t_s"], ref["t_s"])
    assert np.array_equal(full["t_s"][:rows["t_s"].size], rows["t_s"])
    for name in ("x_m", "y_m", "z_m", "alt_m", "a_m"):
        assert np.allclose(full[name], ref[name], rtol=1e-12, atol=1e-5), name
    for name in ("vx_m_s", "vy_m_s", "vz_m_s"):
        assert np.allclose(full[name], ref[name], rtol=0.0, atol=1e-7), name
    for name in ("libration_inplane_deg", "libration_outplane_deg", "current_duty", "I_C_A", "tether_length_m"):
        assert np.allclose(full[name], ref[name], rtol=1e-6, atol=1e-9), name
    assert np.allclose(full["tension_max_N"], ref["tension_max_N"], rtol=1e-3, atol=1e-6)
    nodes = np.load(rundir / "nodes.npz")
    assert set(nodes.files) == set(ref.arrays)
    assert np.allclose(nodes["node_positions_m"], ref.arrays["node_positions_m"], rtol=1e-12, atol=1e-5)
    s = json.loads((rundir / "summary.json").read_text())
    assert s["resumed"] and s["success"] and s["function_evaluations"] == ref.summary["function_evaluations"]
