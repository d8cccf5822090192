"""Environment tables that grow with the run (space_weather.TabulatedField, environment.DensityTables):
anchors built only when reached, reused across years, accurate across anchor boundaries."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import edt_exudyn as edt
from edt_exudyn.physics import atmosphere, cache, ionosphere, space_weather as spw

JD_2000 = 2451544.5      # 2000-01-01T00:00 UTC
DAY = 86400.0


def _errors(table_values, reference):
    e = np.abs(table_values / reference - 1.0)
    return np.median(e), e.max()


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty table cache of our own that still finds the compiled kernels."""
    numba_dir = cache.cache_dir() / "numba"
    monkeypatch.setenv("EDT_EXUDYN_CACHE", str(tmp_path))
    if numba_dir.is_dir():
        (tmp_path / "numba").symlink_to(numba_dir)
    return tmp_path


def _calendar_anchors(t_end_s):
    """Independent of the package: the anchor days a run from 2000-01-01 over [0, t_end_s]
    reaches. IRI: the 15th at noon on or before the start through the first one after the
    end; MSIS (constant indices): noon of days of year 1, 6, ..., 361 likewise."""
    days = np.arange(np.datetime64("1999-11-01"), np.datetime64("2001-03-01"))
    noon_s = (days - np.datetime64("2000-01-01")).astype(float) * DAY + 0.5 * DAY
    doy = (days - days.astype("datetime64[Y]")).astype(int) + 1
    dom = (days - days.astype("datetime64[M]")).astype(int) + 1

    def bracket(mask):
        t = noon_s[mask]
        return int(np.sum((t > t[t <= 0.0].max()) & (t < t[t > t_end_s].min()))) + 2
    return bracket(dom == 15), bracket(((doy - 1) % 5 == 0) & (doy <= 361))


def test_run_that_stops_early_builds_only_the_anchors_it_reached(fresh_cache):
    # Reference: the calendar (_calendar_anchors) at the deorbit time, whatever the
    # duration: PER1 at 0 deg reenters in about 5 days of a 400-day duration.
    result = edt.run_case("PER1", {"orbit.inclination_deg": 0.0})
    t_end = result["t_s"][-1]
    assert result.summary["stop_reason"].startswith("altitude") and t_end < 20 * DAY
    iri_expected, msis_expected = _calendar_anchors(t_end)
    assert len(list(fresh_cache.glob("iri-*.npy"))) == iri_expected
    assert len(list(fresh_cache.glob("msis-*.npy"))) == msis_expected
    # and the columns along the run agree with direct PyIRI and pymsis (the tables grew
    # under the integrator and under the output rows alike)
    rows = np.linspace(0, result["t_s"].size - 1, 60).astype(int)
    jd = JD_2000 + result["t_s"][rows] / DAY
    lat, lon, alt_km = result["lat_deg"][rows], result["lon_deg"][rows], result["alt_m"][rows] / 1e3
    ne = ionosphere.electron_density_m3(jd, lat, lon, alt_km, spw.BENCHMARK_2000)
    rho = atmosphere.density_kg_m3(jd, lat, lon, alt_km, spw.BENCHMARK_2000)
    for got, ref in ((result["ne_m3"][rows], ne), (result["rho_kg_m3"][rows], rho)):
        median, worst = _errors(got, ref)
        assert median < 0.01 and worst < 0.05, (median, worst)


@pytest.mark.parametrize("cls", [ionosphere.ElectronDensityTable, atmosphere.NeutralDensityTable])
def test_span_beyond_a_year_needs_no_more_anchors_than_a_year(cls):
    # Reference: counting. With constant indices every anchor of a later year maps onto one
    # of the first year's (the same cache file), so 3 years need as many distinct anchors
    # as 1: 12 IRI months, 73 MSIS days of year.
    table = cls(JD_2000, spw.BENCHMARK_2000)

    def distinct(days):
        return {cache.path_for(table.kind, table.anchor_source(d)[0]) for d in days}
    d0 = table.epoch_day
    one_year = distinct(table.scheduled_days(d0 - 40, d0 + 366))
    three_years = distinct(table.scheduled_days(d0 - 40, d0 + 3 * 365 + 40))
    assert len(three_years) == len(one_year) == (12 if cls is ionosphere.ElectronDensityTable else 73)


