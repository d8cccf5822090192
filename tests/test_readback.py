"""Every run file the package reads back is checked (issue 27 item 3): a truncated, empty,
header-only, corrupted or edited time series, summary.json or checkpoint.npz gives one line
naming the file and the problem, exit code 2, and leaves every file as it was. The reference
is that contract; each damaged file is made from a real run's file."""
import json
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
