"""The campaign (edt_exudyn/apps/campaign.py, report.py): the quick campaign end to end through the
CLI, its report holding every case, figure and check, a restart that runs nothing, and a planted
regression in campaign.json flagged by ``--against``. The checks' own references (Kepler, J2
secular theory, the OML laws, the work-energy theorem) are the campaign's; here a fit on a
synthetic series with a known drift and the comparison rules are tested against values built
in the test."""
import json
import math
import re
import shutil
from html import escape as html_escape

import numpy as np
import pytest

from edt_exudyn.apps import cli
from edt_exudyn.apps.campaign import (EM, MAPS, OPE, Job, _execute, compare, load_campaign, plan, secular_slope,
                                 tolerance_of)
from edt_exudyn.errors import CaseError
from edt_exudyn.apps.report import expected_sections


def quick_campaign(tmp_path_factory):
    """The quick campaign in the session's temporary directory (shared with the browser test:
    whichever runs second finds everything done)."""
    out = tmp_path_factory.getbasetemp() / "campaign-quick"
    if not (out / "campaign.json").exists():
        assert cli.main(["campaign", "--quick", "-o", str(out), "--jobs", "2"]) == 0
    return out


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory):
    return quick_campaign(tmp_path_factory)


def test_quick_campaign_report_holds_every_case_and_check(campaign_dir):
    data = json.loads((campaign_dir / "campaign.json").read_text())
    html = (campaign_dir / "report.html").read_text()
    jobs, *_ = plan(True)
    names = [j.name for j in jobs] + list(MAPS) + ["curved-tether"]
    assert set(names) <= set(data["cases"])
    for name in names:
        assert data["cases"][name]["status"] == "ok", (name, data["cases"][name])
    for name in OPE + EM:
        assert re.search(rf">{re.escape(name)}[:<]", html), name
    for section in expected_sections():
        assert f'<section id="{section}">' in html
    # every check is on the page with its value, and none fails
    assert len(data["checks"]) >= 40
    for c in data["checks"]:
        assert html_escape(c["name"]) in html, c["name"]
        assert c["passed"] is not False, c
    evaluated = [c for c in data["checks"] if c["passed"] is not None]
    assert len(evaluated) >= len(data["checks"]) - 2
    groups = {c["group"] for c in evaluated}
    assert groups == {"OPE", "EM", "energy", "crosscheck", "PER"}
    # the figures are embedded (no file or network reference), as PNG data URIs
    assert "<img" in html and 'src="http' not in html and "src='http" not in html
    assert len(re.findall(r'src="data:image/png;base64,', html)) >= 10
    # the deorbit-time table has a row per inclination of the quick maps (0:60:20)
    for inc in (0, 20, 40, 60):
        assert f"<td>{inc}</td>" in html
    # the libration-aware map: its three sweeps, its tables and its figure
    from edt_exudyn.apps.campaign import libration_grids
    grids = libration_grids(True)
    assert set(data["libration_map"]) == set(grids)
    for label, varies in grids.items():
        assert len(data["libration_map"][label]["rows"]) == math.prod(len(v[1]) for v in varies), label
    assert "rigid bar, control at 20 deg (days)" in html and "limit 30 deg (days)" in html
    assert (campaign_dir / "quick" / "figures" / "libration_map.png").exists()
    # physics: a looser libration limit keeps the current on longer, so at one inclination the
    # deorbit time falls as the limit rises (the full map: docs/validation.md); the controlled
    # bar's row at 60 deg is the trade's 20 deg point
    trade = [dict(r, libration_limit_deg=20.0) for r in data["libration_map"]["bar_control"]["rows"]
             if r["inclination_deg"] == 60.0] + data["libration_map"]["trade"]["rows"]
    trade = sorted(trade, key=lambda r: r["libration_limit_deg"])
    assert len(trade) == 2
    assert all(r["deorbit_days"] is not None for r in trade), trade
    assert all(b["deorbit_days"] < a["deorbit_days"] for a, b in zip(trade, trade[1:])), trade
    # and every figure was written as PNG and SVG
    figures = list((campaign_dir / "quick" / "figures").glob("*.png"))
    assert len(figures) >= 8 and all(f.with_suffix(".svg").exists() for f in figures)


