"""Sweeps: local processes and a Dask LocalCluster give identical rows; a restart skips the
rows already recorded; a failed run is a row, not the end of the sweep."""
import pytest

from edt_exudyn.errors import CaseError
from edt_exudyn.sweep import parse_vary, read_sweep, run_sweep

SHORT = ["simulation.duration_days=0.05", "simulation.output_step_s=300"]


def _physics(rows):
    return sorted((r["orbit.inclination_deg"], r["status"], r["final_alt_m"], r["simulated_days"]) for r in rows)


def test_parse_vary():
    assert parse_vary("orbit.inclination_deg=0:90:45") == ("orbit.inclination_deg", [0.0, 45.0, 90.0])
    assert parse_vary("simulation.integrator=dop853,rk4")[1] == ["dop853", "rk4"]
    with pytest.raises(CaseError, match="STEP > 0"):
        parse_vary("orbit.inclination_deg=0:90:0")


def test_local_and_dask_rows_identical_and_restart_skips(tmp_path):
    import dask.distributed as distributed
    vary = [parse_vary("orbit.inclination_deg=0:60:30")]
    local = run_sweep("OPE7", vary, outdir=tmp_path / "local", base_overrides=SHORT, jobs=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        remote = run_sweep("OPE7", vary, outdir=tmp_path / "dask", base_overrides=SHORT, scheduler=client,
                           progress=False)
    rows_local, rows_dask = read_sweep(local), read_sweep(remote)
    assert len(rows_local) == 3 and _physics(rows_local) == _physics(rows_dask)
    # restart with a larger grid: only the new point runs, the old rows stay as they were
    vary2 = [parse_vary("orbit.inclination_deg=0:90:30")]
    run_sweep("OPE7", vary2, outdir=tmp_path / "local", base_overrides=SHORT, jobs=1, progress=False)
    rows = read_sweep(local)
    assert [r["orbit.inclination_deg"] for r in rows][:3] == [r["orbit.inclination_deg"] for r in rows_local]
    assert sorted(r["orbit.inclination_deg"] for r in rows) == ["0.0", "30.0", "60.0", "90.0"]   # full precision (repr)
    assert rows[:3] == rows_local


def test_failed_run_is_recorded(tmp_path, monkeypatch):
    # a run that raises (here: made to, for one point) becomes a failed row with its message
    import edt_exudyn.simulation as sim
    real = sim.run_case

    def flaky(case, *a, **k):
        if case["orbit.inclination_deg"] == 45.0:
            raise RuntimeError("integrator exploded")
        return real(case, *a, **k)

    monkeypatch.setattr(sim, "run_case", flaky)
    path = run_sweep("OPE1", [parse_vary("orbit.inclination_deg=0,45,90")], outdir=tmp_path, base_overrides=SHORT,
                     jobs=1, progress=False)
    rows = {r["orbit.inclination_deg"]: r for r in read_sweep(path)}
    assert rows["0"]["status"] == rows["90"]["status"] == "ok"
    assert rows["45"]["status"] == "failed" and "integrator exploded" in rows["45"]["message"]
