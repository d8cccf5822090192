"""Nothing lost, nothing silent: stop reasons, signals, run directories and sweep files.

References: Kepler's equation for the impact times, the run's own uninterrupted files for the
interrupted ones (rows must be a prefix, never lost), the process table for leaked workers.
"""
import gc
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import edt_exudyn as edt
from edt_exudyn import constants as C
from edt_exudyn.errors import CaseError
from edt_exudyn.engine.forces import compose
from edt_exudyn.physics.kernels import status as S
from edt_exudyn.engine.propagator import propagate
from edt_exudyn.engine.simulation import initial_state
from edt_exudyn.engine.status import MESSAGES
from edt_exudyn.apps.sweep import parse_vary, read_sweep, run_sweep

KEPLER = """description = "reliability: Kepler orbit"
[orbit]
altitude_km = 600.0
inclination_deg = {inc}
[perturbations]
gravity = "{gravity}"
[simulation]
duration_days = {days}
output_step_s = {step}
checkpoint_every_s = 0.2
"""


def _case(tmp_path, name="kep", inc=51.6, gravity="kepler", days=0.2, step=60.0, extra=""):
    p = tmp_path / f"{name}.toml"
    p.write_text(KEPLER.format(inc=inc, gravity=gravity, days=days, step=step) + extra)
    return p


