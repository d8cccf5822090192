"""outputs.py: the time-series writers (csv, parquet) and the one reader."""
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from edt_exudyn.engine import outputs


def _columns(n=2000, seed=0):
    rng = np.random.default_rng(seed)
    cols = {"t_s": np.arange(n) * 60.0,
            "x_m": rng.standard_normal(n) * 7e6,
            "rho_kg_m3": np.exp(rng.uniform(-35.0, -25.0, n)),
            "e": rng.uniform(0.0, 1e-3, n) * 10.0 ** rng.integers(-12, 0, n)}
    cols["x_m"][:6] = [np.nan, np.inf, -np.inf, -0.0, 5e-324, 1.7976931348623157e308]
    return cols


def _assert_same(a, b):
    assert list(a) == list(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])          # bit for bit (NaN equal to NaN)
        assert np.array_equal(np.signbit(a[k]), np.signbit(b[k]))


def test_csv_round_trips_every_float_exactly(tmp_path):
    # Reference: the float64 values themselves; full precision means every value reads back
    # to the same bits, including NaN, infinities, -0, subnormals and the largest double.
    cols = _columns()
    path = outputs.write_timeseries(tmp_path / "timeseries.csv", cols)
    _assert_same(outputs.read_timeseries(path), cols)
    # and numpy, reading the file on its own, agrees (a plain CSV with one header row)
    with open(path) as fh:
        assert fh.readline().strip() == "t_s,x_m,rho_kg_m3,e"
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 2], cols["rho_kg_m3"])


def test_parquet_reads_back_equal_to_csv(tmp_path):
    # Reference: the CSV time series of the same columns.
    cols = _columns(seed=1)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    outputs.write_timeseries(tmp_path / "a" / "timeseries.csv", cols)
    outputs.write_timeseries(tmp_path / "b" / "timeseries.parquet", cols)
    _assert_same(outputs.read_timeseries(tmp_path / "b"), outputs.read_timeseries(tmp_path / "a"))
    # a run directory holds one time series: writing the other format replaces it
    outputs.write_timeseries(tmp_path / "a" / "timeseries.parquet", cols)
    assert not (tmp_path / "a" / "timeseries.csv").exists()


def test_streaming_writers_append_chunks(tmp_path):
    # Reference: the concatenated chunks.
    cols = _columns(3000, seed=2)
    chunks = [{k: v[i:i + 700] for k, v in cols.items()} for i in range(0, 3000, 700)]
    for fmt in outputs.WRITERS:
        path = tmp_path / outputs.timeseries_name(fmt)
        with outputs.WRITERS[fmt](path) as writer:
            for c in chunks:
                writer.append(c)
        assert writer.n_rows == 3000
        _assert_same(outputs.read_timeseries(path), cols)
    with pytest.raises(ValueError, match="columns changed"):
        with outputs.CsvWriter(tmp_path / "x.csv") as writer:
            writer.append({"t_s": [0.0]})
            writer.append({"t_s": [1.0], "x_m": [2.0]})


def test_killed_csv_writer_leaves_the_rows_so_far(tmp_path):
    # Reference: a process killed (os._exit, no close, no flush at exit) after two appends
    # leaves a file that reads back as exactly those rows.
    path = tmp_path / "timeseries.csv"
    script = textwrap.dedent(f"""
        import os
        import numpy as np
        from edt_exudyn.engine.outputs import CsvWriter
        w = CsvWriter({str(path)!r})
        w.append({{"t_s": np.array([0.0, 60.0]), "a_m": np.array([7e6, 7e6 - 1.0 / 3.0])}})
        w.append({{"t_s": np.array([120.0]), "a_m": np.array([6.9e6])}})
        os._exit(9)
    """)
    assert subprocess.run([sys.executable, "-c", script]).returncode == 9
    ts = outputs.read_timeseries(path)
    np.testing.assert_array_equal(ts["t_s"], [0.0, 60.0, 120.0])
    np.testing.assert_array_equal(ts["a_m"], [7e6, 7e6 - 1.0 / 3.0, 6.9e6])


