"""The TeMPEST-C table reader (edt_exudyn/apps/tempest.py) against tables written here in TeMPEST-C's
output format (docs/tempest.md: a '#' header of right-justified labels with units, fixed-width
columns, words for the text variables, optional comment lines, -tdelim tabs). References: the
values the sample was written from (to their printed precision), the accurate OML solver for the
derived L*, xi_t and i_av, and the linear crossing of a written altitude profile."""
import math

import numpy as np
import pytest

from edt_exudyn.engine.case import load_case
from edt_exudyn.physics.electrical import solve_straight
from edt_exudyn.physics.environment import electrical_hardware
from edt_exudyn.errors import CaseError
from edt_exudyn.apps.tempest import deorbit_days, derive_electrics, find_runs, map_points, read_table

# label, printf width and precision, as TeMPEST-C prints these variables
FORMAT = [("MET_(days)", "{:15.9f}"), ("Rx_(km)", "{:10.3f}"), ("Vx_(m/s)", "{:10.3f}"),
          ("Alt_J2_(km)", "{:11.4f}"), ("Eccentricity", "{:13.9f}"), ("Inclin_(deg)", "{:13.7f}"),
          ("B0xE(nT)", "{:9.2f}"), ("Ne_(#/m^3)", "{:13.5e}"), ("Neut_(kg/m^3)", "{:14.4e}"),
          ("Sat_RA (deg)", "{:11.4f}"), ("Neut_model", "{:>12s}")]


def sample_values(n=40):
    t_day = np.arange(n) * 10.0 / 86400.0 * 5
    return {
        "MET_(days)": t_day, "Rx_(km)": 6978.136 * np.cos(t_day * 90), "Vx_(m/s)": -7557.0 * np.sin(t_day * 90),
        "Alt_J2_(km)": 600.0 - 20.0 * t_day, "Eccentricity": np.full(n, 0.005), "Inclin_(deg)": np.full(n, 60.0),
        "B0xE(nT)": 20000.0 * np.sin(t_day * 90), "Ne_(#/m^3)": 1e11 * (1.5 + np.sin(t_day * 45)),
        "Neut_(kg/m^3)": 1e-13 * (2 + np.cos(t_day * 45)), "Sat_RA (deg)": np.degrees(t_day * 90) % 360,
        "Neut_model": ["MSIS-86"] * n,
    }


def write_sample(path, values, fmt=FORMAT, *, tabs=False, comments=()):
    """A table as TeMPEST-C writes one: header labels right-justified over their columns."""
    widths = [len(f.format("x" if "s}" in f else 0.0)) for _, f in fmt]
    sep = "\t" if tabs else " "
    lines = list(comments)
    lines.append("#" + sep.join(label.rjust(w) for (label, _), w in zip(fmt, widths)))
    n = len(values[fmt[0][0]])
    for k in range(n):
        lines.append(" " + sep.join(f.format(values[label][k]) for label, f in fmt))
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("tabs", [False, True])
def test_round_trip_of_a_sample_table(tmp_path, tabs):
    v = sample_values()
    path = write_sample(tmp_path / "OPE1.out", v, tabs=tabs, comments=["# Simple Test file", "# 2000 001/00:00:00"])
    t = read_table(path)
    assert t.labels == [label for label, _ in FORMAT]
    assert t.comments[0].startswith("# Simple")
    # SI columns, to the printed precision (half a unit of the last printed digit, times the factor)
    np.testing.assert_allclose(t["t_s"], v["MET_(days)"] * 86400.0, atol=0.5e-9 * 86400.0)
    np.testing.assert_allclose(t["x_m"], v["Rx_(km)"] * 1e3, atol=0.5)
    np.testing.assert_allclose(t["vx_m_s"], v["Vx_(m/s)"], atol=5e-4)
    np.testing.assert_allclose(t["alt_m"], v["Alt_J2_(km)"] * 1e3, atol=0.05)
    np.testing.assert_allclose(t["e"], 0.005, atol=5e-10)
    np.testing.assert_allclose(t["inc_deg"], 60.0, atol=5e-8)
    np.testing.assert_allclose(t["Bx_T"], v["B0xE(nT)"] * 1e-9, atol=0.005e-9)
    np.testing.assert_allclose(t["ne_m3"], v["Ne_(#/m^3)"], rtol=5e-6)
    np.testing.assert_allclose(t["rho_kg_m3"], v["Neut_(kg/m^3)"], rtol=5e-5)
    # unknown labels stay under their own names, the spaced one included; words stay words
    np.testing.assert_allclose(t.raw["Sat_RA (deg)"], v["Sat_RA (deg)"], atol=5e-5)
    assert list(t.raw["Neut_model"]) == v["Neut_model"]


