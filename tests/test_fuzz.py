"""A fuzzed input space: generated case files and overrides, valid ones with extreme values
and broken ones (wrong types, unknown keys, non-finite numbers, bad TOML, bad UTF-8).

The property: every input either loads (and then, for the runnable subset, the run completes
with finite outputs or stops with a named reason) or is refused with a CaseError naming the
file, the key and the reason, the exception the CLI turns into exit 2. Any other exception is
a bug. Default profile: 600 generated cases validated through ``load_case`` and 40 tiny runs
(a few simulated minutes, Kepler or J2 gravity); ``EDT_FUZZ_PROFILE=slow`` multiplies both.
"""
import json
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import edt_exudyn as edt
from edt_exudyn.engine.case import SCHEMA, shipped_cases
from edt_exudyn.errors import CaseError

# default: 20 generated runs (~1 s each: the 15-minute budget); EDT_FUZZ_PROFILE=slow for 400
PROFILES = {"default": (600, 20), "slow": (5000, 400)}
N_VALIDATE, N_RUN = PROFILES[os.environ.get("EDT_FUZZ_PROFILE", "default")]
COMMON = dict(deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                     HealthCheck.data_too_large])

EXTREME_FLOATS = [0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e-9, 1.0, -1.0, 1e9, -1e9, 1e300, -1e300,
                  math.inf, -math.inf, math.nan, 90.0, 180.0, 360.0, 6378.136303, -6378.136303]
NAMES = ["kepler", "j2", "harmonics", "dop853", "rk4", "rk45", "radau", "igrf", "dipole", "alv", "lumped_mass",
         "ancf", "rigid_bar", "spinning", "tape", "round", "up", "down", "passive", "active", "standard", "csv",
         "", "nonsense", "2000-01-01T00:00:00Z", "1800-01-01T00:00:00Z", "not a date"]
MODEL_NAMES = ["satellite_500kg", "tether_tape_2km", "tether_round_2km", "hardware_em1", "missing_model", "../x"]

text = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12)
floats = st.one_of(st.sampled_from(EXTREME_FLOATS), st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-1e4, 1e4))
ints = st.one_of(st.integers(-5, 500), st.sampled_from([-(2**63), 2**63 - 1, 0, 1, 120, 121, 400, 401]))
scalars = st.one_of(floats, ints, st.booleans(), st.sampled_from(NAMES), text)


def value_for(spec, key):
    """Mostly a value of the key's type, sometimes any scalar or a list."""
    if key == "model":
        typed = st.sampled_from(MODEL_NAMES)
    elif spec.type is float:
        typed = floats
    elif spec.type is int:
        typed = ints
    elif spec.type is bool:
        typed = st.booleans()
    elif spec.type is list:
        typed = st.lists(floats, max_size=9)
    else:
        typed = st.one_of(st.sampled_from(NAMES), text)
    return st.one_of(typed, typed, typed, scalars, st.lists(scalars, max_size=3))


def _passes(spec, v):
    # the key's own type and range check (case.py), nothing more
    if spec.type is float and isinstance(v, int) and not isinstance(v, bool):
        v = float(v)
    if spec.type is list or not isinstance(v, spec.type) or (spec.type is int and isinstance(v, bool)):
        return False
    if spec.type is float and not math.isfinite(v):
        return False
    return spec.check is None or spec.check(v) is None


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")


