"""The command line's conventions (issue 20, "Command-line conventions"): --version, the bare
command, output piped into `head`, `show` (the resolved case as TOML that `run` takes back),
`keys` (the schema), --vary errors and a stop altitude the run starts below.

The references are independent of the code under test: the package's own __version__, the
schema (case.SCHEMA) and its defaults, tomllib reading the printed TOML, the bytes of the time
series `run CASE --set ...` writes, and the altitude of the first row of a run.
"""
import os
from pathlib import Path
import subprocess
import sys
import tomllib

import pytest

import edt_exudyn
from edt_exudyn.apps import cli
from edt_exudyn.engine.case import SCHEMA, Check, load_case, shipped_cases, si_name, start_altitude_m, unit_of
from edt_exudyn.engine.outputs import read_timeseries

EXE = [sys.executable, "-m", "edt_exudyn"]


def _cli(*args, **kwargs):
    return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=300, **kwargs)


def test_version_is_the_package_version():
    p = _cli("--version")
    assert p.returncode == 0 and p.stderr == ""
    assert p.stdout.split() == ["edt-exudyn", edt_exudyn.__version__]


def test_bare_command_prints_the_help_and_exits_0():
    p = _cli()
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: edt-exudyn")
    for command in ("run", "sweep", "show", "keys", "cases"):
        assert f"\n    {command} " in p.stdout