def test_report_tables_read(campaign_dir):
    # Reference: each case file's eccentricity (no perigee on e = 0), the quick maps' stop
    # altitude (a perigee drop, not the descent to 200 km), and the costs' own columns
    import edt_exudyn as edt
    from edt_exudyn.apps.report import metric_header
    data = json.loads((campaign_dir / "campaign.json").read_text())
    html = (campaign_dir / "report.html").read_text()
    assert data["schema_version"] == 2
    for name in OPE:
        case = edt.load_case(name)
        has_argp = "argp_rate_deg_day" in data["cases"][name]["metrics"]
        assert has_argp == (case["orbit.eccentricity"] > 0.0), name
    # one column per quantity, its unit in the header
    assert f"<th>{metric_header('final_a_m')}</th>" in html and metric_header("final_a_m") == "final a (m)"
    assert "<th>raan rate (deg/day)</th>" in html and "figures of merit</th>" not in html
    # quick maps: what was run, not "deorbit time"
    per = html[html.index('<section id="per">'):html.index('<section id="tempest">')]
    assert "deorbit time (days)</th>" not in per and "perigee drop" in per
    # the maps integrate the tether's cut risk (campaign.MAP_RISK): a survival in (0, 1) per point
    assert "tether survival (debris + meteoroids)</th>" in per
    for m in data["maps"].values():
        assert all(0.0 < r["survival_probability"] < 1.0 for r in m["rows"] if r["status"] == "ok")
    # one clock per table: the rate is the simulated days over the same wall time
    for c in data["costs"]:
        if c.get("sim_days_per_s") is not None:
            assert c["sim_days_per_s"] == pytest.approx(c["simulated_days"] / c["wall_time_s"], rel=1e-12)
    assert "run wall time (s)" in html and "simulated days per run wall second" in html


def test_restart_runs_nothing_and_planted_regression_is_flagged(campaign_dir, tmp_path, capsys):
    summaries = {p: p.stat().st_mtime_ns for p in (campaign_dir / "quick" / "runs").glob("*/summary.json")}
    assert len(summaries) == len(plan(True)[0])
    good = tmp_path / "good.json"
    shutil.copy(campaign_dir / "campaign.json", good)
    data = json.loads(good.read_text())
    planted = json.loads(good.read_text())
    was = planted["cases"]["PER1"]["metrics"]["deorbit_i60_days"]
    planted["cases"]["PER1"]["metrics"]["deorbit_i60_days"] = was * 1.01      # beyond rel 1e-3
    planted["cases"]["OPE4"]["metrics"]["final_a_m"] += 1e-5                 # within 1e-3 m
    path = tmp_path / "planted.json"
    path.write_text(json.dumps(planted))
    capsys.readouterr()
    assert cli.main(["campaign", "--quick", "-o", str(campaign_dir), "--against", str(path)]) == 1
    captured = capsys.readouterr()
    out = captured.out
    assert "0 runs to do" in out
    # the campaign's bar counts runs and map points (the libration map's too), those found done at
    # once: all of them here
    from edt_exudyn.apps.campaign import libration_grids
    n_libration = sum(math.prod(len(v[1]) for v in varies) for varies in libration_grids(True).values())
    total = len(plan(True)[0]) + 1 + len(MAPS) * 4 + n_libration
    assert f"campaign (quick): {total}/{total} runs" in captured.err
    assert "CHANGED PER1 deorbit_i60_days" in out and "OPE4 final_a_m" not in out
    assert re.search(r"1 changes beyond tolerance", out)
    # nothing was run again
    assert {p: p.stat().st_mtime_ns for p in summaries} == summaries
    html = (campaign_dir / "report.html").read_text()
    assert "deorbit_i60_days" in html and "changes beyond tolerance" in html
    # against itself: nothing flagged
    assert compare(data, data)["flagged"] == []
    # a full campaign is not compared with a quick one
    data["mode"] = "full"
    path.write_text(json.dumps(data))
    assert cli.main(["campaign", "--quick", "-o", str(campaign_dir), "--against", str(path)]) == 2


def test_compare_flags_changes_beyond_tolerance_and_checks_that_stop_passing():
    old = {"cases": {"A": {"metrics": {"x_days": 10.0, "y_m": 7e6, "gone_N": 1.0}}},
           "checks": [{"name": "k1", "group": "G", "passed": True}, {"name": "k2", "group": "G", "passed": True}]}
    new = {"cases": {"A": {"metrics": {"x_days": 10.0 * (1 + 0.9e-3), "y_m": 7e6 + 0.1, "gone_N": None}}},
           "checks": [{"name": "k1", "group": "G", "passed": True}, {"name": "k2", "group": "G", "passed": False}]}
    flagged = compare(old, new)["flagged"]
    assert tolerance_of("x_days") == {"rel": 1e-3} and tolerance_of("y_m")["rel"] == 1e-8
    # 0.9e-3 relative is within rel 1e-3; 0.1 m on 7e6 m exceeds max(1e-8 * 7e6, 1e-3) = 0.07 m
    assert {(f["case"], f["metric"]) for f in flagged} == {("A", "y_m"), ("A", "gone_N"), ("G", "k2")}
    new["cases"].pop("A")
    assert compare(old, new)["flagged"][0]["reason"] == "case missing"