def cli(*args, timeout=300, **kw):
    return subprocess.run([sys.executable, "-m", "edt_exudyn", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, **kw)


def popen(*args):
    return subprocess.Popen([sys.executable, "-m", "edt_exudyn", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_for(path: Path, timeout=120.0):
    t0 = time.monotonic()
    while not path.exists():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"{path} did not appear within {timeout} s")
        time.sleep(0.05)


def _one_line_error(res):
    assert res.returncode == 2, res.stderr
    # one line naming the problem (other lines: the first run's compile notice and warnings)
    errors = [line for line in res.stderr.splitlines() if line.startswith("error:")]
    assert "Traceback" not in res.stderr and len(errors) == 1, res.stderr


# ---- stop reasons -------------------------------------------------------------------------------
def _time_to_radius(a, e, r_target, mu=C.MU_EARTH_M3_S2):
    """Kepler's equation: time from apogee down to radius r_target (a(1-e) < r_target < a(1+e))."""
    E = math.acos((1.0 - r_target / a) / e)           # eccentric anomaly on the way to perigee
    M_target = 2 * math.pi - (E - e * math.sin(E))      # outbound from perigee is E; inbound is 2 pi - E
    return (M_target - math.pi) * math.sqrt(a ** 3 / mu)


def test_surface_impact_at_keplers_time(tmp_path):
    # an equatorial orbit whose perigee lies inside the Earth, started at apogee: it must stop at
    # the surface (geodetic height 0 = r - a_WGS84 on the equator) at the time Kepler's equation gives
    case = edt.load_case(_case(tmp_path, inc=0.0, days=0.2, step=30.0))
    rp, ra = C.WGS84_A_M - 500e3, C.WGS84_A_M + 800e3
    a, e = 0.5 * (rp + ra), (ra - rp) / (ra + rp)
    v_apo = math.sqrt(C.MU_EARTH_M3_S2 * (1 - e) / (a * (1 + e)))
    y0 = np.array([-ra, 0.0, 0.0, 0.0, -v_apo, 0.0])
    traj = propagate(y0, compose(case), case.simulation, floor_m=0.0)
    assert traj.status == S.STATUS_IMPACT and "surface" in traj.message
    assert not traj.success
    t_ref = _time_to_radius(a, e, C.WGS84_A_M)
    assert traj.t_s[-1] == pytest.approx(t_ref, abs=1e-3)
    r = np.linalg.norm(traj.y[:, :3], axis=1)
    assert r.min() >= C.WGS84_A_M - 1e-3            # no row below the surface


def test_floor_impact_with_drag_150km(tmp_path):
    # the example: 150 km with drag and no stop altitude went 29 rows underground
    p = tmp_path / "drag150.toml"
    p.write_text("description = 'drag at 150 km'\n[orbit]\naltitude_km = 150.0\ninclination_deg = 51.6\n"
                 "[perturbations]\ngravity = 'j2'\ndrag = true\n[simulation]\nduration_days = 2.0\n"
                 "output_step_s = 600.0\n")
    res = edt.run_case(p)
    s = res.summary
    assert s["status_code"] == S.STATUS_IMPACT and not s["success"] and "90 km" in s["stop_reason"]
    assert res["alt_m"].min() >= 90e3 - 1.0 and res["alt_m"][-1] == pytest.approx(90e3, abs=1.0)
    assert np.all(np.isfinite(res["rho_kg_m3"]))


def test_floor_impact_long_conductive_tether():
    # the example: EM1-tape with a 100 km, 1e12 S/m tether went to -2,487 km "successfully"
    res = edt.run_case("EM1-tape", {"tether.length_m": 1e5, "tether.conductivity_S_m": 1e12,
                                    "simulation.duration_days": 1.0})
    s = res.summary
    assert s["status_code"] == S.STATUS_IMPACT and not s["success"]
    assert res["alt_m"].min() >= 90e3 - 1.0


def test_non_finite_force_stops_with_reason(tmp_path):
    # at the Earth's centre gravity is infinite: the run stops at once, naming the force
    case = edt.load_case(_case(tmp_path))
    y0 = np.array([0.0, 0.0, 0.0, 7000.0, 0.0, 0.0])
    for integrator in ("dop853", "rk4"):
        sim = replace(case.simulation, integrator=integrator)
        traj = propagate(y0, compose(case), sim, floor_m=-np.inf)
        assert traj.status == S.STATUS_NOT_FINITE_FORCE and "force" in traj.message
        assert traj.t_s[-1] == 0.0 and not traj.success


@pytest.mark.parametrize("integrator,step", [("rk4", 1e-12), ("dop853", None)])
def test_step_collapse_stops_instead_of_hanging(tmp_path, integrator, step):
    # t + h == t: before, RK4 looped for ever; now both stop with the step-collapse reason
    case = edt.load_case(_case(tmp_path))
    y0 = np.array(initial_state(case))
    sim = replace(case.simulation, integrator=integrator, duration_s=2e7 * 86400.0, output_step_s=1e11,
               step_s=step or 10.0)
    resume = {"t": 1e12, "y": y0, "h": 1e-6, "nfev": 0, "i_out": 1}
    t0 = time.perf_counter()
    traj = propagate(y0, compose(case), sim, floor_m=-np.inf, resume=resume)
    assert time.perf_counter() - t0 < 5.0
    assert traj.status == S.STATUS_STEP_TOO_SMALL and not traj.success


def test_result_does_not_depend_on_chunking(tmp_path, monkeypatch):
    # the chunk length follows the wall clock; the step sequence must not (resume equality rests on it)
    import edt_exudyn.engine.run_driver as P
    case = edt.load_case(_case(tmp_path, gravity="j2", days=0.5))
    y0 = initial_state(case)
    runs = []
    for wall in (1e-9, 10.0):      # one-step chunks, then one chunk
        monkeypatch.setattr(P, "CHUNK_WALL_S", wall)
        runs.append(propagate(y0, compose(case), case.simulation))
    assert np.array_equal(runs[0].y, runs[1].y)    # bit for bit (each chunk re-evaluates f at its start)


# ---- bad input ----------------------------------------------------------------------------------
def test_bad_inputs_exit_2_in_one_line(tmp_path):
    c = _case(tmp_path)
    (tmp_path / "dir.toml").mkdir()
    (tmp_path / "latin1.toml").write_bytes(b'description = "\xff\xfe"\n')
    out = tmp_path / "o"
    cases = [
        (["run", c, "-o", out, "--set", "simulation.output_step_s=1e-9"], "simulation.output_step_s"),
        (["run", c, "-o", out, "--set", 'case.epoch="1800-01-01T00:00:00Z"', "--set", "environment.enabled=true"],
         "case.epoch"),
        (["run", c, "-o", out, "--set", 'case.epoch="2200-01-01T00:00:00Z"', "--set", "perturbations.drag=true"],
         "case.epoch"),
        (["run", tmp_path / "dir.toml", "-o", out], "directory"),
        (["run", tmp_path / "latin1.toml", "-o", out], "UTF-8"),
        (["run", c, "-o", out, "--set", "orbit.altitude_km=400000"], "Moon"),
        (["run", c, "-o", out, "--set", "tether.enabled=true", "--set", "tether.length_m=7e5"], "tether.length_m"),
        (["run", c, "-o", out, "--set", 'simulation.integrator="rk4"', "--set", "simulation.step_s=1e-12"],
         "simulation.step_s"),
        (["sweep", c, "--vary", "orbit.inclination_deg=0,1", "--jobs", "-3", "-o", out], "--jobs"),
        (["sweep", c, "--vary", "orbit.inclination_deg=0,1", "--vary", "orbit.inclination_deg=2", "-o", out],
         "more than once"),
        (["sweep", c, "--vary", "orbit.inclination_deg=0:1e9:1e-9", "-o", out], "20,000 runs a sweep takes"),
    ]
    for args, needle in cases:
        res = cli(*args)
        _one_line_error(res)
        assert needle in res.stderr, (args, res.stderr)
    assert not (out / "kep" / "timeseries.csv").exists()


def test_api_overrides_apply(tmp_path):
    case = edt.load_case(_case(tmp_path))
    r = edt.run_case(case, {"simulation.duration_days": 0.01})
    assert r["t_s"][-1] == pytest.approx(864.0)
    r = edt.run_case(case, "simulation.duration_days=0.02")          # one string: one override
    assert r["t_s"][-1] == pytest.approx(1728.0)
    with pytest.raises(CaseError, match="override"):
        edt.load_case(_case(tmp_path), [42])


# ---- run directories ----------------------------------------------------------------------------
def test_rerun_refused_forced_and_stale_files_cleared(tmp_path):
    c = _case(tmp_path, days=0.05)
    out = tmp_path / "o"
    assert cli("run", c, "-o", out).returncode == 0
    rundir = out / "kep"
    before = (rundir / "timeseries.csv").read_bytes()
    stale = ("nodes.npz", "timeseries.parquet", "tether.svg", "tether_shape.png", "tether_dynamics.png")
    for name in stale:           # what a flexible run, a Parquet run or a tether's figures left there
        (rundir / name).write_bytes(b"stale")
    res = cli("run", c, "-o", out, "--set", "simulation.duration_days=0.1")
    _one_line_error(res)
    assert "--force" in res.stderr and (rundir / "timeseries.csv").read_bytes() == before
    res = cli("run", c, "-o", out, "--set", "simulation.duration_days=0.1", "--force")
    assert res.returncode == 0, res.stderr
    assert not [name for name in stale if (rundir / name).exists()]
    assert json.loads((rundir / "summary.json").read_text())["simulated_days"] == pytest.approx(0.1)


def test_output_path_checked_before_the_run(tmp_path):
    c = _case(tmp_path, days=50.0)
    (tmp_path / "afile").write_text("")
    t0 = time.monotonic()
    for where, needle in ((tmp_path / "afile", "not a directory"), (tmp_path / "afile" / "sub", "-o")):
        res = cli("run", c, "-o", where)
        _one_line_error(res)
        assert needle in res.stderr
    assert time.monotonic() - t0 < 30.0      # refused at once, not after 50 simulated days


# ---- signals ------------------------------------------------------------------------------------
def _long_case(tmp_path):
    text = KEPLER.format(inc=51.6, gravity="harmonics", days=3000.0, step=21600.0)
    text = text.replace('gravity = "harmonics"', 'gravity = "harmonics"\ngravity_degree = 8\ngravity_order = 8')
    p = tmp_path / "long.toml"
    p.write_text(text)
    return p


def _rows_consistent(rundir):
    s = json.loads((rundir / "summary.json").read_text())
    ts = edt.outputs.read_timeseries(rundir / "timeseries.csv")
    assert ts["t_s"][-1] / 86400.0 == pytest.approx(s["simulated_days"])
    assert np.all(np.diff(ts["t_s"]) > 0) and np.all(np.isfinite(ts["x_m"]))
    return s, ts


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_keeps_rows_and_acts_within_a_second(tmp_path, sig):
    c = _long_case(tmp_path)
    p = popen("run", c, "-o", tmp_path / "o")
    _wait_for(tmp_path / "o" / "long" / "checkpoint.npz")    # the integration is under way
    t0 = time.monotonic()
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    reaction = time.monotonic() - t0
    assert p.returncode == 128 + sig, err
    # within a second of the chunk plus the write; the exit no longer waits for Python's
    # teardown (cli._end_now: 3-5 s at load 9-11 before), so 3 s is a wide margin at load 4+
    assert reaction < 3.0, reaction
    s, ts = _rows_consistent(tmp_path / "o" / "long")
    assert s["stop_reason"].startswith("interrupted") and ts["t_s"].size > 1
    assert (tmp_path / "o" / "long" / "checkpoint.npz").exists()


def test_repeated_sigint_during_the_write_loses_nothing(tmp_path):
    c = _long_case(tmp_path)
    p = popen("run", c, "-o", tmp_path / "o")
    _wait_for(tmp_path / "o" / "long" / "checkpoint.npz")
    for _ in range(8):                 # the first stops the run, the rest land in the final write
        p.send_signal(signal.SIGINT)
        time.sleep(0.02)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "nothing was computed" not in err
    s, ts = _rows_consistent(tmp_path / "o" / "long")
    assert s["stop_reason"].startswith("interrupted")


# ---- sweep files --------------------------------------------------------------------------------
SHORT = ["simulation.duration_days=0.02", "simulation.output_step_s=300"]


def test_sweep_torn_row_empty_file_and_fingerprint(tmp_path):
    c = _case(tmp_path)
    vary = [parse_vary("orbit.inclination_deg=10,20,30")]
    path = run_sweep(c, vary, outdir=tmp_path, base_overrides=SHORT, jobs=1, progress=False)
    rows = read_sweep(path)
    assert [r["status"] for r in rows] == ["ok"] * 3
    # a kill during the last write leaves a torn row: dropped and run again, never glued to the next
    raw = path.read_bytes()
    path.write_bytes(raw[:-25])
    run_sweep(c, vary, outdir=tmp_path, base_overrides=SHORT, jobs=1, progress=False)
    again = read_sweep(path)
    # (labels canonical, issue 27 item 4: a float key's 10 is the point 10.0)
    assert again[:2] == rows[:2] and [r["orbit.inclination_deg"] for r in again] == ["10.0", "20.0", "30.0"]
    physics = ("status", "final_alt_m", "simulated_days", "stop_reason")
    assert [again[2][k] for k in physics] == [rows[2][k] for k in physics]
    # an empty file gets its header back
    path.write_bytes(b"")
    run_sweep(c, [parse_vary("orbit.inclination_deg=10")], outdir=tmp_path, base_overrides=SHORT, jobs=1,
              progress=False)
    assert path.read_text().splitlines()[0].startswith("orbit.inclination_deg,status")
    # another --set, another --vary, another case file: refused, nothing mixed
    with pytest.raises(CaseError, match="--set"):
        run_sweep(c, vary, outdir=tmp_path, base_overrides=SHORT + ["simulation.rtol=1e-8"], jobs=1, progress=False)
    with pytest.raises(CaseError, match="--vary"):
        run_sweep(c, [parse_vary("orbit.raan_deg=0,1")], outdir=tmp_path, base_overrides=SHORT, jobs=1,
                  progress=False)
    c.write_text(c.read_text().replace("0.2", "0.3"))
    with pytest.raises(CaseError, match="CASE"):
        run_sweep(c, vary, outdir=tmp_path, base_overrides=SHORT, jobs=1, progress=False)


def test_sweep_labels_keep_full_precision(tmp_path):
    c = _case(tmp_path)
    vary = [parse_vary("orbit.inclination_deg=45.0,45.00000000000001")]
    rows = read_sweep(run_sweep(c, vary, outdir=tmp_path, base_overrides=SHORT, jobs=1, progress=False))
    assert sorted(r["orbit.inclination_deg"] for r in rows) == ["45.0", "45.00000000000001"]
    assert parse_vary("orbit.inclination_deg=0:0.3:0.1")[1] == [0.0, 0.1, 0.2, 0.3]


def _children(pid):
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_sweep_parent_leaves_no_worker(tmp_path, sig):
    c = _long_case(tmp_path)
    p = popen("sweep", c, "--vary", "orbit.inclination_deg=10,20,30,40", "--jobs", "2", "-o", tmp_path)
    t0 = time.monotonic()
    workers = []
    while len(workers) < 2 and time.monotonic() - t0 < 120:
        time.sleep(0.2)
        # the sweep's local workers: python -m edt_exudyn.apps.workers (workers.py)
        workers = [w for w in _children(p.pid) if "edt_exudyn.apps.workers" in Path(f"/proc/{w}/cmdline").read_text()]
    assert len(workers) == 2
    p.send_signal(sig)
    p.communicate(timeout=60)
    # a wait for the event (the workers gone), bounded for a loaded machine: it ends when they are
    deadline = time.monotonic() + 30.0
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers)
    if sig == signal.SIGTERM:
        assert p.returncode == 143


# ---- flexible tether ----------------------------------------------------------------------------
def test_flexible_run_out_of_physical_bounds_is_not_success():
    # the example: generalized-alpha at 60 s reported success with 550 N against 0.3 N of
    # gravity-gradient tension; the strain and stretch bounds stop it with a reason
    # (the centre-of-mass guard, physics/tether/consistency.py, would stop this run first: off, to test these bounds)
    res = edt.run_case("EM1-tape", {"tether.attitude": "lumped_mass", "simulation.flex_step_s": 60.0,
                                    "simulation.duration_days": 0.1, "simulation.output_step_s": 600.0,
                                    "simulation.flex_com_tolerance_m": 0.0})
    s = res.summary
    assert s["status_code"] == S.STATUS_UNPHYSICAL and not s["success"]
    assert "physical bounds" in s["stop_reason"] or "destroyed" in s["stop_reason"]
    assert np.all(res["tension_max_N"] < 0.05 * 7e10 * 0.02 * 50e-6)      # the rows kept are within bounds
    assert s["simulated_days"] < 0.1


@pytest.mark.slow
def test_flexible_sigterm_within_an_output_step(tmp_path):
    # 100 elements under Verlet: one 600 s output step takes far longer than a second of wall
    p = popen("run", "EM1-tape", "-o", tmp_path, "--set", "tether.attitude=lumped_mass", "--set",
              "tether.elements=100", "--set", 'simulation.flex_solver="verlet"', "--set",
              "simulation.duration_days=0.05", "--set", "simulation.output_step_s=600")
    time.sleep(25.0)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143, err
    assert time.monotonic() - t0 < 3.0
    s = json.loads((tmp_path / "EM1-tape" / "summary.json").read_text())
    assert s["stop_reason"].startswith("interrupted")


def test_killed_sweep_parent_ends_its_dask_tasks(tmp_path):
    # the cluster outlives the sweep; the sweep's running task must stop once its client is gone
    import dask.distributed as distributed
    c = _long_case(tmp_path)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        p = popen("sweep", c, "--vary", "orbit.inclination_deg=10,20", "--scheduler", cl.scheduler_address,
                  "-o", tmp_path)

        def executing():
            return sum(client.run(lambda dask_worker: len(dask_worker.state.executing)).values())

        t0 = time.monotonic()
        while executing() == 0 and time.monotonic() - t0 < 120:
            time.sleep(0.2)
        assert executing() == 1
        p.send_signal(signal.SIGKILL)
        p.wait()
        # the scheduler drops the dead client, releases the task, the task's watcher sees it
        # (every WATCH_PERIOD_S) and the run stops at its next chunk: on an idle machine about a
        # second; the bound leaves room for a 2-core machine at load average 4 (10 s failed there)
        t0 = time.monotonic()
        while executing() and time.monotonic() - t0 < 120.0:      # an event wait: ends when the task does
            time.sleep(0.1)
        assert executing() == 0


# ---- flexible tether: energy growth --------------------------------------------------------------
@pytest.mark.slow
def test_flexible_energy_growth_stops_a_300s_generalized_alpha_run():
    # the class of example: ANCF under generalized-alpha at a step far too large (300 s)
    # stays inside the strain and stretch bounds but, unguarded, ends the day "successfully" at a
    # libration of 179 deg with 44 N (0.3 N at 0.5 s) and an internal energy 415 I n^2; the energy
    # bound (engine/flexible_driver.py) stops it with a reason (measured: at t = 42000 s, 87 I n^2)
    # (the energy bound alone: the centre-of-mass guard stops the same run at its first row, 69 m
    # off its point-mass orbit against a bound of 12 m, checked below; so it did on main f79bd2a,
    # where this test failed)
    import edt_exudyn.engine.flexible_driver as D
    sets = {"tether.attitude": "ancf", "simulation.flex_step_s": 300.0, "simulation.duration_days": 1.0,
            "simulation.output_step_s": 600.0}
    guarded = edt.run_case("EM1-tape", sets).summary
    assert guarded["status_code"] == S.STATUS_INCONSISTENT and "point-mass orbit" in guarded["stop_reason"]
    # and without the guard the breaking load (125 N) stops it at 19,200 s on 1,398 N: off too
    res = edt.run_case("EM1-tape", dict(sets, **{"simulation.flex_com_tolerance_m": 0.0, "tether.breaking_load_N": 0.0}))
    s = res.summary
    assert s["status_code"] == S.STATUS_UNPHYSICAL and not s["success"]
    assert "internal energy" in s["stop_reason"] and f"{D.ENERGY_BOUND:g} I n^2" in s["stop_reason"]
    assert s["simulated_days"] < 1.0
    # the rows kept are the last good ones: no tumble (rigid-mode libration energy below the
    # separatrix 3/2, control.py) and tension at the gravity-gradient scale, not tens of N
    assert np.all(res["libration_energy"] < 1.5) and np.all(res["tension_max_N"] < 5.0)


def _energy_spy(monkeypatch):
    import edt_exudyn.engine.flexible_driver as D
    seen = []
    original = D.internal_energy_ratio

    def spy(*args):
        seen.append(original(*args))
        return seen[-1]
    monkeypatch.setattr(D, "internal_energy_ratio", spy)
    return seen


def test_flexible_energy_bound_stops_and_keeps_the_rows_before(monkeypatch):
    # the mechanism on a short run: with the bound lowered below what the run reaches, the run
    # stops at the first row past it, as STATUS_UNPHYSICAL, keeping exactly the rows before it
    import edt_exudyn.engine.flexible_driver as D
    seen = _energy_spy(monkeypatch)
    monkeypatch.setattr(D, "ENERGY_BOUND", 0.6)
    res = edt.run_case("EM1-tape", {"tether.attitude": "lumped_mass", "simulation.duration_days": 0.03,
                                    "simulation.output_step_s": 60.0, "simulation.flex_step_s": 60.0,
                                    "simulation.flex_com_tolerance_m": 0.0})     # the energy bound alone
    s = res.summary
    first_past = next(i for i, r in enumerate(seen) if r > 0.6)
    assert s["status_code"] == S.STATUS_UNPHYSICAL and "internal energy" in s["stop_reason"]
    assert first_past > 1 and res["t_s"].size == first_past == len(seen) - 1
    assert s["simulated_days"] * 86400.0 == pytest.approx(res["t_s"][-1])


def test_flexible_energy_bound_does_not_trip_a_normal_run(monkeypatch):
    # ANCF over 2.7 h of EM1-tape (current on at once, no lateral damping), inertially at 0.5 s and in the
    # centre-of-mass frame (the default) at 20 s. Inertially the reference is the rigid-body bound:
    # relative kinetic energy 1/2 I n^2 at the start (turning with the orbit), and below 1 I n^2 after,
    # far below ENERGY_BOUND. The frame's reference is the inertial run itself, row by row: the same
    # physics in another formulation (exudyn's own coordinates and C++ gravity, spectral radius 1, a
    # step 40 times shorter). Measured: 0.727 against 0.735 at most, rows within 0.02 I n^2 (the
    # frame's 20 s step damps the string modes a little); the bound, 0.1, catches a ring-up (the
    # 24.3 I n^2 the clean-clone CI once saw here, not reproduced: docs/flexible-convergence.md)
    import edt_exudyn.engine.flexible_driver as D
    seen, rows = _energy_spy(monkeypatch), {}
    for frame in ("inertial", "com_relative"):
        del seen[:]
        res = edt.run_case("EM1-tape", {"tether.attitude": "ancf", "simulation.duration_days": 9600.0 / 86400,
                                        "simulation.output_step_s": 600.0, "simulation.flex_frame": frame})
        assert res.summary["success"], (frame, res.summary["stop_reason"])
        assert seen[0] == pytest.approx(0.5, rel=1e-3)          # 1/2 I n^2: rigid rotation with the orbit
        rows[frame] = np.array(seen)
    inertial, relative = rows["inertial"], rows["com_relative"]
    assert inertial.max() < 0.02 * D.ENERGY_BOUND
    assert relative.shape == inertial.shape == (17,)
    assert np.max(np.abs(relative - inertial)) < 0.1


# ---- OML solve failure ----------------------------------------------------------------------------
def test_oml_solve_finite_over_extreme_valid_hardware():
    # the OML root finders (physics/kernels/oml_shooting.py and oml_closed.py) grow their bracket 2^200-fold
    # on a monotone residual and Brent's method converges on any sign change: a solve fails only on
    # a NaN residual. No valid input gives one: extreme hardware, fields and densities
    from edt_exudyn.physics.kernels.layout import BLK_ELECTRICAL
    from edt_exudyn.physics.kernels.oml import oml_law_fast
    rng = np.random.default_rng(14)
    variants = [("EM1-tape", {}), ("EM1-round", {"electric.resistance_ohm": 1e6, "electric.emitter_drop_V": -500.0}),
                ("EM1-tape", {"tether.length_m": 1e5, "tether.conductivity_S_m": 1e12}),
                ("EM1-round", {"tether.length_m": 1.0, "electric.emitter_drop_V": -1e4}),
                ("EM4-constant-current", {}), ("EM1-harvest", {}), ("BPT-thrust", {})]
    for name, overrides in variants:
        eb = compose(edt.load_case(name, dict(overrides, **{"simulation.duration_days": 0.01,
                                                           "simulation.output_step_s": 60.0})))[BLK_ELECTRICAL]
        for _ in range(200):
            em = rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-7, 1.5)
            n0 = 10 ** rng.uniform(6, 13)
            sol = oml_law_fast(em, n0, eb, float(rng.integers(0, 2)), rng.uniform(6.4e6, 8e6))
            assert math.isfinite(sol[0]) and math.isfinite(sol[1]), (name, overrides, em, n0, sol)