def test_bad_tables_name_the_file_and_line(tmp_path):
    v = sample_values(5)
    good = write_sample(tmp_path / "a.out", v).read_text().splitlines()
    bad = tmp_path / "short.out"
    bad.write_text("\n".join(good[:3] + [good[3].rsplit(" ", 3)[0]] + good[4:]) + "\n")
    with pytest.raises(CaseError, match=r"short\.out.*line 4.*values for 11 header labels"):
        read_table(bad)
    binary = tmp_path / "bin.out"
    binary.write_bytes(b"$P\r\n\x05\x00\x01\x00")
    with pytest.raises(CaseError, match="unbinarify"):
        read_table(binary)
    nohead = tmp_path / "nohead.out"
    nohead.write_text("\n".join(good[1:]) + "\n")
    with pytest.raises(CaseError, match="header"):
        read_table(nohead)
    back = tmp_path / "back.out"
    back.write_text("\n".join(good[:3] + [good[2]] + good[3:]) + "\n")
    with pytest.raises(CaseError, match="does not increase"):
        read_table(back)


def test_derived_electrics_match_the_accurate_oml_solver(tmp_path):
    # Reference: electrical.solve_straight at the written E_m and N0 (EM1-round: all bare)
    case = load_case("EM1-round")
    hw, geom = electrical_hardware(case), case.tether_geometry
    em = np.array([0.05, 0.1, 0.15, 0.2])
    ne = np.array([3e10, 1e11, 4e11, 1e12])
    sols = [solve_straight(e, n, hw, geom, n_points=3) for e, n in zip(em, ne)]
    iav_A = np.array([s.I_av_A for s in sols])
    fmt = [("MET_(days)", "{:15.9f}"), ("Ne_(#/m^3)", "{:13.5e}"), ("VxB0.L__(V)", "{:13.4f}"),
           ("I_b_ave_(A)", "{:12.7f}")]
    values = {"MET_(days)": np.arange(4) / 1440.0, "Ne_(#/m^3)": ne, "VxB0.L__(V)": em * geom.L_b_m,
              "I_b_ave_(A)": iav_A}
    t = read_table(write_sample(tmp_path / "EM1-round.out", values, fmt))
    d = derive_electrics(t, case)
    np.testing.assert_allclose(d["Em_V_m"], em, rtol=1e-6)
    np.testing.assert_allclose(d["xi_t"], [s.xi_t for s in sols], rtol=1e-5)
    np.testing.assert_allclose(d["Lstar_m"], [s.Lstar_m for s in sols], rtol=1e-5)
    np.testing.assert_allclose(d["i_av"], [s.i_av for s in sols], rtol=1e-5, atol=1e-7)


def test_deorbit_time_and_run_discovery(tmp_path):
    # Reference: the altitude profile h = 600 km - 4 km/day, written daily, crosses 505 km at 23.75 days
    fmt = [("MET_(days)", "{:15.9f}"), ("Alt_J2_(km)", "{:11.4f}")]
    days = np.arange(0.0, 40.0)
    write_sample(tmp_path / "PER2_i60.out", {"MET_(days)": days, "Alt_J2_(km)": 600.0 - 4.0 * days}, fmt)
    write_sample(tmp_path / "per2_i90.out", {"MET_(days)": days, "Alt_J2_(km)": 600.0 - 1.0 * days}, fmt)
    write_sample(tmp_path / "OPE1.out", sample_values(3))
    (tmp_path / "notes.txt").write_text("not a table\n")
    (tmp_path / "XYZ9.out").write_text("# a\n 1\n")
    found = find_runs(tmp_path, ["OPE1", "PER2", "EM1-round"])
    assert set(found["runs"]) == {"OPE1"} and set(found["maps"]) == {"PER2"}
    assert sorted(found["maps"]["PER2"]) == [60.0, 90.0]
    assert deorbit_days(read_table(found["maps"]["PER2"][60.0]), 505e3) == pytest.approx(23.75, abs=1e-9)
    # 90 deg never falls below 505 km within the table: no point on the map
    assert map_points(found["maps"]["PER2"], 505e3) == [(60.0, pytest.approx(23.75))]
    with pytest.raises(CaseError, match="not a directory"):
        find_runs(tmp_path / "missing", ["OPE1"])
    assert math.isfinite(read_table(found["runs"]["OPE1"])["t_s"][-1])