def test_electron_density_across_anchor_and_year_boundaries(ope9_track):
    # Reference: PyIRI called directly. Around the Jan 15 anchor (days 13.5-15.5), and in the
    # next year (2000-12-28 .. 2001-01-10) where the table reuses the Dec 1999 and Jan 2000
    # anchors for Dec 2000 and Jan 2001.
    sw = spw.BENCHMARK_2000
    table = ionosphere.ElectronDensityTable(JD_2000, sw)
    for t0, span in ((13.5 * DAY, 2.0), (362.0 * DAY, 13.0)):
        t, lat, lon, alt = ope9_track(300, days=span, seed=11)
        t = t + t0
        ref = ionosphere.electron_density_m3(JD_2000 + t / DAY, np.degrees(lat), np.degrees(lon), alt / 1e3, sw)
        median, worst = _errors(table(t, lat, lon, alt), ref)
        assert median < 0.01 and worst < 0.05, (t0 / DAY, median, worst)
    # the months the table computed: Dec 15, 2000 and Jan 15, 2001 came from 1999's and 2000's anchors
    assert table._year_of_month == {12: 1999, 1: 2000, 2: 2000}


def test_neutral_density_across_the_year_boundary(ope9_track):
    # Reference: pymsis called directly, from 2000-12-24 to 2001-01-08: the anchors of days
    # of year 356 and 361 (2000, a leap year) blend into day 1 of 2001 (6 days later).
    sw = spw.BENCHMARK_2000
    table = atmosphere.NeutralDensityTable(JD_2000, sw)
    t, lat, lon, alt = ope9_track(1500, days=15.0, seed=12)
    t = t + 358.0 * DAY
    ref = atmosphere.density_kg_m3(JD_2000 + t / DAY, np.degrees(lat), np.degrees(lon), alt / 1e3, sw)
    median, worst = _errors(table(t, lat, lon, alt), ref)
    assert median < 0.01 and worst < 0.05, (median, worst)


def test_mid_month_anchor_equals_pyiri_on_the_15th():
    # Reference: PyIRI's IRI_density_1day on the 15th, stock (both monthly means computed
    # and the profile built): the shortcut of ionosphere._parameters_only changes no number.
    import PyIRI
    import PyIRI.edp_update as iri
    ut, lon, lat, lon_of = ionosphere._grid()
    day = int(np.datetime64("2000-03-15").astype(np.int64))
    par, _ = ionosphere._anchor_parameters(day, 166.2, 0)
    with ionosphere._fast_pyiri():
        f2, *_ = iri.IRI_density_1day(2000, 3, 15, ut[:16], lon, lat, np.array([300.0]), 166.2, PyIRI.coeff_dir, 0)
    hm = f2["hm"].reshape(16, -1, lon_of.shape[1])
    expected = np.take_along_axis(hm, np.broadcast_to(lon_of[:16, None, :], hm.shape), axis=2) * 1e3
    np.testing.assert_array_equal(par[:16, ..., 1], expected)


def _interrupt_ope9_run(cache_root, epoch, anchors_before_signal, delay_s, *sets):
    """Run OPE9 for 3000 days from ``epoch`` in a child with the table cache ``cache_root``;
    once ``anchors_before_signal`` IRI anchors are on disk, wait ``delay_s`` and send SIGINT.
    Returns (exit code, stderr, s from the signal to the exit)."""
    env = dict(os.environ, EDT_EXUDYN_CACHE=str(cache_root), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "edt_exudyn", "run", "OPE9", "-o", str(cache_root / "out"),
                             "--set", f'case.epoch="{epoch}"', "--set", "simulation.duration_days=3000",
                             *[a for s in sets for a in ("--set", s)]],
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
    deadline = time.monotonic() + 120.0
    while len([p for p in cache_root.glob("iri-*.npy") if ".tmp" not in p.name]) < anchors_before_signal:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    time.sleep(delay_s)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    return proc.returncode, err.decode(), time.monotonic() - t0


def test_ctrl_c_during_a_table_build_exits_130_at_once(fresh_cache):
    # Reference: the CLI contract. A start date no table was built for; SIGINT while the
    # second anchor of the first window is computed (the first one is on disk).
    code, err, elapsed = _interrupt_ope9_run(fresh_cache, "2003-06-20T00:00:00Z", 1, 0.3)
    assert code == 130, err
    assert elapsed < 2.0, elapsed             # within a second, plus process exit on a loaded machine
    assert err.count("interrupted before the integration started: nothing was computed") == 1, err
    assert "Traceback" not in err, err


def test_ctrl_c_during_a_table_build_in_the_run_keeps_the_rows(fresh_cache):
    # Reference: the CLI contract after the first step. The first window holds two anchors;
    # the run then reaches day 12.5 at once and builds the third (Mar 15): SIGINT while it
    # is built ends the run as interrupted, with the rows computed up to there written whole.
    code, err, elapsed = _interrupt_ope9_run(fresh_cache, "2011-02-03T00:00:00Z", 2, 1.0,
                                             "simulation.output_step_s=3600")
    assert code == 130, err
    assert elapsed < 3.0, elapsed              # the files are written, then the process exits
    assert "interrupted (SIGINT): the files hold what was computed" in err
    ts = edt.outputs.read_timeseries(fresh_cache / "out" / "OPE9")
    assert ts["t_s"].size > 1 and np.all(np.diff(ts["t_s"]) == 3600.0) and np.all(np.isfinite(ts["ne_m3"]))