@pytest.mark.parametrize("attitude", ["alv", "lumped_mass"])
def test_failed_oml_solve_stops_with_its_status(monkeypatch, attitude):
    # no valid case makes the solve fail (above), so the failure is built: a NaN in the OML length
    # scale's constant (L* = K* (|E_m| / N0^2)^(1/3)) makes every residual NaN; the run must stop naming the OML solve, with
    # the rows before it kept (point mass: the NaN force stops the integrator; flexible: exudyn)
    import edt_exudyn.engine.simulation as sim
    from edt_exudyn.physics.kernels.layout import BLK_ELECTRICAL
    from edt_exudyn.physics.kernels.oml import H_KSTAR
    context_of = sim.build_context

    def broken(case):
        ctx = context_of(case)
        blocks = list(ctx.blocks)
        eb = blocks[BLK_ELECTRICAL].copy()
        eb[H_KSTAR] = math.nan
        blocks[BLK_ELECTRICAL] = eb
        return replace(ctx, blocks=tuple(blocks))
    monkeypatch.setattr(sim, "build_context", broken)
    res = edt.run_case("EM1-tape", {"tether.attitude": attitude, "simulation.duration_days": 0.01,
                                    "simulation.output_step_s": 60.0})
    s = res.summary
    assert s["status_code"] == S.STATUS_OML_FAILED and not s["success"], s["stop_reason"]
    assert s["stop_reason"].startswith(MESSAGES[S.STATUS_OML_FAILED])
    assert res["t_s"].size >= 1 and np.all(np.isfinite(res["x_m"]))


