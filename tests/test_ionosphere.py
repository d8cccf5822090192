"""ionosphere.py: direct PyIRI (reference path), the profile kernel, the interpolated table."""
import os
import time

import numba
import numpy as np
import PyIRI
import PyIRI.edp_update as iri
import pytest

from edt_exudyn.physics import atmosphere, ionosphere, space_weather as spw
from edt_exudyn.physics.kernels import env_tables

JD_2000 = 2451544.5      # 2000-01-01T00:00 UTC


def _errors(table_values, reference):
    e = np.abs(table_values / reference - 1.0)
    return np.median(e), e.max()


def test_float_coefficient_cache_is_exact():
    # Reference: PyIRI with its stock coefficient reader.
    args = (2000, 1, 1, np.array([0.0, 5.5, 13.0]), np.array([0.0, 100.0, 250.0]), np.array([-40.0, 5.0, 60.0]),
            np.array([150.0, 300.0, 600.0]), 166.2, PyIRI.coeff_dir, 0)
    stock = iri.IRI_density_1day(*args)[-1]
    with ionosphere._fast_pyiri():
        fast = iri.IRI_density_1day(*args)[-1]
    np.testing.assert_allclose(fast, stock, rtol=1e-12)


def test_reference_path_matches_single_point_pyiri():
    # Reference: PyIRI's documented call, one point at a time, driven by the 81-day mean
    # F10.7 (166.2 sfu here; the daily value of BENCHMARK_2000 is 130.1).
    jd = JD_2000 + np.array([0.1, 0.37, 0.52, 0.9])
    lat, lon, alt = np.array([-70.0, -3.0, 20.0, 55.0]), np.array([-120.0, 10.0, 200.0, 359.0]), \
        np.array([600.0, 450.0, 800.0, 350.0])
    n0 = ionosphere.electron_density_m3(jd, lat, lon, alt, spw.BENCHMARK_2000)
    for i in range(jd.size):
        ut_h = (jd[i] - JD_2000) * 24.0
        ref = iri.IRI_density_1day(2000, 1, 1, np.array([ut_h]), np.array([lon[i] % 360]), np.array([lat[i]]),
                                   np.array([alt[i]]), 166.2, PyIRI.coeff_dir, 0)[-1]
        assert n0[i] == pytest.approx(ref.item(), rel=1e-9)
    assert ionosphere.electron_density_m3(np.datetime64("2000-01-01T06:00"), 0.0, 0.0, 600.0,
                                          spw.BENCHMARK_2000).shape == ()


def test_profile_kernel_matches_pyiri_edp_builder():
    # Reference: PyIRI's own profile builder (edp_update.EDP_builder) on the layer
    # parameters PyIRI produced for a grid of places and times, 90-1500 km.
    rng = np.random.default_rng(4)
    lon, lat = rng.uniform(0, 360, 40), rng.uniform(-85, 85, 40)
    f2, f1, e, *_ = iri.IRI_density_1day(2000, 1, 1, np.array([2.0, 11.0, 17.5]), lon, lat, np.array([300.0]),
                                         166.2, PyIRI.coeff_dir, 0)
    alt_km = np.concatenate([np.arange(90.0, 400.0, 3.7), np.arange(400.0, 1500.0, 50.0)])
    x = np.stack([f2["Nm"], f1["Nm"], e["Nm"], f2["hm"], f1["hm"], e["hm"], f2["B_bot"], f2["B_top"],
                  f1["B_bot"], e["B_bot"], e["B_top"]])
    ref = iri.EDP_builder(x, alt_km)                              # [time, alt, place]
    for it in range(3):
        for ip in range(lon.size):
            got = [env_tables.pyiri_profile_m3(h * 1e3, f2["Nm"][it, ip], f2["hm"][it, ip] * 1e3, f2["B_top"][it, ip] * 1e3,
                                      f2["B_bot"][it, ip] * 1e3, e["Nm"][it, ip], e["hm"][it, ip] * 1e3,
                                      e["B_top"][it, ip] * 1e3, e["B_bot"][it, ip] * 1e3, f1["B_bot"][it, ip] * 1e3)
                   for h in alt_km]
            np.testing.assert_allclose(got, ref[it, :, ip], rtol=1e-9)


