"""Case loading and validation: every bad input names the file, the key and the reason;
the CLI turns it into exit code 2 without a traceback."""
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import edt_exudyn as edt
from edt_exudyn import constants as C
from edt_exudyn.engine.case import SCHEMA, load_case, shipped_cases
from edt_exudyn.errors import CaseError

REQUIRED = ("orbit.inclination_deg", "orbit.eccentricity", "orbit.altitude_km",
            "simulation.duration_days", "simulation.output_step_s")


def write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_contract_keys_exist():
    for dotted in REQUIRED:
        section, key = dotted.split(".")
        assert key in SCHEMA[section]


@pytest.mark.parametrize("k", range(1, 11))
def test_ope_cases_follow_table_a1(k):
    # Reference: the paper's Table A.1 (e, i, perturbation) with H0 = 600 km, 5 days
    table = {1: (0.005, 0, "kepler"), 2: (0.005, 90, "kepler"), 3: (0, 0, "j2"), 4: (0, 75, "j2"),
             5: (0, 90, "j2"), 6: (0, 98, "j2"), 7: (0.005, 0, "j2"), 8: (0.005, 90, "j2"),
             9: (0, 75, "harmonics"), 10: (0.005, 98, "harmonics")}
    case = load_case(f"OPE{k}")
    e, i, g = table[k]
    assert case["orbit.eccentricity"] == e and case["orbit.inclination_deg"] == i
    assert case["perturbations.gravity"] == g
    assert case["orbit.altitude_km"] == 600.0 and case["simulation.duration_days"] == 5.0
    assert case.orbit.semi_major_axis_m == pytest.approx(C.R_EARTH_M + 600e3)
    assert case.epoch_jd == pytest.approx(2451544.5)
    if g == "harmonics":
        assert (case["perturbations.gravity_degree"], case["perturbations.gravity_order"]) == (4, 4)


def test_every_shipped_case_loads():
    cases = shipped_cases()
    assert {f"OPE{k}" for k in range(1, 11)} <= set(cases)
    for path in cases.values():
        assert load_case(path)["case.description"]


def test_overrides_and_orbit_alternatives():
    case = load_case("OPE9", ["orbit.inclination_deg=60", "simulation.duration_days=0.5"])
    assert case["orbit.inclination_deg"] == 60.0 and case["simulation.duration_days"] == 0.5
    case = load_case("OPE9", {"orbit.perigee_altitude_km": 500.0, "orbit.apogee_altitude_km": 700.0})
    a, e = case.orbit.semi_major_axis_m, case.orbit.eccentricity
    assert a * (1 - e) == pytest.approx(C.R_EARTH_M + 500e3) and a * (1 + e) == pytest.approx(C.R_EARTH_M + 700e3)
    case = load_case("OPE9", {"orbit.semi_major_axis_km": 7000.0})
    assert case.orbit.semi_major_axis_m == 7.0e6


@pytest.mark.parametrize("body, key, reason", [
    ("[orbit]\naltitude_km = 600.0\nbogus = 1\n", "orbit.bogus", "unknown key"),
    ("[nonsense]\nx = 1\n", "nonsense", "unknown section"),
    ("[orbit]\naltitude_km = 600.0\neccentricity = 1.5\n", "orbit.eccentricity", "must be < 1"),
    ("[orbit]\naltitude_km = 600.0\neccentricity = 1.0\n", "orbit.eccentricity", "must be < 1"),
    ("[orbit]\naltitude_km = 'high'\n", "orbit.altitude_km", "must be float"),
    ("[orbit]\naltitude_km = 600.0\n[simulation]\nduration_days = -1.0\n", "simulation.duration_days", "must be > 0"),
    ("[orbit]\naltitude_km = 600.0\n[tether]\nlength_m = -5.0\n", "tether.length_m", "must be > 0"),
    ("[orbit]\naltitude_km = 100.0\neccentricity = 0.1\n", "orbit.altitude_km", "perigee is below"),
    ("[orbit]\naltitude_km = 600.0\n[satellite]\nmodel = 'no_such_model'\n", "satellite.model", "does not exist"),
    ("[orbit]\naltitude_km = 600.0\nsemi_major_axis_km = 7000.0\n", "orbit", "exactly one"),
    ("[orbit]\naltitude_km = 600.0\n[simulation]\nintegrator = 'euler'\n", "simulation.integrator", "must be one of"),
])
def test_bad_input_names_file_key_and_reason(tmp_path, body, key, reason):
    p = write(tmp_path, body)
    with pytest.raises(CaseError, match=reason) as err:
        load_case(p)
    assert err.value.key == key
    assert str(p) in str(err.value)


def test_bad_override_and_unknown_case():
    with pytest.raises(CaseError, match=r"orbit\.no_such_key: unknown key"):
        load_case("OPE9", ["orbit.no_such_key=1"])
    with pytest.raises(CaseError, match="unknown case name"):
        load_case("no-such-case")
    with pytest.raises(CaseError, match="must be > 0"):
        load_case("OPE9", ["simulation.output_step_s=0"])


