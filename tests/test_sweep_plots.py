"""Plots for any sweep (issue 24 item 3), checked by their axes' labels and data against the
sweep's own rows (read_sweep), not by pixels."""
import numpy as np
import pytest

import edt_exudyn as edt
from edt_exudyn.apps.sweep import run_sweep
from edt_exudyn.apps.sweep_plots import sweep_figure

# PER1 to a 60 km drop of perigee (the quick campaign's maps): a deorbit in days of simulation
DEORBIT = ["simulation.stop_altitude_km=505", "simulation.duration_days=25", "simulation.output_step_s=3600"]


@pytest.fixture(scope="module")
def length_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("length")
    run_sweep("PER1", [("tether.length_m", [1000.0, 2000.0, 4000.0])], outdir=out, base_overrides=DEORBIT, jobs=2,
              progress=False)
    return out / "PER1"


def test_a_tether_length_sweep_draws_deorbit_time_against_length(length_sweep):
    fig = sweep_figure([length_sweep])
    ax = fig.axes[0]
    assert ax.get_xlabel() == "tether.length_m (m)" and ax.get_ylabel() == "deorbit time (days)"
    frame = edt.read_sweep(length_sweep)
    deorbited = frame[frame["deorbit_days"].notna()]
    x, y = ax.lines[0].get_data()
    assert np.array_equal(np.asarray(x, float), deorbited["tether.length_m"].to_numpy())
    assert np.array_equal(np.asarray(y, float), deorbited["deorbit_days"].to_numpy())
    # the 1 km tether does not come down within the 25 days: a grey line at its length
    assert list(frame[frame["deorbit_days"].isna()]["tether.length_m"]) == [1000.0]
    assert [line.get_xdata()[0] for line in ax.lines[1:]] == [1000.0] and "grey" in ax.get_title()
    # physics, independent of the plot: a longer bare tether collects more current and deorbits sooner
    assert deorbited["deorbit_days"].iloc[1] < deorbited["deorbit_days"].iloc[0]


def test_the_cli_plots_a_length_sweep(length_sweep):
    from edt_exudyn.apps import cli
    assert cli.main(["plot", str(length_sweep)]) == 0
    assert (length_sweep / "deorbit_map.png").is_file() and (length_sweep / "deorbit_map.svg").is_file()


def test_a_sweep_without_deorbit_draws_the_final_altitude(tmp_path):
    run_sweep("OPE1", [("satellite.mass_kg", [500.0, 1000.0])], outdir=tmp_path,
              base_overrides=["simulation.duration_days=0.01"], jobs=1, progress=False)
    ax = sweep_figure([tmp_path / "OPE1"]).axes[0]
    assert ax.get_xlabel() == "satellite.mass_kg (kg)" and ax.get_ylabel() == "final altitude (m)"
    assert np.array_equal(np.asarray(ax.lines[0].get_data()[1], float),
                          edt.read_sweep(tmp_path / "OPE1")["final_alt_m"].to_numpy())


def test_two_keys_draw_a_heat_map_over_the_grid(tmp_path):
    run_sweep("OPE1", [("satellite.mass_kg", [500.0, 1000.0]), ("orbit.inclination_deg", [10.0, 50.0])],
              outdir=tmp_path, base_overrides=["simulation.duration_days=0.01"], jobs=2, progress=False)
    fig = sweep_figure([tmp_path / "OPE1"])
    ax = fig.axes[0]
    assert ax.get_xlabel() == "satellite.mass_kg (kg)" and ax.get_ylabel() == "orbit.inclination_deg (deg)"
    mesh = ax.collections[0]
    frame = edt.read_sweep(tmp_path / "OPE1")
    grid = frame.pivot_table(index="orbit.inclination_deg", columns="satellite.mass_kg", values="final_alt_m")
    assert np.array_equal(np.asarray(mesh.get_array(), float).ravel(), grid.to_numpy().ravel())


def test_a_key_that_is_not_numeric_draws_bars(tmp_path):
    run_sweep("EM1-tape", [("electric.wrong_polarity", ["zero", "floating"])], outdir=tmp_path,
              base_overrides=["simulation.duration_days=0.005"], jobs=1, progress=False)
    ax = sweep_figure([tmp_path / "EM1-tape"]).axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["floating", "zero"]
    assert len(ax.patches) == 2


def test_plot_sweep_of_the_dataframe_draws_the_directorys_figure(tmp_path):
    # Reference: the figure drawn from the directory (the CLI's path); the DataFrame handed over
    # (as edt.sweep returns it, or keyed by its index) gives the same pixels, with no file read
    from edt_exudyn.apps.sweep_plots import sweep_data
    run_sweep("OPE1", [("satellite.mass_kg", [500.0, 1000.0])], outdir=tmp_path,
              base_overrides=["simulation.duration_days=0.01"], jobs=1, progress=False)
    d = tmp_path / "OPE1"
    from_dir = edt.plot_sweep(d, tmp_path / "dir.png")
    frame, indexed = edt.read_sweep(d), edt.read_sweep(d, index=True)
    name, _, keys = sweep_data(frame)
    assert name == d and keys == ["satellite.mass_kg"]
    (d / "sweep.csv").rename(d / "moved.csv")             # nothing left to read: the frames alone
    from_frame = edt.plot_sweep(frame, tmp_path / "frame.png")
    from_index = edt.plot_sweep(indexed, tmp_path / "index.png")
    assert from_dir.read_bytes() == from_frame.read_bytes() == from_index.read_bytes()
