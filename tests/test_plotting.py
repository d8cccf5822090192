"""`edt-exudyn plot --against`: a flexible run drawn with the ALV run of the same case."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from pathlib import Path

import numpy as np

import edt_exudyn as edt
from edt_exudyn.apps import cli
from edt_exudyn.engine.outputs import read_timeseries
from edt_exudyn.engine.plotting import run_overlay

SHORT = ["--set", "simulation.duration_days=0.004", "--set", "simulation.output_step_s=60",
         "--set", "tether.elements=4"]


def test_plot_against_overlays_the_other_run(tmp_path, capsys):
    # Reference: the files' contract. The flexible run gets its libration-control figure, the ALV
    # run's altitude is the dashed line on it, point for point the ALV time series.
    flex, alv = tmp_path / "flex", tmp_path / "alv"
    assert cli.main(["run", "PER1-flexible", "-o", str(flex), *SHORT]) == 0
    assert cli.main(["run", "PER1-flexible", "-o", str(alv), "--set", "tether.attitude=alv", *SHORT]) == 0
    capsys.readouterr()
    assert cli.main(["plot", str(flex / "PER1-flexible"), "--against", str(alv / "PER1-flexible")]) == 0
    written = capsys.readouterr().out
    assert "libration_control.png" in written and (flex / "PER1-flexible" / "libration_control.svg").exists()
    # the ALV run has no libration switch: no such figure for it
    assert cli.main(["plot", str(alv / "PER1-flexible")]) == 0
    assert not (alv / "PER1-flexible" / "libration_control.png").exists()
    (label, cols), = run_overlay(alv / "PER1-flexible").items()
    assert "ALV" in label.upper()
    np.testing.assert_array_equal(cols["alt_m"], read_timeseries(alv / "PER1-flexible")["alt_m"])


def test_plot_against_a_directory_without_a_run_exits_2(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli.main(["plot", str(empty), "--against", str(empty)]) == 2
    assert "--against" in capsys.readouterr().err


def test_a_summary_without_a_newer_key_still_plots(tmp_path):
    # Reference: the schema's defaults. A summary.json written before a key existed (here
    # tether.initial_shape, the flexible start) is read with that key at its default.
    import json
    from edt_exudyn.engine.case import SCHEMA
    from edt_exudyn.engine.plotting import run_case_of
    out = tmp_path / "run"
    assert cli.main(["run", "EM1-tape", "-o", str(out), "--set", "simulation.duration_days=0.01"]) == 0
    path = out / "EM1-tape" / "summary.json"
    summary = json.loads(path.read_text())
    del summary["inputs"]["tether"]["initial_shape"]
    path.write_text(json.dumps(summary))
    assert run_case_of(summary)["tether.initial_shape"] == SCHEMA["tether"]["initial_shape"].default
    assert cli.main(["plot", str(out / "EM1-tape")]) == 0


def test_the_deorbit_figure_marks_the_stop_altitude_and_the_deorbit_time(tmp_path):
    """The marked point is summary.deorbit_days at the stop altitude; perigee and apogee are the
    osculating a (1 -+ e) over the equatorial radius of the rows."""
    import json
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from edt_exudyn.apps import cli
    from edt_exudyn import constants as C
    from edt_exudyn.engine.outputs import read_timeseries
    from edt_exudyn.engine import plotting
    assert cli.main(["run", "PER1", "-o", str(tmp_path), "--set", "simulation.stop_altitude_km=540",
                     "--set", "simulation.output_step_s=300"]) == 0
    run = tmp_path / "PER1"
    summary = json.loads((run / "summary.json").read_text())
    assert (run / "deorbit.png").is_file() and summary["deorbit_days"] is not None
    from edt_exudyn.engine.checkpoint import run_files # a new run clears every file this one wrote
    assert {f.name for f in run.iterdir()} == {f.name for f in run_files(run)}
    kept = []
    real_save = plotting.save
    plotting.save = lambda fig, path: kept.append(fig) or path
    try:
        plotting.deorbit_figure(run / "x.png", read_timeseries(run), summary, "label")
    finally:
        plotting.save = real_save
    ax = kept[0].axes[0]
    marks = [line for line in ax.lines if line.get_label().startswith("deorbit:")]
    assert len(marks) == 1
    assert marks[0].get_xdata()[0] == summary["deorbit_days"] and marks[0].get_ydata()[0] == 540.0
    stop = [line for line in ax.lines if line.get_label().startswith("stop altitude")]
    assert list(stop[0].get_ydata()) == [540.0, 540.0]
    ts = read_timeseries(run)
    perigee = [line for line in ax.lines if line.get_label().startswith("perigee")][0]
    tc, mean, _, _ = plotting.orbit_mean(ts["t_s"], (ts["a_m"] * (1 - ts["e"]) - C.R_EARTH_M) / 1e3,
                                         1.0, plotting.orbit_number(ts["t_s"], ts["a_m"]))
    assert len(mean) > 12 and np.allclose(perigee.get_ydata(), mean)
    plt.close("all")


def test_orbit_means_follow_the_osculating_period():
    """Reference: the ascending-node crossings (z from - to +) of a decaying PER1 orbit; the
    orbits counted by the osculating mean motion match them, where a period fixed at the start
    falls behind."""
    from edt_exudyn.engine.simulation import run_case
    from edt_exudyn.engine import plotting
    res = run_case("PER1", {"simulation.stop_altitude_km": 350.0, "simulation.output_step_s": 60.0})
    t, z, a = res["t_s"], res["z_m"], res["a_m"]
    crossings = int(np.count_nonzero((z[:-1] < 0) & (z[1:] >= 0)))
    counted = plotting.orbit_number(t, a)[-1]
    fixed = (t[-1] - t[0]) / plotting.orbit_period_s(a[0])
    assert abs(counted - crossings) <= 1.0
    assert abs(fixed - crossings) > 5.0


def test_field_in_north_east_down_matches_a_dipole_and_keeps_the_magnitude():
    """Reference: the centred axial dipole in local coordinates, B_N = B0 cos(lat_m),
    B_D = 2 B0 sin(lat_m) (r_E / r)^3, B_E = 0, here with the dipole along z of both frames (a pure
    rotation about z leaves it unchanged), and |B| kept by the rotation."""
    import math
    from edt_exudyn.engine import plotting
    B0 = 30e-6
    lat = np.radians(np.array([-60.0, -10.0, 0.0, 35.0, 80.0]))
    lon = np.radians(np.array([10.0, 100.0, -170.0, 45.0, 300.0]))
    t = np.array([0.0, 1000.0, 2e4, 5e4, 8e4])
    # the dipole's inertial field at geocentric (= geodetic here) lat and lon, r = r_E
    theta = plotting.C.OMEGA_EARTH_RAD_S * t
    from edt_exudyn.engine.case import _parse_epoch, julian_date
    from edt_exudyn.physics.kernels.frames import gmst_rad
    theta = theta + gmst_rad(julian_date(_parse_epoch("x", "2000-01-01T00:00:00Z")))
    lon_i = lon + theta
    up = np.stack([np.cos(lat) * np.cos(lon_i), np.cos(lat) * np.sin(lon_i), np.sin(lat)])
    north = np.stack([-np.sin(lat) * np.cos(lon_i), -np.sin(lat) * np.sin(lon_i), np.cos(lat)])
    b = B0 * np.cos(lat) * north - 2 * B0 * np.sin(lat) * up        # B_D = 2 B0 sin(lat): down = -up
    ts = {"t_s": t, "Bx_T": b[0], "By_T": b[1], "Bz_T": b[2], "lat_deg": np.degrees(lat), "lon_deg": np.degrees(lon)}
    ned = plotting.field_ned_uT(ts, "2000-01-01T00:00:00Z")
    assert np.allclose(ned["B_north_uT"], B0 * np.cos(lat) * 1e6, atol=1e-9)
    assert np.allclose(ned["B_east_uT"], 0.0, atol=1e-9)
    assert np.allclose(ned["B_down_uT"], 2 * B0 * np.sin(lat) * 1e6, atol=1e-9)
    mag = np.sqrt(ned["B_north_uT"] ** 2 + ned["B_east_uT"] ** 2 + ned["B_down_uT"] ** 2)
    assert np.allclose(mag, np.linalg.norm(b, axis=0) * 1e6)
    assert math.isfinite(mag.sum())


def test_plot_baseline_drag_runs_the_case_without_the_lorentz_force_and_reuses_it(tmp_path, capsys):
    import json
    from edt_exudyn.apps import cli
    from edt_exudyn.apps.baseline import baseline_run
    assert cli.main(["run", "PER1", "-o", str(tmp_path), "--set", "simulation.stop_altitude_km=540",
                     "--set", "simulation.duration_days=20", "--set", "simulation.output_step_s=600"]) == 0
    run = tmp_path / "PER1"
    assert cli.main(["plot", str(run), "--baseline", "drag"]) == 0
    base = tmp_path / "PER1.drag-baseline"
    summary = json.loads((base / "summary.json").read_text())
    assert summary["inputs"]["perturbations"]["lorentz"] is False
    assert summary["inputs"]["perturbations"]["drag"] is True
    # air drag alone at 565 km perigee loses far less than the 25 km the tether loses in days
    assert summary["deorbit_days"] is None and summary["simulated_days"] == 20.0
    stamp = (base / "summary.json").stat().st_mtime_ns
    label, (cols, again) = baseline_run(run, "drag")
    assert (base / "summary.json").stat().st_mtime_ns == stamp and again == summary   # reused, not rerun
    assert (run / "deorbit.png").is_file()


def test_a_panel_with_fewer_than_10_samples_says_so(tmp_path, monkeypatch):
    # Reference: the number of band samples each panel actually draws (its marker line's data)
    from edt_exudyn.engine import plotting
    figures = []
    monkeypatch.setattr(plotting, "save", lambda fig, path: figures.append(fig) or Path(path))
    em4 = edt.run_case("EM4-round", {"simulation.duration_days": 0.02})
    em5 = edt.run_case("EM5-round", {"simulation.duration_days": 0.02})
    plotting.active_mode_figure(tmp_path / "fig7.png", (em4.columns, em4.summary), (em5.columns, em5.summary))
    noted = 0
    for ax in figures[0].axes:
        band = [line for line in ax.lines if line.get_marker() == "o"][0]
        n = len(band.get_xdata())
        notes = [t.get_text() for t in ax.texts if t.get_text().startswith("only")]
        assert (n < 10) == bool(notes), (ax.get_title(), n, notes)
        if notes:
            noted += 1
            assert notes[0].startswith(f"only {n} sample") and "fewer than 10" in notes[0]
    assert noted >= 1          # 0.02 days: too short to fill EM4's 4 % band of L*/L_b
