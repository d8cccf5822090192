"""space_weather.py: constant indices, CelesTrak-format files, and their errors."""
import numpy as np
import pymsis.utils
import pytest

from edt_exudyn.physics import space_weather as spw

JD_2000 = 2451544.5      # 2000-01-01T00:00 UTC

HEADER = ("DATE,BSRN,ND,KP1,KP2,KP3,KP4,KP5,KP6,KP7,KP8,KP_SUM,AP1,AP2,AP3,AP4,AP5,AP6,AP7,AP8,AP_AVG,"
          "CP,C9,ISN,F10.7_OBS,F10.7_ADJ,F10.7_DATA_TYPE,F10.7_OBS_CENTER81,F10.7_OBS_LAST81,"
          "F10.7_ADJ_CENTER81,F10.7_ADJ_LAST81")


def _row(date, ap, f107, f107a):
    aps = ",".join(str(a) for a in ap)
    return (f"{date},2300,1,10,10,10,10,10,10,10,10,80,{aps},{round(sum(ap) / 8)},0.5,2,50,"
            f"{f107},{f107},OBS,{f107a},{f107a},{f107a},{f107a}")


@pytest.fixture
def sw_file(tmp_path):
    """Four days in CelesTrak's SW-All.csv format, with values chosen to tell columns apart."""
    rows = [_row("2001-01-01", [1, 2, 3, 4, 5, 6, 7, 8], 101.0, 151.0),
            _row("2001-01-02", [9, 10, 11, 12, 13, 14, 15, 16], 102.0, 152.0),
            _row("2001-01-03", [17, 18, 19, 20, 21, 22, 23, 24], 103.0, 153.0),
            _row("2001-01-04", [25, 26, 27, 28, 29, 30, 31, 32], 104.0, 154.0)]
    path = tmp_path / "SW-All.csv"
    path.write_text("\n".join([HEADER] + rows) + "\n")
    return path


def test_benchmark_values():
    # Reference: the benchmark definition (docs/physics.md, Environment) and, independently,
    # CelesTrak's record of 2000-01-01 in the shipped sample file.
    b = spw.BENCHMARK_2000
    assert (b.f107_daily_sfu, b.f107_81day_sfu, b.ap_daily) == (130.1, 166.2, 30.0)
    assert b.ap_3h == (56.0, 39.0, 27.0, 18.0, 32.0, 15.0, 32.0, 22.0)
    sample = spw.from_celestrak_csv(spw.SAMPLE_FILE)
    assert sample.at(JD_2000 + 0.3) == b
    assert sample.f107_obs_sfu[1] == 129.9          # observed on 2000-01-01 itself


def test_csv_day_by_day_values(sw_file):
    # Reference: the fixture's own numbers; F10.7 is the previous day's (MSIS convention).
    h = spw.from_celestrak_csv(sw_file)
    jd_0103 = JD_2000 + 366 + 2                    # 2001-01-03
    s = h.at(jd_0103 + 0.99)
    assert s.f107_daily_sfu == 102.0 and s.f107_81day_sfu == 153.0
    assert s.ap_daily == round(sum(range(17, 25)) / 8)
    assert s.ap_3h == tuple(float(a) for a in range(17, 25))
    np.testing.assert_array_equal(h.f107_81day_sfu, [151.0, 152.0, 153.0, 154.0])
    np.testing.assert_array_equal(h.ap_3h[3], np.arange(25, 33))


def test_msis_ap_array_matches_pymsis_reader(sw_file, monkeypatch):
    # Reference: pymsis's own reader of the same file (pymsis.utils.get_f107_ap). Its file
    # selection is module state; monkeypatch restores it (pymsis's use_space_weather_file
    # cannot reset to its default file while that file does not exist).
    h = spw.from_celestrak_csv(sw_file)
    jd = JD_2000 + 366 + np.array([2.0, 2.2, 2.5, 3.1, 3.99])
    f107, f107a, ap = h.msis_indices(jd)
    monkeypatch.setattr(pymsis.utils._SPACE_WEATHER, "path", sw_file)
    monkeypatch.setattr(pymsis.utils._SPACE_WEATHER, "data", None)
    ref_f107, ref_f107a, ref_ap = pymsis.utils.get_f107_ap(spw.jd_to_datetime64(jd))
    np.testing.assert_array_equal(f107, ref_f107)
    np.testing.assert_array_equal(f107a, ref_f107a)
    np.testing.assert_allclose(ap[:, :5], ref_ap[:, :5])
    ok = np.isfinite(ref_ap)          # pymsis leaves the first 57 h of history undefined
    np.testing.assert_allclose(ap[ok], ref_ap[ok])


def test_constant_ap_array():
    # Reference: MSIS's ap-array definition with the same day repeated: 3-hour lags and
    # 8-value means, the latter equal to the mean of the day.
    ap = spw.BENCHMARK_2000.msis_indices(JD_2000 + 7.5 / 24)[2][0]     # 07:30 UT, interval 2
    np.testing.assert_allclose(ap[:5], [30, 27, 39, 56, 22])
    np.testing.assert_allclose(ap[5:], np.mean(spw.BENCHMARK_2000.ap_3h))


