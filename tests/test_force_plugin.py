"""A force term is one module (issue 21): registered from its own file with the public API
(forces.register, then the documented ``python -m edt_exudyn.engine.dispatch``), it acts on every
attitude model, point mass and flexible tether alike, and no other file of the package changes.

Reference (independent of the code): the orbital energy rate of a perturbing acceleration A
along the velocity, d(-mu / 2a)/dt = v . A, so da/dt = 2 a^2 |v| A / mu, which on a circular
orbit is Gauss's da/dt = 2 A / n (n the mean motion). Every load point of the flexible tether
gets its mass times A along its own velocity: the total force is M A along the centre of
mass's velocity to (n d / v)^2 ~ 1e-8 for a point d from it, so the centre of mass's
semi-major axis follows the same law. The flexible runs take the difference of a run with the
term and one without, which removes the osculating a's gravity-gradient ripple of an extended
body (the same in both runs).
"""
import filecmp
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import edt_exudyn as edt
from edt_exudyn import constants as C
from edt_exudyn.engine import forces
from edt_exudyn.errors import CaseError

PACKAGE = Path(edt.__file__).parent
GENERATED = Path("physics") / "kernels" / "_generated_terms.py"
ALONG_TRACK_M_S2 = 1e-4

PLUGIN = f'''"""A dummy force term in one module: a uniform acceleration along the inertial velocity."""
import math

import numpy as np

from edt_exudyn.engine.forces import PER_MASS, ForceTerm, register
from edt_exudyn.physics.kernels.jit import njit

ALONG_TRACK_M_S2 = {ALONG_TRACK_M_S2!r}


@njit
def accel_along_track(t_s, r, v, ctx, blocks):
    k = ALONG_TRACK_M_S2 / math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return np.array([k * v[0], k * v[1], k * v[2]])


register("along_track", ForceTerm(accel_along_track, "uniform acceleration along the velocity", flexible=PER_MASS))
'''

REGISTER = '''import sys
import edt_exudyn_dummy_term                      # registers the term (forces.register)
import edt_exudyn
from edt_exudyn.engine import dispatch
assert edt_exudyn.__file__.startswith(sys.argv[1]), edt_exudyn.__file__
print([str(p) for p in dispatch.write()])
'''

RUN = '''import json
import sys
import edt_exudyn
from edt_exudyn.engine.forces import FORCES
from edt_exudyn.physics.kernels.status import STATUS_DONE
from edt_exudyn.engine.simulation import run_case
assert edt_exudyn.__file__.startswith(sys.argv[1]) and "along_track" in FORCES, (edt_exudyn.__file__, list(FORCES))
out = {}
for attitude, span in json.loads(sys.argv[2]).items():
    base = {"tether.attitude": attitude, "perturbations.gravity": "kepler", "perturbations.lorentz": False,
            "environment.enabled": False, "orbit.eccentricity": 0.0, "simulation.duration_days": span / 86400.0,
            "simulation.output_step_s": 20.0, "tether.elements": 4}
    r = run_case("EM1-tape", base)
    assert r.summary["status_code"] == STATUS_DONE, (attitude, r.summary["status"], r.summary["stop_reason"])
    a = r.columns["a_m"]
    out[attitude] = {"t_s": float(r.columns["t_s"][-1]), "da_m": float(a[-1] - a[0]), "a0_m": float(a[0])}
print(json.dumps(out))
'''

# simulated span (s) per attitude model: the flexible ones are the slow ones
SPANS = {"alv": 600.0, "rigid_bar": 600.0, "lumped_mass": 120.0, "ancf": 120.0}


def _python(tree: Path, script: str, *args) -> str:
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run([sys.executable, "-c", script, str(tree), *args], capture_output=True, text=True, env=env,
                          cwd=tree, timeout=1500)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout.strip().splitlines()[-1]


