"""The typed case (issue 21 item 6): the sections are annotated classes generated from
``case.SCHEMA``, the annotations tell the truth about the values, and mypy passes on the
package while seeing the sections' types."""
import dataclasses
import subprocess
import sys
import tomllib
import types
import typing
from pathlib import Path

import pytest

import edt_exudyn as edt
from edt_exudyn.engine import case_codegen, case_sections
from edt_exudyn.engine.case import SCHEMA, si_name

ROOT = Path(edt.__file__).parent.parent

# the engine and the public API: mypy's errors there are never ignored
ENGINE = ("edt_exudyn", "edt_exudyn.engine.case", "edt_exudyn.engine.case_sections", "edt_exudyn.engine.context",
          "edt_exudyn.engine.simulation", "edt_exudyn.engine.propagator", "edt_exudyn.engine.status", "edt_exudyn.engine.attitude",
          "edt_exudyn.engine.forces", "edt_exudyn.physics.current_laws", "edt_exudyn.engine.recorder", "edt_exudyn.physics.environment")


def test_case_sections_are_the_schemas_text():
    # Reference: the generator run on SCHEMA now; the committed file must be its output
    assert case_codegen.SECTIONS_FILE.read_text() == case_codegen.sections_source(), \
        "case_sections.py is stale: run python -m edt_exudyn.engine.case_codegen"
    for section, keys in SCHEMA.items():
        names = {f.name for f in dataclasses.fields(case_sections.SECTION_TYPES[section])}
        assert {si_name(k)[0] for k in keys} <= names, section


def _holds(value, hint) -> bool:
    """``value`` is of the annotated type ``hint`` (the few forms the generator writes)."""
    if isinstance(hint, types.UnionType):
        return any(_holds(value, h) for h in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if typing.get_origin(hint) is tuple:
        return isinstance(value, tuple) and all(isinstance(v, typing.get_args(hint)[0]) for v in value)
    if hint is float:
        return isinstance(value, float)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, hint)


@pytest.mark.parametrize("name", ["PER1", "OPE9", "EM1-tape", "SK-600km"])
def test_section_values_are_of_their_annotated_types(name):
    # Reference: the annotations mypy reads, checked against the values a loaded case holds
    # (an orbit given by perigee and apogee leaves altitude_m None, which the annotation allows)
    for overrides in ({}, {"orbit.perigee_altitude_km": 500.0, "orbit.apogee_altitude_km": 700.0}):
        case = edt.load_case(name, overrides)
        for section in SCHEMA:
            obj = getattr(case, section)
            hints = typing.get_type_hints(type(obj))
            assert set(hints) == {f.name for f in dataclasses.fields(obj)}
            for field, hint in hints.items():
                assert _holds(getattr(obj, field), hint), (name, section, field, getattr(obj, field), hint)


def test_mypy_passes_on_the_package_and_sees_the_case_types(tmp_path):
    pytest.importorskip("mypy", reason="mypy is in the [test] extra: pip install -e '.[test]'")
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    ignored = {m for o in config.get("overrides", []) if o.get("ignore_errors") for m in o["module"]}
    assert not ignored & set(ENGINE), "the engine's type errors may not be ignored"
    # a probe that misuses the sections: mypy must name each misuse, which it can only do if it
    # sees the sections' attributes and their types
    probe = tmp_path / "probe.py"
    probe.write_text("import edt_exudyn as edt\n"
                     "case = edt.load_case('PER1')\n"
                     "i: str = case.orbit.inclination_rad\n"
                     "d: int = case.simulation.duration_s\n"
                     "x = case.orbit.inclination_deg\n"
                     "ok: float = case.tether.length_m + case.orbit.semi_major_axis_m\n")
    out = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"),
                          "edt_exudyn", str(probe)], cwd=ROOT, capture_output=True, text=True)
    lines = [line for line in out.stdout.splitlines() if ": error:" in line]
    # (by file name: mypy's cache may replay a probe of the same text under an earlier run's path)
    package_errors = [line for line in lines if not line.split(":", 1)[0].endswith("probe.py")]
    assert not package_errors, "\n".join(package_errors)
    probe_errors = [line.split(":", 2)[1] + ":" + line.split("error:", 1)[1] for line in lines if line not in package_errors]
    assert len(probe_errors) == 3, out.stdout + out.stderr
    assert probe_errors[0].startswith("3:") and 'expression has type "float", variable has type "str"' in probe_errors[0]
    assert probe_errors[1].startswith("4:") and 'expression has type "float", variable has type "int"' in probe_errors[1]
    assert probe_errors[2].startswith("5:") and '"OrbitSection" has no attribute "inclination_deg"' in probe_errors[2]