@st.composite
def case_files(draw):
    """(TOML bytes, overrides): sections with a random subset of their keys, an orbit size most of
    the time, sometimes unknown keys and sections, sometimes broken bytes."""
    sections = {}
    # half the cases hold only values that pass each key's own range check (extremes included), so
    # that the cross-key checks and the loaded case are exercised, not only the per-key refusals
    in_range = draw(st.booleans())
    for section, keys in SCHEMA.items():
        if not draw(st.booleans()):
            continue
        names = draw(st.lists(st.sampled_from(sorted(keys)), max_size=5, unique=True))
        kv = {}
        for k in names:
            v = draw(value_for(keys[k], k))
            if in_range and not _passes(keys[k], v):
                continue
            kv[k] = v
        sections[section] = kv
    if in_range or draw(st.sampled_from([True] * 4 + [False])):
        sections.setdefault("orbit", {})["altitude_km"] = draw(st.floats(100, 40000) if in_range else floats)
    if not in_range and draw(st.sampled_from([False] * 9 + [True])):
        sections.setdefault(draw(st.sampled_from(["orbit", "bogus"])), {})[draw(text) or "x"] = draw(scalars)
    lines = []
    for section, kv in sections.items():
        lines.append(f"[{section}]")
        lines += [f"{json.dumps(k, ensure_ascii=False)} = {toml_value(v)}" for k, v in kv.items()]
    data = "\n".join(lines).encode("utf-8")
    breakage = "none" if in_range else draw(st.sampled_from(["none"] * 5 + ["truncate", "garbage", "latin1"]))
    if breakage == "truncate":
        data = data[:draw(st.integers(0, len(data)))]
    elif breakage == "garbage":
        data = draw(st.binary(max_size=40)) + data
    elif breakage == "latin1":
        data = data + b'\ndescription = "\xe9"\n'
    overrides = []
    for _ in range(draw(st.integers(0, 3))):
        section = draw(st.sampled_from(sorted(SCHEMA)))
        key = draw(st.sampled_from(sorted(SCHEMA[section])))
        kind = draw(st.sampled_from(["string", "pair", "pair"] + ([] if in_range else ["raw"])))
        value = draw(value_for(SCHEMA[section][key], key))
        if in_range and not _passes(SCHEMA[section][key], value):
            continue
        if kind == "string":
            overrides.append(f"{section}.{key}={toml_value(value)}")
        elif kind == "pair":
            overrides.append((f"{section}.{key}", value))
        else:
            overrides.append(draw(st.sampled_from([f"{section}{key}", "=", f"{section}.{key}=", f"nosuch.{key}=1"])))
    return data, overrides


def _load(tmp_path, data, overrides):
    path = tmp_path / "fuzz.toml"
    path.write_bytes(data)
    try:
        return edt.load_case(path, overrides)
    except CaseError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg and exc.reason, msg          # one line with a reason
        return None


@settings(max_examples=N_VALIDATE, **COMMON)
@given(case=case_files())
def test_generated_cases_load_or_are_refused(tmp_path_factory, case):
    loaded = _load(tmp_path_factory.mktemp("f"), *case)
    if loaded is not None:
        sim = loaded.simulation
        assert sim.duration_s > 0 and math.isfinite(sim.duration_s) and math.isfinite(loaded.orbit.semi_major_axis_m)


