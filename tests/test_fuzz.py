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

PROFILES = {"default": (600, 40), "slow": (5000, 400)}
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