def test_model_file_fills_section_and_case_overrides(tmp_path):
    (tmp_path / "sat.toml").write_text("[satellite]\nmass_kg = 800.0\nballistic_coefficient_kg_m2 = 60.0\n")
    p = write(tmp_path, "[orbit]\naltitude_km = 600.0\n[satellite]\nmodel = 'sat'\nmass_kg = 900.0\n")
    case = load_case(p)
    assert case["satellite.mass_kg"] == 900.0 and case["satellite.ballistic_coefficient_kg_m2"] == 60.0


def cli(*args):
    return subprocess.run([sys.executable, "-m", "edt_exudyn", *args], capture_output=True, text=True, timeout=300)


def test_cli_bad_input_exits_2_without_traceback(tmp_path):
    for args in (["run", "no-such-case"], ["run", "OPE9", "--set", "orbit.eccentricity=2"],
                 ["run", str(write(tmp_path, "[orbit]\naltitude_km = -7000.0\n"))]):
        p = cli(*args, "-o", str(tmp_path))
        assert p.returncode == 2, p.stderr
        assert "Traceback" not in p.stderr and p.stderr.startswith("error: ")


def test_cli_run_writes_outputs_and_cases_lists(tmp_path):
    p = cli("run", "OPE9", "-o", str(tmp_path), "--set", "simulation.duration_days=0.01")
    assert p.returncode == 0, p.stderr
    ts = edt.outputs.read_timeseries(tmp_path / "OPE9" / "timeseries.csv")
    assert ts["t_s"][-1] == pytest.approx(864.0)
    import json
    s = json.loads((tmp_path / "OPE9" / "summary.json").read_text())
    assert s["stop_reason"].startswith("duration") and s["inputs"]["orbit"]["inclination_deg"] == 75.0
    assert s["versions"]["numpy"]
    p = cli("cases")
    assert p.returncode == 0 and all(f"OPE{k} " in p.stdout for k in range(1, 11))


def test_ctrl_c_writes_what_was_computed(tmp_path):
    # SIGINT in the middle of a long run: exit 130, a message, and the rows computed so far
    import signal
    import time as _time
    # compile (or load) the kernels first, so that the signal lands inside the integration
    edt.run_case("OPE9", {"simulation.duration_days": 0.01, "environment.enabled": False})
    p = subprocess.Popen([sys.executable, "-m", "edt_exudyn", "run", "OPE9", "-o", str(tmp_path), "--set",
                          "simulation.duration_days=3000", "--set", "simulation.output_step_s=600",
                          "--set", "environment.enabled=false"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    summary = tmp_path / "OPE9" / "summary.json"
    _time.sleep(5.0)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=600)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    import json
    s = json.loads(summary.read_text())
    assert s["stop_reason"].startswith("interrupted")
    ts = edt.outputs.read_timeseries(tmp_path / "OPE9" / "timeseries.csv")
    assert 0 < ts["t_s"][-1] < 3000 * 86400
    assert np.all(np.isfinite(ts["x_m"]))


def test_space_weather_file_errors_exit_2(tmp_path):
    # a missing file, and a file that does not cover the run, each name the key and the reason
    p = cli("run", "OPE9", "-o", str(tmp_path), "--set", "simulation.duration_days=0.01",
            "--set", f"environment.space_weather_file='{tmp_path / 'none.csv'}'")
    assert p.returncode == 2 and "environment.space_weather_file" in p.stderr and "Traceback" not in p.stderr
    from edt_exudyn.physics.space_weather import SAMPLE_FILE
    p = cli("run", "OPE9", "-o", str(tmp_path), "--set", "simulation.duration_days=0.01",
            "--set", "case.epoch='2010-06-01T00:00:00Z'", "--set", f"environment.space_weather_file='{SAMPLE_FILE}'")
    assert p.returncode == 2 and "environment.space_weather_file" in p.stderr and "cover" in p.stderr


@pytest.mark.parametrize("overrides", [5, {5: 1}, {"simulation.duration_days": 10**400}, 3.5, None,
                                       ["orbit.inclination_deg=5", 7]])
def test_every_bad_override_through_the_api_is_a_case_error(overrides):
    with pytest.raises(CaseError):
        load_case("OPE1", overrides)


@pytest.mark.parametrize("epoch", ["0001-01-01T00:00:00+05:00", "9999-12-31T23:59:59-05:00"])
def test_an_epoch_beyond_datetime_in_utc_is_a_case_error(epoch):
    with pytest.raises(CaseError, match="case.epoch"):
        load_case("OPE1", {"case.epoch": epoch})


@pytest.mark.parametrize("key, value, reason", [
    ("electric.sk_target_km", 6000.0, "must be >"),                       # a target inside the Earth
    ("satellite.tether_attachment_m", [1e9, 0.0, 0.0], "half the tether length"),
    ("tether.end_attachment_m", [0.0, 0.0, float("inf")], "finite numbers"),
    ("satellite.inertia_kg_m2", [100.0, float("nan"), 100.0], "finite numbers"),
])
def test_targets_without_physical_sense_are_refused(key, value, reason):
    # Reference: geometry (issue 27 item 2): a semi-major axis below the Earth's radius 6378 km is
    # inside the Earth; an attachment arm of 1e9 m is no body (it ended in an exudyn error at inf)
    from edt_exudyn.engine.case import load_case
    with pytest.raises(CaseError, match=reason) as err:
        load_case("EM1-tape", {key: value})
    assert key in str(err.value)