@settings(max_examples=max(N_VALIDATE // 4, 50), **COMMON)
@given(name=st.sampled_from(sorted(shipped_cases())), overrides=case_files().map(lambda c: c[1]))
def test_shipped_cases_with_generated_overrides(name, overrides):
    try:
        edt.load_case(name, overrides)
    except CaseError as exc:
        assert "\n" not in str(exc) and exc.reason


RUNNABLE = {
    "orbit.altitude_km": st.one_of(st.floats(0.001, 2e5), st.sampled_from([0.001, 1.0, 90.0, 300.0, 35786.0])),
    "orbit.eccentricity": st.one_of(st.floats(0.0, 0.999), st.sampled_from([0.0, 0.9, 0.99])),
    "orbit.inclination_deg": st.one_of(st.floats(0.0, 180.0), st.floats(-10.0, 190.0)),
    "orbit.ta_deg": st.floats(-1e4, 1e4),
    "perturbations.gravity": st.sampled_from(["kepler", "j2"]),
    "simulation.integrator": st.sampled_from(["dop853", "rk4", "rk45", "radau"]),
    "simulation.rtol": st.one_of(st.floats(1e-14, 1e-2), st.sampled_from([1e-14, 1e-2, 1e-15, 1.0])),
    "simulation.atol": st.one_of(st.floats(1e-12, 1e6), st.sampled_from([1e-300, 1e300])),
    "simulation.step_s": st.one_of(st.floats(1e-2, 1e5), st.sampled_from([0.0, -1.0])),
    "simulation.duration_days": st.one_of(st.floats(1e-6, 600.0 / 86400.0), st.floats(1e-6, 600.0 / 86400.0),
                                          st.floats(1e-6, 600.0 / 86400.0), st.sampled_from([0.0, -1.0])),
    "simulation.output_step_s": st.one_of(st.floats(0.5, 600.0), st.sampled_from([1e-3, 600.0])),
    "simulation.stop_altitude_km": st.one_of(st.floats(-10.0, 1e4), st.just(0.0)),
    "satellite.mass_kg": st.one_of(st.floats(1e-6, 1e9), st.floats(1e-6, 1e9), st.just(0.0)),
}


@settings(max_examples=N_RUN, **COMMON)
@given(values=st.fixed_dictionaries({}, optional=RUNNABLE))
def test_tiny_generated_runs_finish_or_stop_with_a_reason(values):
    base = {"environment.enabled": False, "simulation.duration_days": 300.0 / 86400.0,
            "simulation.output_step_s": 60.0, "perturbations.gravity": "kepler"}
    base.update(values)
    try:
        case = edt.load_case("OPE1", base)
        res = edt.run_case(case)
    except CaseError as exc:
        assert "\n" not in str(exc) and exc.reason
        return
    s = res.summary
    assert isinstance(s["stop_reason"], str) and s["stop_reason"]
    cols = np.column_stack([np.asarray(v, dtype=float) for v in res.columns.values()])
    if s["success"]:
        assert np.all(np.isfinite(cols)), s["stop_reason"]
        assert s["stop_reason"].startswith(("duration", "altitude"))
    else:
        assert s["stop_reason"].startswith(("impact", "error")), s["stop_reason"]
        # the rows kept are the last good states
        assert np.all(np.isfinite(cols[:, :7]))


# ---- the CLI's --set and --vary texts, and every file reader (issue 27 item 11) -----------------
# default: a few hundred examples (seconds); EDT_FUZZ_PROFILE=slow: over a thousand each
N_TEXT, N_FILE = {"default": (150, 25), "slow": (1500, 250)}[os.environ.get("EDT_FUZZ_PROFILE", "default")]
KEYS = [f"{s}.{k}" for s in SCHEMA for k in SCHEMA[s]]
value_texts = st.one_of(st.sampled_from(["0", "0.0", "-0.0", "1e300", "1e-300", "inf", "nan", "-1", "true", "'x'",
                                         '"2024-01-01T00:00:00Z"', "2024-01-01T00:00:00Z", "[1, 2]", "[]", "{}",
                                         "'hardware_em4'", "tether_round_2km", "1:2:3", "0:90:5", "5:1:1",
                                         "0:1:0", "a,b", "1,1.0", ",", ""]),
                        scalars.map(repr), text)
key_texts = st.one_of(st.sampled_from(KEYS), st.sampled_from(["", "orbit", ".x", "orbit.", "a.b.c", "Orbit.Inc"]),
                      text)


def _one_line_case_error(call):
    try:
        return call()
    except CaseError as exc:
        assert str(exc) and "\n" not in str(exc) and exc.reason, str(exc)
        return None


@settings(max_examples=N_TEXT, **COMMON)
@given(key=key_texts, value=value_texts, sep=st.sampled_from(["=", " = ", "==", ""]))
def test_cli_set_texts_load_or_are_refused(key, value, sep):
    """A --set text as the shell hands it: parsed and loaded onto a shipped case, or one CaseError."""
    from edt_exudyn.engine.case import load_case
    _one_line_case_error(lambda: load_case("OPE1", [f"{key}{sep}{value}"]))


@settings(max_examples=N_TEXT, **COMMON)
@given(key=key_texts, values=st.lists(value_texts, min_size=1, max_size=4),
       joiner=st.sampled_from([",", ":", ", "]))
def test_cli_vary_texts_parse_or_are_refused(key, values, joiner):
    """A --vary text: (key, canonical values of the key's type, no label twice) or one CaseError."""
    from edt_exudyn.apps.sweep import _label, _schema_key, parse_vary
    parsed = _one_line_case_error(lambda: parse_vary(f"{key}={joiner.join(values)}"))
    if parsed is not None:
        name, vals = parsed
        entry = _schema_key(name)
        labels = [_label(v) for v in vals]
        assert vals and len(set(labels)) == len(labels)
        assert all(isinstance(v, entry.type) for v in vals), (name, vals)


def _sample_files(d):
    """One good file of each kind a reader takes back, made by the package's own writers."""
    from edt_exudyn.apps.campaign import FORMAT_VERSION
    from edt_exudyn.engine.outputs import write_summary, write_timeseries
    d.mkdir(parents=True, exist_ok=True)
    write_timeseries(d / "timeseries.csv", {"t_s": np.array([0.0, 60.0, 120.0]), "a_m": np.array([7e6, 7e6, 7e6])})
    write_summary(d / "summary.json", {"case": "OPE1", "inputs": edt.load_case("OPE1").to_dict(), "status": "ok"})
    (d / "sweep.json").write_text(json.dumps({"case_file_sha256": "ab", "set": [], "vary": ["orbit.inclination_deg"]}))
    (d / "sweep.csv").write_text("orbit.inclination_deg,status,deorbit_days,stop_reason,simulated_days,final_alt_m,"
                                 "wall_time_s,message,tumbled,libration_max_deg,status_code\n"
                                 "10.0,ok,,duration,0.02,590000.0,1.5,,,,0\n20.0,failed,,error,,,0.1,boom,,,\n")
    (d / "campaign.json").write_text(json.dumps({"format": FORMAT_VERSION, "mode": "quick", "checks": [],
                                                 "cases": {"OPE1": {"metrics": {"a_rate": 1.0, "b": None}}}}))
    (d / "OPE1.out").write_text("# MET_(days)  Alt_J2_(km)\n0.0 600.0\n0.5 599.0\n1.0 598.0\n")
    return d


def _readers():
    from edt_exudyn.engine import outputs
    from edt_exudyn.apps.campaign import load_campaign
    from edt_exudyn.engine.dataframes import read_sweep
    from edt_exudyn.apps.tempest import read_table
    return {"timeseries.csv": outputs.read_timeseries, "summary.json": outputs.read_summary,
            "sweep.json": outputs.read_sweep_record, "sweep.csv": lambda p: read_sweep(p.parent),
            "campaign.json": load_campaign, "OPE1.out": read_table}


edits = st.one_of(st.tuples(st.just("cut"), st.floats(0.0, 1.0)),
                  st.tuples(st.just("flip"), st.floats(0.0, 1.0), st.integers(0, 255)),
                  st.tuples(st.just("insert"), st.floats(0.0, 1.0), st.sampled_from([b",", b"\n", b"nan", b"abc", b'"',
                                                                                    b"\x00", b"\xff", b"{", b"1e999"])))


def _edited(data: bytes, edit) -> bytes:
    at = int(edit[1] * len(data))
    if edit[0] == "cut":
        return data[:at]
    if edit[0] == "flip":
        return data[:at] + bytes([edit[2]]) + data[at + 1:]
    return data[:at] + edit[2] + data[at:]


@pytest.mark.parametrize("name", ["timeseries.csv", "summary.json", "sweep.json", "sweep.csv", "campaign.json",
                                  "OPE1.out"])
def test_every_reader_reads_or_refuses_an_edited_file(name, tmp_path_factory):
    """Each reader given its good file with byte edits (cut, changed, inserted): it reads it or
    raises one CaseError naming the file, never another exception, and never changes the file."""
    good = _sample_files(tmp_path_factory.mktemp("good"))
    reader = _readers()[name]
    assert reader(good / name) is not None             # the unedited file reads
    work = _sample_files(tmp_path_factory.mktemp("work"))

    @settings(max_examples=N_FILE, **COMMON)
    @given(edit_list=st.lists(edits, min_size=1, max_size=3))
    def check(edit_list):
        data = (good / name).read_bytes()
        for edit in edit_list:
            data = _edited(data, edit)
        (work / name).write_bytes(data)
        try:
            reader(work / name)
        except CaseError as exc:
            assert "\n" not in str(exc) and exc.reason and name in str(exc), str(exc)
        assert (work / name).read_bytes() == data

    check()