def _plugin_tree() -> Path:
    """A copy of the package beside the dummy term's module, at a stable place under the kernel
    cache (numba's cache is per source path: a second test run reuses the first one's machine code)."""
    root = Path(os.environ.get("EDT_EXUDYN_CACHE", Path.home() / ".cache" / "edt_exudyn")) / "force-plugin-tree"
    shutil.rmtree(root / "edt_exudyn" / GENERATED.parent / "__pycache__", ignore_errors=True)
    shutil.copytree(PACKAGE, root / "edt_exudyn", dirs_exist_ok=True, symlinks=True,
                    ignore=shutil.ignore_patterns("__pycache__"))
    plugin = root / "edt_exudyn_dummy_term.py"
    if not plugin.exists() or plugin.read_text() != PLUGIN:
        plugin.write_text(PLUGIN)
    return root


def _changed_files(tree: Path) -> list:
    """Package files (.py and data) of the copy that differ from the package's own."""
    changed = []
    for path in PACKAGE.rglob("*"):
        if path.is_file() and "__pycache__" not in path.parts:
            copy = tree / "edt_exudyn" / path.relative_to(PACKAGE)
            if not copy.exists() or not filecmp.cmp(path, copy, shallow=False):
                changed.append(str(path.relative_to(PACKAGE)))
    return changed


def test_a_force_term_from_one_module_acts_on_every_attitude_model():
    tree = _plugin_tree()
    original_time = os.stat(PACKAGE / GENERATED).st_mtime_ns
    _python(tree, REGISTER)
    # the regenerated dispatch keeps one stamp, so numba's cache of it holds across test runs
    os.utime(tree / "edt_exudyn" / GENERATED, ns=(original_time, original_time))
    assert _changed_files(tree) == [str(GENERATED)], "registering a term changed more than the generated dispatch"
    generated = (tree / "edt_exudyn" / GENERATED).read_text()
    assert "along_track" in generated and "flexible_loads" in generated

    with_term = json.loads(_python(tree, RUN, json.dumps(SPANS)))
    # Reference: the same runs without the term (the package as it is), for the flexible ripple
    without = json.loads(_python(PACKAGE.parent, RUN.replace(' and "along_track" in FORCES', ""),
                                 json.dumps(SPANS)))
    for attitude, run in with_term.items():
        n = math.sqrt(C.MU_EARTH_M3_S2 / run["a0_m"] ** 3)
        expected = 2.0 * ALONG_TRACK_M_S2 / n * run["t_s"]        # Gauss, circular orbit: da/dt = 2 A / n
        got = run["da_m"] - without[attitude]["da_m"]
        print(f"{attitude}: da {got:.6g} m with the term (less {without[attitude]['da_m']:.3g} m without), "
              f"Gauss {expected:.6g} m")
        assert got == pytest.approx(expected, rel=1e-3), (attitude, got, expected, without[attitude]["da_m"])


def test_a_point_mass_only_term_is_refused_on_the_flexible_tether(monkeypatch):
    monkeypatch.setattr(forces, "FORCES", dict(forces.FORCES))      # the registration ends with the test
    reason = "a force on the centre of mass with no distribution along the tether"
    forces.register("centre_only", forces.ForceTerm(forces.FORCES["gravity"].kernel, "a dummy term",
                                                    point_mass_only=reason))
    assert edt.load_case("EM1-tape", {"tether.attitude": "rigid_bar"}).tether.attitude == "rigid_bar"
    for attitude in ("lumped_mass", "ancf"):
        with pytest.raises(CaseError) as err:
            edt.load_case("EM1-tape", {"tether.attitude": attitude})
        text = str(err.value)
        assert "tether.attitude" in text and "'centre_only'" in text and reason in text, text
    # a term must say what it does on the flexible tether
    with pytest.raises(ValueError, match="point-mass only"):
        forces.register("silent", forces.ForceTerm(forces.FORCES["gravity"].kernel, "no flexible form"))