def test_integrator_reads_the_grown_tables():
    # Reference: the same run with one block holding every anchor of the span at once
    # (TabulatedField.build, the eager table: the same anchors, so the same values). Drag
    # at 400 km over 40 days crosses 8 neutral-density anchors; had the integrator kept its
    # first window, the last anchor of it would be held from day 5 on and the orbit would
    # decay at the wrong rate (7 km apart in a by the end). The two step sequences differ
    # (the grown tables end chunks at anchor times): 0.8 m in a at rtol 1e-9, 2 cm at 1e-11.
    from edt_exudyn.engine.forces import compose
    from edt_exudyn.physics.kernels.layout import BLK_ATMOSPHERE, BLK_FORCE, BLK_IONOSPHERE, FORCE_GMST0
    from edt_exudyn.engine.propagator import propagate
    from edt_exudyn.physics.orbit import orbit_columns
    from edt_exudyn.engine.simulation import initial_state

    overrides = {"perturbations.drag": True, "orbit.altitude_km": 400.0, "simulation.duration_days": 40.0,
                 "simulation.rtol": 1e-9, "simulation.output_step_s": 86400.0}
    lazy = edt.run_case("OPE9", overrides)
    case = edt.load_case("OPE9", overrides)
    blocks = list(compose(case))
    jd0 = case.epoch_jd
    blocks[BLK_IONOSPHERE] = ionosphere.ElectronDensityTable.build(jd0, jd0 + 40.0, spw.BENCHMARK_2000).block
    blocks[BLK_ATMOSPHERE] = atmosphere.NeutralDensityTable.build(jd0, jd0 + 40.0, spw.BENCHMARK_2000).block
    assert blocks[BLK_ATMOSPHERE][2] >= 9                        # H_N_ANCHOR: the whole span in one block
    eager = propagate(initial_state(case), tuple(blocks), case.simulation)
    eager_a = orbit_columns(eager.t_s, eager.y, blocks[BLK_FORCE][FORCE_GMST0])["a_m"]
    decay_m = lazy["a_m"][0] - lazy["a_m"][-1]
    assert decay_m > 3e4                                          # drag matters here
    gap_m = np.abs(eager_a - lazy["a_m"]).max()
    assert gap_m < 5.0, (gap_m, decay_m)


def test_shared_windows_keep_each_run_its_own_tables():
    # Reference: the runs themselves, each as if alone. Windows are shared by the runs of a
    # process with the same anchors (space_weather._WINDOWS): a run without drag shares the
    # electron window of one with drag but must not get its neutral table, and running the
    # drag run again after it must repeat it bit for bit.
    from edt_exudyn.engine.context import build_context
    from edt_exudyn.physics.environment import DensityTables
    from edt_exudyn.physics.kernels.layout import BLK_IONOSPHERE
    short = ["simulation.duration_days=0.3", "simulation.output_step_s=600"]
    no_drag = edt.run_case(edt.load_case("PER1", short + ["perturbations.drag=false"]))
    drag = edt.run_case(edt.load_case("PER1", short))
    no_drag_again = edt.run_case(edt.load_case("PER1", short + ["perturbations.drag=false"]))
    drag_again = edt.run_case(edt.load_case("PER1", short))
    for a, b in ((no_drag, no_drag_again), (drag, drag_again)):
        assert set(a.columns) == set(b.columns)
        for k in a.columns:
            np.testing.assert_array_equal(a.columns[k], b.columns[k], err_msg=k)
    # drag takes energy out: the drag run's semi-major axis ends lower
    assert drag.columns["a_m"][-1] < no_drag.columns["a_m"][-1] - 1.0
    with_drag, without = DensityTables(edt.load_case("PER1", short)), \
        DensityTables(edt.load_case("PER1", short + ["perturbations.drag=false"]))
    # each run's context carries its own tables, never another run's that shares a window
    with_ctx = build_context(edt.load_case("PER1", short))
    without_ctx = build_context(edt.load_case("PER1", short + ["perturbations.drag=false"]))
    assert with_ctx.tables is not without_ctx.tables and without_ctx.tables.atmo is None
    assert with_ctx.blocks[BLK_IONOSPHERE] is without_ctx.blocks[BLK_IONOSPHERE]
    assert with_drag.blocks_for(0.0, 0.0)[0] is without.blocks_for(0.0, 0.0)[0]     # the shared window
