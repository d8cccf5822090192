"""The campaign (edt_exudyn/campaign.py, report.py): the quick campaign end to end through the
CLI, its report holding every case, figure and check, a restart that runs nothing, and a planted
regression in campaign.json flagged by ``--against``. The checks' own references (Kepler, J2
secular theory, the OML laws, the work-energy theorem) are the campaign's; here a fit on a
synthetic series with a known drift and the comparison rules are tested against values built
in the test."""
import json
from html import escape as html_escape
import math
import re
import shutil

import numpy as np
import pytest

from edt_exudyn import cli
from edt_exudyn.campaign import (EM, MAPS, OPE, compare, load_campaign, plan, secular_slope, tolerance_of)
from edt_exudyn.errors import CaseError
from edt_exudyn.report import expected_sections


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
    # and every figure was written as PNG and SVG
    figures = list((campaign_dir / "quick" / "figures").glob("*.png"))
    assert len(figures) >= 8 and all(f.with_suffix(".svg").exists() for f in figures)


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
    out = capsys.readouterr().out
    assert "0 runs to do" in out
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