def test_secular_fit_recovers_a_known_drift():
    # Reference: the drift built into a synthetic series with short-period terms of u and f
    t = np.arange(0.0, 86400.0, 60.0)
    n = 2 * math.pi / 5800.0
    f = n * t + 0.01 * np.sin(n * t)
    u = f + 1e-6 * t
    ts = {"t_s": t, "ta_deg": np.degrees(f), "argp_deg": np.degrees(u - f)}
    y = 3e-7 * t + 2e-3 * np.sin(2 * u) + 5e-4 * np.cos(u + 0 * f) + 1e-4 * np.sin(2 * u - f)
    assert secular_slope(ts, y, circular=False) == pytest.approx(3e-7, rel=1e-6)


def test_bad_against_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "x.json"
    bad.write_text("{not json")
    with pytest.raises(CaseError, match="not JSON"):
        load_campaign(bad)
    bad.write_text(json.dumps({"format": 99}))
    assert cli.main(["campaign", "--quick", "-o", str(tmp_path / "c"), "--against", str(bad)]) == 2
    assert "format" in capsys.readouterr().err
    assert cli.main(["campaign", "--quick", "-o", str(tmp_path / "c"), "--overlay", "nonsense"]) == 2


def test_tempest_overlay_is_drawn_on_the_figures(campaign_dir, tmp_path, capsys):
    # TeMPEST-C tables written here in its format (test_tempest.write_sample) from our own runs:
    # the overlay must reproduce our curves where it is drawn, and the report must list it
    from edt_exudyn.engine.outputs import read_timeseries
    from test_tempest import write_sample
    runs = campaign_dir / "quick" / "runs"
    ope1 = read_timeseries(runs / "OPE1")
    write_sample(tmp_path / "OPE1.out", {"MET_(days)": ope1["t_s"] / 86400.0, "Alt_J2_(km)": ope1["alt_m"] / 1e3,
                                         "Eccentricity": ope1["e"], "Inclin_(deg)": ope1["inc_deg"]},
                 [("MET_(days)", "{:15.9f}"), ("Alt_J2_(km)", "{:11.4f}"), ("Eccentricity", "{:13.9f}"),
                  ("Inclin_(deg)", "{:13.7f}")])
    days = [r for r in json.loads((campaign_dir / "campaign.json").read_text())["maps"]["PER2"]["rows"]
            if r["inclination_deg"] == 20.0][0]["deorbit_days"]
    t = np.linspace(0.0, 2 * days, 50)
    write_sample(tmp_path / "PER2_i20.out", {"MET_(days)": t, "Alt_J2_(km)": 565.0 - 60.0 * t / days},
                 [("MET_(days)", "{:15.9f}"), ("Alt_J2_(km)", "{:11.4f}")])
    capsys.readouterr()
    assert cli.main(["campaign", "--quick", "-o", str(campaign_dir), "--overlay", f"tempest={tmp_path}"]) == 0
    assert "0 runs to do" in capsys.readouterr().out
    html = (campaign_dir / "report.html").read_text()
    section = html[html.index('<section id="tempest">'):]
    assert "OPE1.out" in section and "PER2" in section and "20 deg" in section
    assert "OPE1, osculating elements" in html          # Figs. 1-3 drawn for the overlaid case too
    assert (campaign_dir / "quick" / "figures" / "OPE1_elements.svg").exists()
    # a directory without tables is bad input
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli.main(["campaign", "--quick", "-o", str(campaign_dir), "--overlay", f"tempest={empty}"]) == 2


def test_local_processes_and_dask_give_identical_runs():
    # Reference: the same job on two executors (spawned processes, a Dask LocalCluster)
    import dask.distributed as distributed
    tasks = [("job", Job(f"OPE{k}", f"OPE{k}", ("simulation.duration_days=0.05",), "OPE")) for k in (1, 9)]
    local = {p.name: r for _, p, r, err in _execute(tasks, jobs=2) if err is None}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        remote = {p.name: r for _, p, r, err in _execute(tasks, scheduler=client) if err is None}
    assert set(local) == set(remote) == {"OPE1", "OPE9"}
    for name in local:
        for col in ("t_s", "x_m", "vz_m_s", "a_m"):
            np.testing.assert_array_equal(local[name]["columns"][col], remote[name]["columns"][col])
