"""atmosphere.py: direct MSIS (reference path) and the interpolated table (fast path)."""
import math
from pathlib import Path

import numpy as np
import pymsis
import pytest

from edt_exudyn.physics import atmosphere, space_weather as spw

JD_2000 = 2451544.5      # 2000-01-01T00:00 UTC
MSIS21_REFERENCE = Path(pymsis.__file__).parent / "tests" / "msis2.1_test_ref_dp.txt"


def _errors(table_values, reference):
    e = np.abs(table_values / reference - 1.0)
    return np.median(e), e.max()


@pytest.mark.skipif(not MSIS21_REFERENCE.is_file(), reason="pymsis installed without its test data")
def test_reference_path_matches_msis21_authors_output():
    # Reference: the MSIS 2.1 authors' own test output (shipped with pymsis), rows above
    # 100 km; checks our time, angle and index conversions, not the Fortran.
    rows = np.loadtxt(MSIS21_REFERENCE, skiprows=1)
    rows = rows[rows[:, 2] >= 100.0]
    for iyd, sec, alt, glat, glong, _stl, f107a, f107, ap, rho_g_cm3 in rows[:, [0, 1, 2, 3, 4, 5, 6, 7, 8, 14]]:
        year, doy = 1900 + int(iyd) // 1000, int(iyd) % 1000
        jd = float(spw.to_jd(np.datetime64(f"{year}-01-01"))) + doy - 1 + sec / 86400.0
        sw = spw.SpaceWeather(f107, f107a, ap, (ap,) * 8)
        rho = atmosphere.density_kg_m3(jd, glat, glong, alt, sw, version="msis21")
        assert rho == pytest.approx(rho_g_cm3 * 1e3, rel=1e-3)


def test_reference_path_broadcasts_and_passes_every_index():
    # Reference: pymsis.calculate called by hand with the same indices. The conftest makes
    # any space-weather lookup by pymsis raise, so passing here means it never downloads.
    sw = spw.BENCHMARK_2000
    lat = np.array([-60.0, 0.0, 45.0])
    rho = atmosphere.density_kg_m3(JD_2000 + 0.25, lat, 30.0, 400.0, sw)
    assert rho.shape == (3,)
    ap = np.tile([30.0, 27.0, 39.0, 56.0, 22.0] + [np.mean(sw.ap_3h)] * 2, (3, 1))
    ref = pymsis.calculate(np.full(3, np.datetime64("2000-01-01T06:00")), np.full(3, 30.0), lat,
                           np.full(3, 400.0), np.full(3, 130.1), np.full(3, 166.2), ap, version=0)
    np.testing.assert_allclose(rho, ref[:, pymsis.Variable.MASS_DENSITY], rtol=1e-6)
    assert atmosphere.density_kg_m3(np.datetime64("2000-01-01T06:00"), 0.0, 30.0, 400.0, sw).shape == ()


def test_pymsis_lookups_fail_in_tests():
    # The guard itself: pymsis without indices would read (and download) its own file.
    with pytest.raises(RuntimeError, match="pymsis looked up space weather itself"):
        pymsis.calculate(np.datetime64("2000-01-01T06:00"), 0.0, 0.0, 400.0)


def test_unknown_version():
    with pytest.raises(ValueError, match="`version` must be one of 0 .NRLMSISE-00., .*got 'jb2008'"):
        atmosphere.density_kg_m3(JD_2000, 0.0, 0.0, 400.0, spw.BENCHMARK_2000, version="jb2008")


@pytest.mark.parametrize("h_km", [600.0, 250.0])
def test_table_matches_pymsis_along_ope9(ope9_track, h_km):
    # Reference: pymsis called directly at every point (density_kg_m3).
    sw = spw.BENCHMARK_2000
    table = atmosphere.NeutralDensityTable.build(JD_2000, JD_2000 + 1.0, sw)
    t, lat, lon, alt = ope9_track(3000, h_km=h_km, seed=1)
    ref = atmosphere.density_kg_m3(JD_2000 + t / 86400.0, np.degrees(lat), np.degrees(lon), alt / 1e3, sw)
    median, worst = _errors(table(t, lat, lon, alt), ref)
    assert median < 0.01 and worst < 0.05, (median, worst)


