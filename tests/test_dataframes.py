"""Results as data (issue 24 item 1): to_pandas / to_xarray / read_run / read_sweep, checked
against the run's own arrays (bit for bit), the epoch arithmetic of datetime and the unit
suffixes of the column names."""
import datetime as dt
import json

import numpy as np
import pandas as pd
import pytest

import edt_exudyn as edt
from edt_exudyn.apps import cli
from edt_exudyn.engine.dataframes import column_unit

SHORT = {"simulation.duration_days": 0.02, "simulation.output_step_s": 120.0}


@pytest.fixture(scope="module")
def result():
    return edt.run_case("EM1-tape", SHORT)


def test_to_pandas_is_indexed_by_utc_time_from_the_epoch(result):
    frame = result.to_pandas()
    assert list(frame.columns) == list(result.columns)
    for name, values in result.columns.items():
        assert np.array_equal(frame[name].to_numpy(), values)
    # reference: the epoch plus t_s with Python's datetime
    epoch = dt.datetime.fromisoformat(result.case["case.epoch"].replace("Z", "+00:00"))
    assert str(frame.index.tz) == "UTC" and frame.index.name == "time_utc"
    for k in (0, 5, len(frame) - 1):
        expected = epoch + dt.timedelta(seconds=float(result.columns["t_s"][k]))
        assert frame.index[k].to_pydatetime() == expected


def test_to_xarray_carries_units_and_the_case(result):
    ds = result.to_xarray()
    expected = {"t_s": "s", "x_m": "m", "vx_m_s": "m s^-1", "rho_kg_m3": "kg m^-3", "ne_m3": "m^-3",
                "Em_V_m": "V m^-1", "I_C_A": "A", "Fx_N": "N", "Bx_T": "T", "inc_deg": "deg", "e": "1", "i_av": "1"}
    for name, unit in expected.items():
        assert ds[name].attrs["units"] == unit, name
    for name in result.columns:
        assert np.array_equal(ds[name].values, result.columns[name])
    assert json.loads(ds.attrs["case"]) == json.loads(json.dumps(result.case.to_dict()))
    assert json.loads(ds.attrs["summary"])["case"] == result.summary["case"]


def test_every_column_of_a_run_has_a_known_unit_or_none(result):
    for name in result.columns:
        unit = column_unit(name)
        assert unit == "1" or name.endswith(("_m", "_s", "_T", "_N", "_A", "_deg", "_m3", "_W", "_ohm", "_K"))


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_read_run_returns_the_columns_the_run_wrote_bit_for_bit(tmp_path, fmt):
    overrides = [f"{k}={v}" for k, v in SHORT.items()] + [f'simulation.output_format="{fmt}"']
    argv = ["run", "EM1-tape", "-o", str(tmp_path)] + [a for o in overrides for a in ("--set", o)]
    assert cli.main(argv) == 0
    back = edt.read_run(tmp_path / "EM1-tape")
    again = edt.run_case("EM1-tape", overrides)         # the same run in memory (deterministic)
    assert list(back.columns) == list(again.columns)
    for name in again.columns:
        assert np.array_equal(back.columns[name], again.columns[name]), name
    assert back.summary["deorbit_days"] == again.summary["deorbit_days"]
    assert back.case.tether.length_m == again.case.tether.length_m
    assert back.to_pandas().index.equals(again.to_pandas().index)


def test_read_sweep_is_typed_and_in_grid_order(tmp_path):
    from edt_exudyn.apps.sweep import run_sweep
    run_sweep("OPE1", [("orbit.inclination_deg", [40.0, 10.0, 25.0])], outdir=tmp_path,
              base_overrides=["simulation.duration_days=0.01"], jobs=1, progress=False)
    frame = edt.read_sweep(tmp_path / "OPE1")
    assert list(frame["orbit.inclination_deg"]) == [10.0, 25.0, 40.0]
    assert frame["orbit.inclination_deg"].dtype == np.float64
    assert pd.api.types.is_float_dtype(frame["final_alt_m"]) and pd.api.types.is_float_dtype(frame["wall_time_s"])
    assert set(frame["status"]) == {"ok"}
    indexed = edt.read_sweep(tmp_path / "OPE1", index=True)
    assert indexed.index.name == "orbit.inclination_deg" and list(indexed.index) == [10.0, 25.0, 40.0]


def test_read_run_of_a_directory_without_a_run_is_a_case_error(tmp_path):
    with pytest.raises(edt.CaseError):
        edt.read_run(tmp_path)