def test_reader_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no timeseries.csv or timeseries.parquet"):
        outputs.read_timeseries(tmp_path)
    with pytest.raises(ValueError, match="not a time-series file"):
        outputs.write_timeseries(tmp_path / "data.txt", {"t_s": [0.0]})


def test_killed_parquet_writer_resumes_from_its_synced_rows(tmp_path):
    # Reference: the rows appended before the last sync() (a checkpoint). A process killed
    # (os._exit) with a segment still open leaves closed segments holding exactly those rows;
    # resume() hands them back and the continued writer's file equals the uninterrupted data.
    path = tmp_path / "timeseries.parquet"
    cols = _columns(900, seed=3)
    chunks = [{k: v[i:i + 300] for k, v in cols.items()} for i in range(0, 900, 300)]
    np.savez(tmp_path / "chunks.npz", **{f"{i}:{k}": v for i, c in enumerate(chunks) for k, v in c.items()})
    script = textwrap.dedent(f"""
        import os
        import numpy as np
        from edt_exudyn.engine.outputs import ParquetWriter
        z = np.load({str(tmp_path / "chunks.npz")!r})
        chunk = lambda i: {{k.split(":")[1]: z[k] for k in z.files if k.startswith(f"{{i}}:")}}
        w = ParquetWriter({str(path)!r})
        w.append(chunk(0)); w.sync(); w.append(chunk(1)); w.sync()
        w.append(chunk(2))       # open, unsynced: lost with the kill
        os._exit(9)
    """)
    assert subprocess.run([sys.executable, "-c", script]).returncode == 9
    assert not path.exists() and len(outputs.ParquetWriter.run_files(path)) == 1 + 3   # 2 closed segments, 1 torn
    prior = outputs.ParquetWriter.resume(path, 600)
    _assert_same(prior, {k: v[:600] for k, v in cols.items()})
    with outputs.ParquetWriter(path, list(prior), append=True) as writer:
        writer.append(chunks[2])
    _assert_same(outputs.read_timeseries(path), cols)
    assert outputs.ParquetWriter.run_files(path) == (path,)      # the segments were joined and removed


WRITE_LIMIT_CASE = """description = "write errors: a Kepler orbit with harmonics, no environment"
[orbit]
altitude_km = 700.0
[perturbations]
gravity = "harmonics"
gravity_degree = 4
gravity_order = 4
[simulation]
duration_days = 30.0
output_step_s = 60.0
"""


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_write_error_ends_the_run_with_one_line_exit_1_and_whole_rows(tmp_path, fmt):
    # Reference: the contract (issue 27 item 6). A per-file size limit (RLIMIT_FSIZE, SIGXFSZ
    # ignored so that write() fails with EFBIG) set after the kernels are compiled makes the time
    # series fail mid-run; the CLI prints one error line naming the file, exits 1, and what is on
    # disk reads back as whole rows (CSV: all rows before the failed write, a multiple of 60 s).
    case = tmp_path / "limit.toml"
    case.write_text(WRITE_LIMIT_CASE + f'output_format = "{fmt}"\ncheckpoint_every_s = 0.0\n')
    script = textwrap.dedent(f"""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        from edt_exudyn.apps import cli
        from edt_exudyn.engine.case import load_case
        from edt_exudyn.engine.compilation import compile_for_run
        compile_for_run(load_case({str(case)!r}))
        resource.setrlimit(resource.RLIMIT_FSIZE, (150_000, resource.RLIM_INFINITY))
        sys.exit(cli.main(["run", {str(case)!r}, "-o", {str(tmp_path / "out")!r}]))
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert res.returncode == 1, res.stderr[-2000:]
    assert "Traceback" not in res.stderr and lines[-1].startswith("error: cannot write ")
    assert "too large" in lines[-1].lower()
    d = tmp_path / "out" / "limit"
    if fmt == "csv":
        ts = outputs.read_timeseries(d / "timeseries.csv")
        assert ts["t_s"].size > 100 and (d / "timeseries.csv").stat().st_size <= 150_000
        np.testing.assert_array_equal(ts["t_s"], 60.0 * np.arange(ts["t_s"].size))
    else:
        # nothing synced (no checkpoint): no segment holds a readable footer, and no CSV was written
        assert not (d / "timeseries.csv").exists()