def test_table_follows_day_by_day_indices(ope9_track):
    # Reference: pymsis called directly with each day's indices from the sample CelesTrak
    # file. The table holds each day's values from 03:00 UT and ramps into them from the
    # previous day's over 00:00-03:00 (a step in F10.7 or Ap would otherwise be a jump
    # in the integrator).
    sw = spw.from_celestrak_csv(spw.SAMPLE_FILE)
    jd0 = JD_2000 + 31.0                                     # 2000-02-01
    table = atmosphere.NeutralDensityTable.build(jd0, jd0 + 3.0, sw)
    t, lat, lon, alt = ope9_track(3000, days=3.0, seed=2)
    ref = atmosphere.density_kg_m3(jd0 + t / 86400.0, np.degrees(lat), np.degrees(lon), alt / 1e3, sw)
    rho = table(t, lat, lon, alt)
    held = ((t % 86400.0) >= 10800.0) | (t < 86400.0)
    median, worst = _errors(rho[held], ref[held])
    assert median < 0.01 and worst < 0.05, (median, worst)
    # in the ramp the table lies between the previous day's and this day's values (same
    # place and UT), within the interpolation error
    ramp = ~held
    prev = atmosphere.density_kg_m3(jd0 + t[ramp] / 86400.0 - 1.0, np.degrees(lat[ramp]), np.degrees(lon[ramp]),
                                    alt[ramp] / 1e3, sw)
    lo, hi = np.minimum(ref[ramp], prev), np.maximum(ref[ramp], prev)
    assert np.all((rho[ramp] > 0.98 * lo) & (rho[ramp] < 1.02 * hi))


def test_table_cache_and_size(tmp_path, monkeypatch):
    monkeypatch.setenv("EDT_EXUDYN_CACHE", str(tmp_path))      # an empty cache of our own
    sw = spw.BENCHMARK_2000
    first = atmosphere.NeutralDensityTable.build(JD_2000, JD_2000 + 2.0, sw)
    files = sorted(spw.cache_dir().glob("msis-*.npy"))
    assert files
    again = atmosphere.NeutralDensityTable.build(JD_2000, JD_2000 + 2.0, sw)
    np.testing.assert_array_equal(first.block, again.block)
    assert sorted(spw.cache_dir().glob("msis-*.npy")) == files          # loaded, not rebuilt
    other = atmosphere.NeutralDensityTable.build(JD_2000, JD_2000 + 2.0,
                                                 spw.SpaceWeather(150.0, 166.2, 30.0, sw.ap_3h))
    assert len(list(spw.cache_dir().glob("msis-*.npy"))) == 2 * len(files)    # one file per anchor
    assert not np.array_equal(first.block, other.block)
    # constant indices: anchors at noon on days of year 1, 6, ... (0.87 MB each); the
    # 2 days from Jan 1 00:00 lie between Dec 27 (day 361 of 1999), Jan 1 and Jan 6
    assert len(files) == 3 and first.nbytes < 3 * 0.9e6


def test_table_rejects_bad_spans():
    with pytest.raises(ValueError, match="`jd_end` must be finite and after `jd_start`"):
        atmosphere.NeutralDensityTable.build(JD_2000, JD_2000, spw.BENCHMARK_2000)
    sw = spw.from_celestrak_csv(spw.SAMPLE_FILE)
    with pytest.raises(spw.SpaceWeatherError, match="no space weather for 2001-01-01"):
        atmosphere.NeutralDensityTable.build(JD_2000 + 365.0, JD_2000 + 367.0, sw)
    assert math.isfinite(atmosphere.NeutralDensityTable.build(JD_2000, JD_2000 + 0.5, sw)(0.0, 0.0, 0.0, 4e5))