def test_missing_file(tmp_path):
    with pytest.raises(spw.SpaceWeatherError, match=r"nope\.csv: space-weather file not found"):
        spw.from_celestrak_csv(tmp_path / "nope.csv")


def test_malformed_files(tmp_path, sw_file):
    bad = tmp_path / "bad.csv"
    bad.write_text("DATE,AP1\n2001-01-01,3\n")
    with pytest.raises(spw.SpaceWeatherError, match="bad.csv: not a CelesTrak space-weather file, missing column"):
        spw.from_celestrak_csv(bad)
    lines = sw_file.read_text().splitlines()
    lines[2] = lines[2].replace(",9,10,11,", ",9,x1,11,")
    bad.write_text("\n".join(lines))
    with pytest.raises(spw.SpaceWeatherError, match="bad.csv: line 3: AP2: cannot read 'x1' as a number"):
        spw.from_celestrak_csv(bad)
    lines[2] = "2001-13-02" + lines[2][10:]
    bad.write_text("\n".join(lines))
    with pytest.raises(spw.SpaceWeatherError, match="bad.csv: line 3: DATE: cannot read '2001-13-02'"):
        spw.from_celestrak_csv(bad)
    bad.write_text(HEADER + "\n")
    with pytest.raises(spw.SpaceWeatherError, match="bad.csv: the space-weather file has no data rows"):
        spw.from_celestrak_csv(bad)


def test_uncovered_dates(sw_file):
    h = spw.from_celestrak_csv(sw_file)
    with pytest.raises(spw.SpaceWeatherError,
                       match=r"SW-All.csv: no space weather for 2001-01-05 \(the run date\); "
                             "the file covers 2001-01-01 to 2001-01-04"):
        h.at(JD_2000 + 366 + 4.5)
    with pytest.raises(spw.SpaceWeatherError,
                       match="no space weather for 2000-12-31 .MSIS needs the previous day's F10.7"):
        h.at(JD_2000 + 366 + 0.5)
    with pytest.raises(spw.SpaceWeatherError, match="2001-01-05"):
        h.check_covers(JD_2000 + 366 + 1, JD_2000 + 366 + 4.2)
    assert issubclass(spw.SpaceWeatherError, ValueError)


def test_constant_values_are_checked():
    with pytest.raises(spw.SpaceWeatherError, match="`ap_3h` must have 8 values, got 3"):
        spw.SpaceWeather(130.0, 160.0, 10.0, (1, 2, 3))
    with pytest.raises(spw.SpaceWeatherError, match=r"`ap_daily` must be within \[0, 400\].*got nan"):
        spw.SpaceWeather(130.0, 160.0, float("nan"))


def test_time_conversions():
    # Reference: JD 2451545.0 is 2000-01-01T12:00 (the J2000 epoch).
    assert spw.to_jd(np.datetime64("2000-01-01T12:00")) == 2451545.0
    assert spw.jd_to_datetime64(2451545.25) == np.datetime64("2000-01-01T18:00")
    assert spw.ut_of_day_s(2451545.25) == 64800.0


@pytest.mark.parametrize("key, value", [("environment.f107_81day_sfu", 1e6), ("environment.f107_sfu", 5000.0),
                                        ("environment.ap", 5000.0), ("environment.f107_81day_sfu", 1000.0),
                                        ("environment.f107_sfu", 1e300), ("environment.ap", -1.0)])
def test_indices_outside_their_physical_domain_are_refused(key, value):
    from edt_exudyn.errors import CaseError
    # Reference: ap is 0-400 by its definition; F10.7 beyond 50-500 sfu is outside every observed
    # value and the fits (issue 27 item 2: 1e6 gave ne = 1 m^-3 and rho NaN with status ok)
    from edt_exudyn.engine.case import load_case
    with pytest.raises(CaseError, match=key.replace(".", r"\.")):
        load_case("OPE1", {key: value})
    with pytest.raises(CaseError, match="ap_3h"):
        load_case("OPE1", {"environment.ap_3h": [30.0] * 7 + [401.0]})
    with pytest.raises(spw.SpaceWeatherError, match="physical domain"):
        spw.SpaceWeather(1e6, 150.0, 30.0)
    assert load_case("OPE1", {"environment.f107_sfu": 500.0, "environment.ap": 400.0}).environment.ap == 400.0


def test_a_table_anchor_with_non_finite_values_is_refused(monkeypatch):
    # Reference: the tables hold log densities, so a model output of NaN, zero or a negative
    # density is a non-finite anchor; it must stop with the reason, never reach a run
    from edt_exudyn.physics.ionosphere import ElectronDensityTable
    table = ElectronDensityTable(JD_2000, spw.BENCHMARK_2000, cache=False)
    inputs, _ = table.anchor_source(table.epoch_day)
    monkeypatch.setattr(table, "anchor_source", lambda day: (inputs, lambda stop: np.array([0.0, -np.inf, np.nan])))
    with pytest.raises(spw.SpaceWeatherError, match="non-finite or non-positive"):
        table.window(0.0, 60.0)
