"""Every run file the package reads back is checked (issue 27 item 3): a truncated, empty,
header-only, corrupted or edited time series, summary.json or checkpoint.npz gives one line
naming the file and the problem, exit code 2, and leaves every file as it was. The reference
is that contract; each damaged file is made from a real run's file."""
import json
import re
import zipfile

import numpy as np
import pytest

from edt_exudyn.apps import cli

SHORT = ["--set", "simulation.duration_days=0.02", "--set", "simulation.output_step_s=120"]


def _damage_csv(path, how):
    data = path.read_bytes()
    lines = data.split(b"\n")
    if how == "truncated":
        path.write_bytes(data[: len(lines[0]) + 1 + len(lines[1]) // 2])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "header_only":
        path.write_bytes(lines[0] + b"\n")
    elif how == "edited_text":
        path.write_bytes(b"\n".join(lines[:2] + [b"abc" + lines[2][lines[2].index(b","):]] + lines[3:]))
    elif how == "time_reversed":
        path.write_bytes(b"\n".join(lines[:1] + [b"1e30" + lines[1][lines[1].index(b","):]] + lines[2:]))
    elif how == "column_dropped":
        path.write_bytes(b"\n".join(b",".join(line.split(b",")[:3]) for line in lines))


def _damage_json(path, how):
    if how == "truncated":
        path.write_bytes(path.read_bytes()[:100])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "binary":
        path.write_bytes(bytes(range(256)))
    elif how == "a_list":
        path.write_text("[1, 2]")
    elif how == "no_inputs":
        summary = json.loads(path.read_text())
        del summary["inputs"]
        path.write_text(json.dumps(summary))


def _snapshot(d):
    return {f.name: f.read_bytes() for f in d.iterdir() if f.is_file()}


def _assert_one_line_exit_2(argv, capsys, path):
    code = cli.main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and str(path) in err and "Traceback" not in err, err


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    assert cli.main(["run", "OPE1", "-o", str(out), *SHORT]) == 0
    return out / "OPE1"


DAMAGES = ([("timeseries.csv", _damage_csv, how) for how in ("truncated", "empty", "header_only", "edited_text",
                                                             "time_reversed", "column_dropped")]
           + [("summary.json", _damage_json, how) for how in ("truncated", "empty", "binary", "a_list", "no_inputs")])


@pytest.mark.parametrize("name, damage, how", DAMAGES, ids=[f"{n}-{h}" for n, _, h in DAMAGES])
def test_a_damaged_run_file_is_refused_by_plot_and_read_run(name, damage, how, run_dir, tmp_path, capsys):
    import shutil
    from edt_exudyn import read_run
    from edt_exudyn.errors import CaseError
    d = tmp_path / "OPE1"
    shutil.copytree(run_dir, d)
    damage(d / name, how)
    before = _snapshot(d)
    _assert_one_line_exit_2(["plot", str(d)], capsys, d / name)
    if how != "column_dropped":        # read_run returns whatever columns a run wrote
        with pytest.raises(CaseError, match=name):
            read_run(d)
    assert _snapshot(d) == before


def test_a_damaged_parquet_time_series_is_refused(tmp_path, capsys):
    assert cli.main(["run", "OPE1", "-o", str(tmp_path), *SHORT, "--set", 'simulation.output_format="parquet"']) == 0
    path = tmp_path / "OPE1" / "timeseries.parquet"
    path.write_bytes(path.read_bytes()[:-40])         # the footer torn off
    before = _snapshot(path.parent)
    _assert_one_line_exit_2(["plot", str(path.parent)], capsys, path)
    assert _snapshot(path.parent) == before


@pytest.mark.parametrize("how", ["truncated", "empty", "random", "no_time", "not_an_archive_of_arrays"])
def test_a_damaged_checkpoint_is_refused_by_resume_and_nothing_is_overwritten(how, tmp_path, capsys):
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.engine.checkpoint import CHECKPOINT, RunStream, prepare_run_dir
    case = load_case("OPE1", [s for s in SHORT if s != "--set"])
    d = prepare_run_dir(tmp_path, case.name)
    stream = RunStream(d, case, 0.0)
    stream.rows({"t_s": np.array([0.0, 120.0]), "a_m": np.array([7e6, 7e6])})
    stream.checkpoint({"t": 120.0, "y": np.zeros(6), "h": 60.0, "nfev": 10, "i_out": 2}, now=True)
    stream.writer.close()
    path = d / CHECKPOINT
    if how == "truncated":
        path.write_bytes(path.read_bytes()[:200])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "random":
        path.write_bytes(np.random.default_rng(1).bytes(3000))
    elif how == "no_time":
        state = dict(np.load(path))
        del state["t"]
        np.savez(path, **state)
    elif how == "not_an_archive_of_arrays":
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("rows.npy", b"not an array")
    before = _snapshot(d)
    _assert_one_line_exit_2(["run", "OPE1", "-o", str(tmp_path), *SHORT, "--resume"], capsys, path)
    assert _snapshot(d) == before


# ---- sweeps, campaigns and TeMPEST tables (issue 27 item 3, the rest) ---------------------------
SWEEP = ["sweep", "OPE1", "--vary", "orbit.inclination_deg=10,20", "--jobs", "1", *SHORT]


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweeps")
    assert cli.main([*SWEEP, "-o", str(out)]) == 0
    return out / "OPE1"


def _damage_sweep_csv(path, how):
    data = path.read_bytes()
    lines = data.split(b"\n")
    if how == "truncated":
        path.write_bytes(data[:-20])                       # the last row torn
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "header_only":
        path.write_bytes(lines[0] + b"\n")
    elif how == "binary":
        path.write_bytes(bytes(range(256)))
    elif how == "edited_status":
        path.write_bytes(data.replace(b",ok,", b",fine,", 1))
    elif how == "edited_number":
        cells = lines[1].split(b",")
        cells[5] = b"many"                                 # simulated_days
        path.write_bytes(b"\n".join([lines[0], b",".join(cells), *lines[2:]]))
    elif how == "edited_label":
        path.write_bytes(b"\n".join([lines[0], b"ten" + lines[1][lines[1].index(b","):], *lines[2:]]))
    elif how == "short_row":
        path.write_bytes(b"\n".join([lines[0], lines[1].rsplit(b",", 2)[0], *lines[2:]]))
    elif how == "other_keys":
        path.write_bytes(data.replace(b"orbit.inclination_deg", b"orbit.raan_deg", 1))


def _damage_sweep_json(path, how):
    if how in ("truncated", "empty", "binary", "a_list"):
        _damage_json(path, how)
    elif how == "no_vary":
        record = json.loads(path.read_text())
        del record["vary"]
        path.write_text(json.dumps(record))
    elif how == "vary_not_keys":
        record = json.loads(path.read_text())
        record["vary"] = [5]
        path.write_text(json.dumps(record))


SWEEP_DAMAGES = ([("sweep.csv", _damage_sweep_csv, how) for how in
                  ("truncated", "empty", "header_only", "binary", "edited_status", "edited_number", "edited_label",
                   "short_row", "other_keys")]
                 + [("sweep.json", _damage_sweep_json, how) for how in
                    ("truncated", "empty", "binary", "a_list", "no_vary", "vary_not_keys")])
# what the same sweep command does again: a torn last row is cut off and its point run again, an
# empty or header-only file is a sweep with no row yet (the documented restart); the rest are refused
RESTART_CONTINUES = {"truncated", "empty", "header_only"}


@pytest.mark.parametrize("name, damage, how", SWEEP_DAMAGES, ids=[f"{n}-{h}" for n, _, h in SWEEP_DAMAGES])
def test_a_damaged_sweep_file_is_refused_by_plot_read_sweep_and_the_restart(name, damage, how, sweep_dir, tmp_path,
                                                                          capsys):
    import shutil
    from edt_exudyn import read_sweep
    from edt_exudyn.errors import CaseError
    d = tmp_path / "OPE1"
    shutil.copytree(sweep_dir, d)
    damage(d / name, how)
    before = _snapshot(d)
    _assert_one_line_exit_2(["plot", str(d)], capsys, d / name)
    with pytest.raises(CaseError, match=name):
        read_sweep(d)
    if name == "sweep.json" or how not in RESTART_CONTINUES:
        _assert_one_line_exit_2([*SWEEP, "-o", str(tmp_path)], capsys, d / name)
    assert _snapshot(d) == before


def test_a_sweep_restarted_after_a_torn_row_runs_that_point_again(sweep_dir, tmp_path):
    """The recovery the refusal names: the torn row is dropped and its point run once more, so the
    file is whole again with one row per point (grid labels as the sweep wrote them)."""
    import shutil
    from edt_exudyn import read_sweep
    d = tmp_path / "OPE1"
    shutil.copytree(sweep_dir, d)
    _damage_sweep_csv(d / "sweep.csv", "truncated")
    assert cli.main([*SWEEP, "-o", str(tmp_path)]) == 0
    frame = read_sweep(d)
    assert list(frame["orbit.inclination_deg"]) == [10.0, 20.0] and list(frame["status"]) == ["ok", "ok"]


def _campaign_damage(path, how):
    good = {"format": 1, "mode": "quick", "cases": {"OPE1": {"metrics": {"a_rate": 1.0}}}, "checks": []}
    from edt_exudyn.apps.campaign import FORMAT_VERSION
    good["format"] = FORMAT_VERSION
    text = json.dumps(good)
    edits = {"truncated": text[:30], "empty": "", "binary": bytes(range(256)).decode("latin-1"), "a_list": "[1]",
             "cases_a_list": text.replace('{"OPE1": {"metrics": {"a_rate": 1.0}}}', "[]"),
             "metric_text": text.replace("1.0", '"fast"'), "no_metrics": text.replace('"metrics"', '"m"'),
             "checks_edited": text.replace('"checks": []', '"checks": [{"name": 3}]'),
             "mode_edited": text.replace('"quick"', '"slow"')}
    path.write_text(edits[how], encoding="latin-1")


@pytest.mark.parametrize("how", ["truncated", "empty", "binary", "a_list", "cases_a_list", "metric_text",
                                 "no_metrics", "checks_edited", "mode_edited"])
def test_a_damaged_campaign_json_is_refused_before_any_work(how, tmp_path, capsys):
    old = tmp_path / "campaign.json"
    _campaign_damage(old, how)
    out = tmp_path / "new"
    _assert_one_line_exit_2(["campaign", "--quick", "-o", str(out), "--against", str(old)], capsys, old)
    assert not out.exists()


TEMPEST_GOOD = "# MET_(days)  Alt_J2_(km)  Ne_(#/m^3)\n0.0 600.0 1e11\n0.5 599.0 1e11\n1.0 598.0 1e11\n"


@pytest.mark.parametrize("how, problem", [
    ("truncated", "values for 3 header labels"), ("empty", "no '#' header"), ("header_only", "no data rows"),
    ("binary", "not a text file"), ("edited_word", "not a number"), ("edited_nan", "not a finite number"),
    ("no_time", "no MET_"), ("time_edited", "does not increase")])
def test_a_damaged_tempest_table_is_refused_before_any_run(how, problem, tmp_path, capsys):
    """--overlay tempest=DIR reads every table it finds before the campaign runs anything."""
    text = {"truncated": TEMPEST_GOOD[:-9], "empty": "", "header_only": TEMPEST_GOOD.split("\n")[0] + "\n",
            "binary": None, "edited_word": TEMPEST_GOOD.replace("599.0", "abc"),
            "edited_nan": TEMPEST_GOOD.replace("599.0", "nan"),
            "no_time": TEMPEST_GOOD.replace("MET_(days)", "Elapsed"),
            "time_edited": TEMPEST_GOOD.replace("0.5 599", "1.5 599")}[how]
    tables = tmp_path / "tempest"
    tables.mkdir()
    path = tables / "OPE1.out"
    path.write_bytes(b"\xff\xfe\x00binary" if text is None else text.encode())
    out = tmp_path / "new"
    _assert_one_line_exit_2(["campaign", "--quick", "-o", str(out), "--overlay", f"tempest={tables}"], capsys, path)
    from edt_exudyn.errors import CaseError
    from edt_exudyn.apps.tempest import read_table
    with pytest.raises(CaseError, match=re.escape(problem)):
        read_table(path)
    assert not out.exists()