@pytest.mark.parametrize("h_km", [600.0, 300.0])
def test_table_matches_pyiri_along_ope9(ope9_track, h_km):
    # Reference: PyIRI called directly at every point (electron_density_m3).
    sw = spw.BENCHMARK_2000
    table = ionosphere.ElectronDensityTable.build(JD_2000, JD_2000 + 1.0, sw)
    t, lat, lon, alt = ope9_track(1000 if h_km == 600.0 else 400, h_km=h_km, seed=3)
    ref = ionosphere.electron_density_m3(JD_2000 + t / 86400.0, np.degrees(lat), np.degrees(lon), alt / 1e3, sw)
    median, worst = _errors(table(t, lat, lon, alt), ref)
    assert median < 0.01 and worst < 0.05, (median, worst)


def test_table_follows_day_by_day_f107a(ope9_track):
    # Reference: PyIRI called directly with each day's 81-day mean from the sample
    # CelesTrak file, over 12 days (anchors on Feb 1, 7, 12 and the 15th-of-month rule).
    sw = spw.from_celestrak_csv(spw.SAMPLE_FILE)
    jd0 = JD_2000 + 31.0                                      # 2000-02-01
    table = ionosphere.ElectronDensityTable.build(jd0, jd0 + 11.0, sw)
    assert table.block[env_tables.H_N_ANCHOR] == 3
    t, lat, lon, alt = ope9_track(240, days=11.0, seed=5)
    ref = ionosphere.electron_density_m3(jd0 + t / 86400.0, np.degrees(lat), np.degrees(lon), alt / 1e3, sw)
    median, worst = _errors(table(t, lat, lon, alt), ref)
    assert median < 0.01 and worst < 0.05, (median, worst)


def test_anchor_days():
    # Reference: the rule itself; ends, 15ths, and gaps of at most max_gap days.
    assert env_tables.anchor_days(0, 40, 10**6, extra=[14, 45]) == [0, 14, 40]
    assert env_tables.anchor_days(0, 25, 10) == [0, 8, 17, 25]
    assert env_tables.anchor_days(3, 3, 5) == [3]


def test_table_rejects_bad_input():
    with pytest.raises(ValueError, match="`ccir_or_ursi` must be 0 .CCIR. or 1 .URSI., got 2"):
        ionosphere.ElectronDensityTable.build(JD_2000, JD_2000 + 1, spw.BENCHMARK_2000, ccir_or_ursi=2)
    with pytest.raises(ValueError, match="`jd_end` must be finite and after `jd_start`"):
        ionosphere.ElectronDensityTable.build(JD_2000, float("nan"), spw.BENCHMARK_2000)


@pytest.mark.skipif(os.environ.get("EDT_EXUDYN_NOJIT") == "1", reason="timing needs the compiled kernels")
def test_kernels_are_fast(ope9_track):
    # Reference: the speed target, both kernels together well under 2 us (measured ~0.6-0.9
    # us on a shared 2-core machine); the bound here is loose so that load does not fail it.
    sw = spw.BENCHMARK_2000
    e_block = ionosphere.ElectronDensityTable.build(JD_2000, JD_2000 + 1.0, sw).block
    n_block = atmosphere.NeutralDensityTable.build(JD_2000, JD_2000 + 1.0, sw).block
    t, lat, lon, alt = ope9_track(20000, seed=6)

    @numba.njit
    def both(t, lat, lon, alt, e_block, n_block):
        s = 0.0
        for i in range(t.size):
            s += env_tables.electron_density_table_m3(t[i], lat[i], lon[i], alt[i], e_block) * 1e-12
            s += env_tables.neutral_density_table_kg_m3(t[i], lat[i], lon[i], alt[i], n_block) * 1e12
        return s

    both(t[:2], lat[:2], lon[:2], alt[:2], e_block, n_block)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        both(t, lat, lon, alt, e_block, n_block)
        best = min(best, (time.perf_counter() - t0) / t.size)
    assert best < 5e-6, best
