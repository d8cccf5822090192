"""Issue 23, guard 5: an explicit flexible solver given a step beyond its stability limit is
refused with the stable step named (it ended in a NaN LinAlgError), and the stable step it
would take runs."""
import subprocess
import sys

import numpy as np
import pytest

from edt_exudyn.errors import CaseError
from edt_exudyn.engine.simulation import run_case

SHORT = {"tether.attitude": "lumped_mass", "tether.elements": 4, "simulation.flex_solver": "rk44",
         "simulation.duration_days": 2.0 / 86400.0, "simulation.output_step_s": 1.0,
         "perturbations.lorentz": False}


@pytest.mark.parametrize("attitude, elements", [("lumped_mass", 4), ("lumped_mass", 20), ("ancf", 10)])
def test_rk44_at_the_implicit_step_is_refused_naming_the_stable_step(attitude, elements):
    """At every element count and both discretisations, at the default damping; the named step
    is the one the solver takes by default, which runs (test_the_stable_step_runs)."""
    sets = dict(SHORT, **{"tether.attitude": attitude, "tether.elements": elements, "simulation.flex_step_s": 0.5})
    with pytest.raises(CaseError, match=r"simulation\.flex_step_s.*stable step of the explicit solver 'rk44'"):
        run_case("EM1-tape", sets)


def test_the_refusal_is_one_line_and_exit_code_2(tmp_path):
    out = subprocess.run([sys.executable, "-m", "edt_exudyn", "run", "EM1-tape", "-o", str(tmp_path),
                          *[f"--set={k}={v!r}" if isinstance(v, str) else f"--set={k}={str(v).lower()}"
                            for k, v in dict(SHORT, **{"simulation.flex_step_s": 0.5}).items()]],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 2, out.stderr[-2000:]
    assert "Traceback" not in out.stderr
    assert [line for line in out.stderr.splitlines() if line.startswith("error:")][0].count("flex_step_s") >= 1


def test_the_stable_step_runs():
    """Reference: the run at the solver's own stable step (flex_step_s = 0) stays finite."""
    res = run_case("EM1-tape", SHORT)
    assert res.summary["success"], res.summary["stop_reason"]
    assert all(np.all(np.isfinite(v)) for v in res.columns.values())