def test_failed_oml_solve_is_the_compiled_loops_status_and_writes_no_block():
    # Reference: the status contract (physics/kernels/status.py). The OML failure built as above is named
    # by the compiled loop itself, under every integrator (no reclassification after the run), and
    # the blocks the run was given come back as they went in (the kernels write no flag into them).
    from edt_exudyn.physics.kernels.layout import BLK_ELECTRICAL
    from edt_exudyn.physics.kernels.oml import H_KSTAR
    from edt_exudyn.engine.propagator import INTEGRATORS
    from edt_exudyn.engine.simulation import initial_state
    short = {"simulation.duration_days": 0.01, "simulation.output_step_s": 60.0, "simulation.step_s": 10.0}
    case = edt.load_case("EM1-tape", short)
    blocks = list(compose(case))
    blocks[BLK_ELECTRICAL] = blocks[BLK_ELECTRICAL].copy()
    blocks[BLK_ELECTRICAL][H_KSTAR] = math.nan
    blocks = tuple(blocks)
    before = [b.copy() for b in blocks]
    for integrator in INTEGRATORS:
        sim = edt.load_case("EM1-tape", dict(short, **{"simulation.integrator": integrator})).simulation
        traj = propagate(initial_state(case), blocks, sim)
        assert traj.status == S.STATUS_OML_FAILED, (integrator, traj.message)
        assert traj.message.startswith(MESSAGES[S.STATUS_OML_FAILED])
    for a, b in zip(before, blocks):
        np.testing.assert_array_equal(a, b)