def test_output_piped_into_head_ends_quietly():
    cmd = " ".join([sys.executable, "-m", "edt_exudyn"])
    for args in ("cases", "keys", "show OPE1", "--help"):
        p = subprocess.run(f"{cmd} {args} | head -1", shell=True, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0
        assert p.stdout.count("\n") == 1 and p.stdout.strip()
        assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr, p.stderr
    # a reader gone before the first write, every time (`head` may still be reading at the end)
    for args in (["cases"], ["keys"], ["show", "OPE1"]):
        read, write = os.pipe()
        os.close(read)
        try:
            p = subprocess.run([*EXE, *args], stdout=write, stderr=subprocess.PIPE, text=True, timeout=300)
        finally:
            os.close(write)
        assert p.returncode == 141 and p.stderr == "", (args, p.returncode, p.stderr)   # as a SIGPIPE ends it


def _show(capsys, *args):
    assert cli.main(["show", *args]) == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("name", list(shipped_cases()))
def test_show_reads_back_to_the_same_values(capsys, tmp_path, name):
    text = _show(capsys, name)
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    assert load_case(f).values == load_case(name).values
    # defaults included: every key with a value is in the printed TOML
    doc = tomllib.loads(text)
    for section, keys in load_case(name).values.items():
        assert {k for k, v in keys.items() if v is not None} == set(doc[section])


@pytest.mark.parametrize("sets", [
    ["orbit.perigee_altitude_km=400", "orbit.apogee_altitude_km=1200.5", "orbit.ta_deg=123.456"],
    ["orbit.semi_major_axis_km=7000.123456789", "orbit.eccentricity=0.01"],
    ["simulation.rtol=1.2345678901234567e-9", "case.description=\"a \\\"quoted\\\" \\\\ line\\ttab\""],
])
def test_show_with_set_reads_back_to_the_same_values(capsys, tmp_path, sets):
    args = [a for s in sets for a in ("--set", s)]
    f = tmp_path / "c.toml"
    f.write_text(_show(capsys, "OPE1", *args))
    assert load_case(f).values == load_case("OPE1", sets).values


def _run(tmp_path, out, *args):
    assert cli.main(["run", *args, "-o", str(tmp_path / out)]) == 0
    return tmp_path / out


@pytest.mark.parametrize("name, sets", [
    ("OPE1", ["simulation.duration_days=0.01", "orbit.inclination_deg=51.6"]),
    ("EM1-tape", ["simulation.duration_days=0.002", "simulation.output_step_s=30"]),
])
def test_run_of_show_gives_identical_rows(capsys, tmp_path, name, sets):
    args = [a for s in sets for a in ("--set", s)]
    f = tmp_path / "shown.toml"
    f.write_text(_show(capsys, name, *args))
    direct = _run(tmp_path, "direct", name, *args) / name / "timeseries.csv"
    again = _run(tmp_path, "again", str(f)) / "shown" / "timeseries.csv"
    assert len(direct.read_text().splitlines()) > 2
    assert again.read_bytes() == direct.read_bytes()
    if name == "OPE1":
        # the stop-altitude check's starting altitude is the altitude of the run's first row
        row0 = read_timeseries(direct)["alt_m"][0]
        assert start_altitude_m(load_case(name, sets).values["orbit"]) == pytest.approx(row0, abs=1e-6)


def _keys(capsys, *args):
    code = cli.main(["keys", *args])
    return code, capsys.readouterr()


def test_keys_lists_every_schema_key_with_unit_default_range_and_help(capsys):
    code, out = _keys(capsys)
    assert code == 0
    rows = {line.split()[0]: line for line in out.out.splitlines()[1:] if line.strip()}
    assert set(rows) == {f"{s}.{k}" for s, keys in SCHEMA.items() for k in keys}
    for section, keys in SCHEMA.items():
        for key, spec in keys.items():
            line = rows[f"{section}.{key}"]
            if spec.help:
                assert line.endswith(spec.help)
            if spec.check is not None:
                assert isinstance(spec.check, Check) and spec.check.description in line
            if spec.default is not None:
                # the default column is the TOML of the default
                shown = line[len(f"{section}.{key}"):].split("  ")
                assert any(_toml_value(c.strip()) == spec.default for c in shown if c.strip())
            factor = si_name(key)[1]
            if factor != 1.0:   # the case units that si_name converts are named in the unit column
                assert unit_of(key) in line.split()[1] and unit_of(key) in {"km", "deg", "days", "deg/s"}


def _toml_value(text):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return object()


def test_keys_of_one_section_and_an_unknown_one(capsys):
    code, out = _keys(capsys, "orbit")
    assert code == 0
    listed = [line.split()[0] for line in out.out.splitlines()[1:] if line.strip()]
    assert listed == [f"orbit.{k}" for k in SCHEMA["orbit"]]
    code, out = _keys(capsys, "no_such_section")
    assert code == 2 and out.out == ""
    assert len(out.err.strip().splitlines()) == 1 and "no_such_section" in out.err


def test_a_stop_altitude_at_or_above_the_start_is_refused():
    p = _cli("run", "PER1", "--set", "simulation.stop_altitude_km=700", "-o", os.devnull)
    assert p.returncode == 2 and p.stdout == ""
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "simulation.stop_altitude_km" in p.stderr and "Traceback" not in p.stderr
    start_km = start_altitude_m(load_case("PER1").values["orbit"]) / 1e3
    with pytest.raises(edt_exudyn.CaseError, match="simulation.stop_altitude_km"):
        load_case("PER1", {"simulation.stop_altitude_km": start_km})
    load_case("PER1", {"simulation.stop_altitude_km": start_km - 1e-3})     # just below the start: a run


def test_vary_errors_name_vary_and_the_reason(capsys, tmp_path):
    # the example, through the command line
    p = _cli("sweep", "PER1", "--vary", "orbit.inclination_deg=0:90", "-o", str(tmp_path))
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "--vary" in p.stderr and "--set" not in p.stderr and "START:STOP:STEP" in p.stderr
    for spec, reason in (("orbit.inclination_deg=0:200:50", "<= 180"),
                         ("orbit.inclination_deg=a,b", "must be float"),
                         ("perturbations.gravity_degree=2:6:1.5", "integers"),
                         ("orbit.no_such_key=1,2", "unknown key")):
        assert cli.main(["sweep", "PER1", "--vary", spec, "-o", str(tmp_path)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: --vary: ") and reason in err and len(err.strip().splitlines()) == 1, err
    assert not any(tmp_path.iterdir())      # refused before any run


@pytest.mark.parametrize("argv, key", [(["bench", "--only", "nosuchsection"], "--only"),
                                       (["bench", "--repeat", "0"], "--repeat"),
                                       (["bench", "--against", "no-such-revision"], "--against"),
                                       (["campaign", "--quick", "--jobs", "0"], "--jobs")])
def test_bad_arguments_are_refused_before_any_work(argv, key, capsys, tmp_path):
    import time as _time
    from edt_exudyn.apps import cli as _cli
    t0 = _time.perf_counter()
    assert _cli.main(argv + (["-o", str(tmp_path / "c")] if argv[0] == "campaign" else [])) == 2
    assert _time.perf_counter() - t0 < 5.0          # refused up front, not after runs
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1


def test_bench_start_up_runs_twice_and_writes_only_into_its_own_temporary_directory(tmp_path):
    # Reference: the contract (issue 27 item 7): bench's runs go into a temporary directory of its
    # own, so a second bench finds no finished run in its way, and no directory is left behind.
    import os
    env = dict(os.environ, TMPDIR=str(tmp_path))
    for _ in range(2):
        res = subprocess.run([sys.executable, "-m", "edt_exudyn", "bench", "--quick", "--only", "start-up",
                              "--repeat", "1"], capture_output=True, text=True, timeout=600, env=env)
        assert res.returncode == 0, res.stderr[-2000:]
        assert "second `edt-exudyn run`" in res.stdout
    assert not [p for p in tmp_path.iterdir() if p.is_dir()]


# slow: its two child processes load the kernels anew (~75 s of a cold CI run; `make test-all`)
@pytest.mark.slow
def test_bench_against_its_own_tree_times_both_sides_alike(monkeypatch):
    # Reference: an A/B of the package against itself runs the same physics on both sides (the same
    # simulated span to the last digit) and at the same speed to within the machine's noise.
    from pathlib import Path

    import edt_exudyn
    from edt_exudyn.apps import bench_ab
    monkeypatch.setattr(bench_ab, "WORKLOADS", (("OPE9, 0.5 days", "OPE9", {"simulation.duration_days": 0.5}),))
    rows = bench_ab.bench_against(str(Path(edt_exudyn.__file__).parent.parent), rounds=1)
    assert len(rows) == 2 and rows[-1][1] == "1"
    for label, figure in rows[:1]:
        span_a, span_b = (float(x.split(" over ")[1].split()[0].rstrip(")")) for x in label.split(" (B: "))
        assert span_a == span_b > 0.0, label
        ratio = float(figure.split()[3])
        assert 0.3 < ratio < 3.0, (label, figure)           # wide: two processes on a loaded machine


def test_an_old_libration_suppression_case_is_told_what_to_write(tmp_path):
    # electric.control = "libration_suppression" became the libration control's own keys (issue 22)
    case = tmp_path / "old-control.toml"
    case.write_text((Path(edt_exudyn.__file__).parent.parent / "cases" / "PER1.toml").read_text()
                    .replace('[electric]', '[electric]\ncontrol = "libration_suppression"\nlibration_limit_deg = 20.0', 1)
                    .replace('[tether]', '[tether]\nattitude = "rigid_bar"', 1))
    p = _cli("run", str(case), "-o", str(tmp_path / "out"))
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "old-control.toml" in p.stderr and "electric.control" in p.stderr and "Traceback" not in p.stderr
    assert "electric.libration_limit_deg" in p.stderr and "energy_rate_smooth" in p.stderr
