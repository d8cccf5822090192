"""One meaning per field (issue 24 item 5): summary.json's status is a word with its code
beside it, checked against the mapping documented in docs/output-schema.md; a version-1
summary (numeric status) still reads and plots."""
import json
import re
from pathlib import Path

import pytest

import edt_exudyn as edt
from edt_exudyn.engine import status as S
from edt_exudyn.physics.kernels import status as K
from edt_exudyn.engine.summary_schema import SCHEMA_VERSION, upgrade_summary

DOC = Path(__file__).resolve().parent.parent / "docs" / "output-schema.md"
SHORT = {"simulation.duration_days": 0.01, "simulation.output_step_s": 120.0}


def documented_status_table() -> dict:
    """code name -> (code, word) from the status table of docs/output-schema.md."""
    rows = re.findall(r"^\| `(STATUS_\w+)` \| (-?\d+) \| (\w+) \|", DOC.read_text(), re.M)
    return {name: (int(code), word) for name, code, word in rows}


def test_every_status_code_has_its_documented_word():
    # Reference: the table of the documentation, and the code's own list of successes
    codes = {n: getattr(K, n) for n in dir(K) if n.startswith("STATUS_")}
    table = documented_status_table()
    assert set(table) == set(codes), "every code of physics/kernels/status.py is documented, and only those"
    for name, code in codes.items():
        assert table[name][0] == code, name
        assert S.status_word(code) == table[name][1], name
        assert S.status_word(code) in S.STATUS_WORDS
        assert (S.status_word(code) in S.FINISHED_WORDS) == (code in S.SUCCESS), name
    assert S.status_word(-99) == "failed"       # an unknown code is a failure, never "ok"


def test_summary_status_word_matches_its_code_on_disk(tmp_path):
    # a deorbit (stop altitude just below the start) and a run to the duration, written and read back
    deorbit = edt.run_case("OPE9", dict(SHORT, **{"simulation.stop_altitude_km": 599.0,
                                                  "simulation.duration_days": 0.2}))
    to_end = edt.run_case("OPE9", SHORT)
    table = {code: word for code, word in documented_status_table().values()}
    for result, code in ((deorbit, K.STATUS_ALTITUDE), (to_end, K.STATUS_DONE)):
        d = result.write(tmp_path / str(code))
        on_disk = json.loads((d / "summary.json").read_text())
        assert on_disk["status_code"] == code and on_disk["status"] == table[code] == "ok"
        assert on_disk["schema_version"] == SCHEMA_VERSION and on_disk["success"] is True
    # the deorbit run ended on the event: its time is the last row's
    assert deorbit.summary["deorbit_days"] == pytest.approx(deorbit["t_s"][-1] / 86400.0, rel=1e-15)
    assert to_end.summary["deorbit_days"] is None


def _as_version_1(run_dir: Path):
    """Rewrite a summary.json the way version 1 wrote it: the numeric code under status."""
    path = run_dir / "summary.json"
    old = json.loads(path.read_text())
    old["status"] = old.pop("status_code")
    del old["schema_version"]
    path.write_text(json.dumps(old))
    return old


def test_version_1_summary_reads_and_plots(tmp_path):
    from edt_exudyn.engine.plotting import plot_run
    result = edt.run_case("OPE9", dict(SHORT, **{"simulation.stop_altitude_km": 599.0,
                                                 "simulation.duration_days": 0.2}))
    d = result.write(tmp_path)
    old = _as_version_1(d)
    assert isinstance(old["status"], int)
    again = edt.read_run(d)
    assert again.summary["status"] == "ok" and again.summary["status_code"] == K.STATUS_ALTITUDE
    assert again.summary["schema_version"] == SCHEMA_VERSION
    assert json.loads((d / "summary.json").read_text())["status"] == K.STATUS_ALTITUDE     # file left as it was
    figures = plot_run(d)
    assert d / "deorbit.png" in figures and all(f.is_file() and f.stat().st_size > 0 for f in figures)
    # upgrading a current summary changes nothing
    assert upgrade_summary(result.summary) == result.summary


def test_result_plot_draws_the_cli_figures_from_memory(tmp_path):
    # Reference: the figures plot_run draws from the run's files (what `edt-exudyn plot` does):
    # Result.plot, from the columns in memory, gives the same files, byte for byte
    from edt_exudyn.engine.plotting import plot_run
    result = edt.run_case("OPE9", dict(SHORT, **{"simulation.stop_altitude_km": 599.0,
                                                 "simulation.duration_days": 0.2}))
    before = {k: v.copy() for k, v in result.columns.items()}
    in_memory = result.plot(tmp_path / "memory")
    assert set(result.columns) == set(before)          # drawing adds no column to the result
    assert not (tmp_path / "memory" / "OPE9" / "timeseries.csv").exists()
    from_disk = plot_run(result.write(tmp_path / "disk"))
    assert [p.name for p in in_memory] == [p.name for p in from_disk] and "deorbit.png" in [p.name for p in in_memory]
    for a, b in zip(in_memory, from_disk):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_a_summary_with_a_bad_schema_version_is_refused(tmp_path):
    from edt_exudyn.errors import CaseError
    d = edt.run_case("OPE9", SHORT).write(tmp_path)
    summary = json.loads((d / "summary.json").read_text())
    summary["schema_version"] = "two"
    (d / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(CaseError, match="schema_version"):
        edt.read_run(d)