def test_a_signal_during_the_cold_table_build_ends_the_program_within_a_second(tmp_path, sig=signal.SIGTERM):
    """Issue 27 item 5. The tables are built cold (an empty table cache; the compiled kernels
    shared through a link to this suite's numba cache, so nothing compiles twice); the signal
    lands once the build has said so on stderr. Before cli._end_now the "interrupted" line came
    at 0.2 s but Python's teardown kept the process 3-5 s more at load 9-11; after it, 0.1-0.3 s
    there. The bound, 2.5 s, is a wide margin for a 2-core machine at load average 4+. SIGTERM
    only: SIGINT takes the same path (interrupt.abandonable, cli._end_now), ~10 s a run here."""
    import os
    from edt_exudyn.physics.cache import cache_dir
    edt.run_case("PER1", {"simulation.duration_days": 0.001})        # the kernels compiled (or loaded)
    cold = tmp_path / "cache"
    cold.mkdir()
    (cold / "numba").symlink_to(cache_dir() / "numba")
    env = dict(os.environ, EDT_EXUDYN_CACHE=str(cold), PYTHONUNBUFFERED="1")
    # the child announces each anchor it builds and takes 0.5 s more over it, so the signal surely
    # lands inside the build (the build's own bar shows only after 1 s: on a quiet machine PER1's
    # two anchors are built within it)
    child = ("import sys, time\n"
             "from edt_exudyn.physics import space_weather\n"
             "real = space_weather.check_stop\n"
             "def announced(stop):\n"
             "    sys.stderr.write('building a table anchor\\n'); sys.stderr.flush(); time.sleep(0.5); real(stop)\n"
             "space_weather.check_stop = announced\n"
             "from edt_exudyn.apps.cli import main\n"
             "sys.exit(main(sys.argv[1:]))\n")
    p = subprocess.Popen([sys.executable, "-c", child, "run", "PER1", "-o", str(tmp_path / "o"), "--set",
                          "simulation.duration_days=2"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    seen = b""
    while b"table" not in seen:              # the build is under way (the child says so)
        chunk = p.stderr.read1(256)
        assert chunk, seen.decode(errors="replace")[-500:]
        seen += chunk
    t0 = time.monotonic()
    p.send_signal(sig)
    err = p.stderr.read().decode(errors="replace")
    p.wait(timeout=60)
    reaction = time.monotonic() - t0
    assert p.returncode == 128 + sig and "interrupted" in err and "Traceback" not in err, err[-500:]
    assert reaction < 2.5, reaction
    assert not list(cold.glob("*.inuse.*"))      # the cache's pins released although atexit did not run



def _sigterms_caught_after(trigger):
    """The SIGTERMs a test handler records within 5 s after trigger() and a garbage collection (a
    signal that interrupt.raise_interrupt sends again from a timer thread arrives a little later)."""
    caught = []
    old = signal.signal(signal.SIGTERM, lambda signum, frame: caught.append(signum))
    try:
        trigger()
        gc.collect()
        deadline = time.monotonic() + 5.0
        while not caught and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        signal.signal(signal.SIGTERM, old)
    return caught

def test_a_signal_inside_a_finalizer_is_sent_again_outside_it():
    """A signal whose handler raises (interrupt.abandonable, cli's handler outside the runs) can land
    in an object's __del__ (a progress bar's, CI saw it), where Python prints the exception as
    ignored and drops it. There it is sent again a moment later: the KeyboardInterrupt then comes
    from the main code, and nothing is printed as ignored."""
    from edt_exudyn import interrupt

    class Finalized:
        def __del__(self):
            interrupt.raise_interrupt(signal.SIGTERM, sys._getframe())     # as the handler would see it

    assert _sigterms_caught_after(Finalized) == [signal.SIGTERM]
    with pytest.raises(KeyboardInterrupt, match="SIGTERM"):
        interrupt.raise_interrupt(signal.SIGTERM, sys._getframe())          # outside a finalizer: at once


def test_a_signal_inside_a_ctypes_callback_of_llvmlite_is_sent_again_outside_it(tmp_path):
    """llvmlite calls Python back from C through ctypes while numba compiles; an exception raised
    there is printed as ignored and dropped, and the compile then fails ("no compiled object yet":
    a SIGTERM during the first run's compile ended in exudyn's traceback from the load user function).
    A signal landing in such a frame is sent again a moment later, as from a finalizer. The frame
    here is a function compiled under a file name inside an llvmlite folder, as the real callback's."""
    from edt_exudyn import interrupt
    fake = str(tmp_path / "llvmlite" / "binding" / "executionengine.py")
    namespace = {"interrupt": interrupt, "signal": signal, "sys": sys}
    exec(compile("def callback():\n    interrupt.raise_interrupt(signal.SIGTERM, sys._getframe())\n", fake, "exec"),
         namespace)
    assert os.sep + "llvmlite" + os.sep in namespace["callback"].__code__.co_filename
    caught = []
    old = signal.signal(signal.SIGTERM, lambda signum, frame: caught.append(signum))
    try:
        namespace["callback"]()           # no KeyboardInterrupt raised inside it
        deadline = time.monotonic() + 5.0
        while not caught and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        signal.signal(signal.SIGTERM, old)
    assert caught == [signal.SIGTERM]


@pytest.mark.parametrize("sig, at_call", [(signal.SIGTERM, 1), (signal.SIGINT, 12)])
def test_a_signal_in_a_load_call_of_the_first_compile_ends_it_at_once_with_its_number(tmp_path, monkeypatch,
                                                                                        capsys, sig, at_call):
    """A signal during the first run's compile (its short copy of a flexible run: numba compiles the
    loads inside exudyn's load user function) ends `edt-exudyn run` at its next bytecode with one line
    and 128 + the signal's number. Before, the load call caught it as a flag and evaluated again (the
    compile started over) and the short run went on, then recorded its rows: a cold PER1-flexible
    ended ~56-94 s after a SIGTERM, with exit 130. The signal is sent from inside the load call
    (call 1: exudyn's InitializeSolver in the stepper's construction; call 12: a step inside the run
    driver's chunks, of the short run's 22), on warm kernels ("missing" is what a cold cache would
    say). References: the shell's convention 128 + signum, and the load calls counted (none after the
    signal's)."""
    from edt_exudyn.apps import cli
    from edt_exudyn.engine import compilation
    from edt_exudyn.physics.tether.model import FlexibleLoads
    overrides = ["tether.attitude=lumped_mass", "tether.elements=5", "simulation.duration_days=0.01"]
    edt.run_case("EM1-tape", overrides + ["simulation.duration_days=0.001"])    # the kernels compiled (or loaded)
    monkeypatch.setattr(compilation, "missing_kernels", lambda case: ["the loads"])
    calls = [0]
    original = FlexibleLoads.generalized

    def call(self, *args, **kwargs):
        calls[0] += 1
        if calls[0] == at_call:
            os.kill(os.getpid(), sig)
        return original(self, *args, **kwargs)
    monkeypatch.setattr(FlexibleLoads, "generalized", call)
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        argv = ["run", "EM1-tape", "-o", str(tmp_path / "o")] + [a for o in overrides for a in ("--set", o)]
        code = cli.main(argv)
    finally:
        for s, handler in handlers.items():      # cli.main([...]) leaves its own in place
            signal.signal(s, handler)
    err = capsys.readouterr().err
    assert code == 128 + sig, err
    assert calls[0] == at_call                   # stopped in the call the signal hit: not evaluated again
    assert "interrupted before the integration started: nothing was computed" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_a_signal_whose_interrupt_a_weakref_callback_drops_is_sent_again(capsys):
    """A KeyboardInterrupt raised inside a weakref callback (numba's typing context holds one per
    global it compiles against; a SIGTERM during the first run's compile landed there) is dropped by
    Python with "Exception ignored in" and its traceback: the signal was lost and the run went on (a
    cold PER1-flexible: exit 0 after SIGTERM at 40 s). It reaches sys.unraisablehook, which sends the
    signal again, printing nothing. Reference: the signal arriving at a handler of this test's."""
    import weakref
    from edt_exudyn import interrupt

    class Target:
        pass

    def callback(_ref):
        interrupt.raise_interrupt(signal.SIGTERM, sys._getframe())     # as the handler would see it

    refs = []

    def drop_a_referenced_object():
        target = Target()
        refs.append(weakref.ref(target, callback))
    caught = _sigterms_caught_after(drop_a_referenced_object)
    assert refs[0]() is None and caught == [signal.SIGTERM]
    assert "Exception ignored" not in capsys.readouterr().err
