"""Refactoring guard (issue 21's constraint: behaviour stays bit-identical while the engine is
rebuilt): every output column of every shipped case over a short span, of every attitude model
and of every integrator, hashed and compared with the hashes the starting commit produced.

This is not a physics test (those check against independent references elsewhere): it says
that a change meant to move code moved no bit. A change that means to alter results
regenerates the file in its own commit, saying why:

    python -m tests.test_bit_identical --write       # writes tests/data/output_hashes.json

The hashes hold on one machine's CPU (numba compiles for the host); the file records which,
and the test fails, rather than skips, elsewhere.
"""
import hashlib
import json
import platform
import sys
from pathlib import Path

import numpy as np
import pytest

HASH_FILE = Path(__file__).parent / "data" / "output_hashes.json"
SPAN = {"simulation.duration_days": 600.0 / 86400.0, "simulation.output_step_s": 60.0}
FLEX_SPAN = {"simulation.duration_days": 60.0 / 86400.0, "simulation.output_step_s": 20.0, "tether.elements": 4}


def runs() -> dict:
    """{run id: (case, overrides)}: the shipped cases at their own settings, then each attitude
    model and each integrator on a tether case."""
    from edt_exudyn.engine.case import shipped_cases
    out = {}
    for name in shipped_cases():
        span = FLEX_SPAN if "flexible" in name else SPAN
        out[name] = (name, dict(span))
    # every attitude model with DOP853 and every integrator with the rigid bar (the loops'
    # code is one source per integrator; the full product would compile 12 loops, ~35 s each)
    pairs = [(a, "dop853") for a in ("alv", "spinning")] + [("rigid_bar", i) for i in ("dop853", "rk4", "rk45", "radau")]
    for attitude, integrator in pairs:
        out[f"EM1-tape/{attitude}/{integrator}"] = (
            "EM1-tape", dict(SPAN, **{"tether.attitude": attitude, "simulation.integrator": integrator,
                                      "simulation.step_s": 10.0}))
    for attitude in ("lumped_mass", "ancf"):
        out[f"EM1-tape/{attitude}"] = ("EM1-tape", dict(FLEX_SPAN, **{"tether.attitude": attitude}))
    return out


def column_hashes(case, overrides) -> dict:
    from edt_exudyn.engine.simulation import run_case
    result = run_case(case, overrides)
    out = {k: hashlib.sha256(np.ascontiguousarray(v, dtype=np.float64).tobytes()).hexdigest()[:20]
           for k, v in sorted(result.columns.items())}
    out["_status"] = result.summary["status_code"]   # the code (summary "status" is its word since schema 2)
    return out


def _recorded():
    # no skip: a missing file or another machine's hashes is a failure to look at, not a pass
    assert HASH_FILE.exists(), f"{HASH_FILE} is missing (python -m tests.test_bit_identical --write)"
    data = json.loads(HASH_FILE.read_text())
    assert data["machine"] == platform.machine(), (f"hashes recorded on {data['machine']}, this is "
                                                   f"{platform.machine()}: regenerate them at the starting commit")
    return data["runs"]


# In `make test` (the 15-minute budget) every shipped case and one run of each model family; these
# three also run whenever the file is named (`pytest tests/test_bit_identical.py`, as an engineer
# does before merging a refactor) and in `make test-all`: the spinning tether's DOP853 loop and the
# bar's RK45 loop are compiled for them alone (~20-30 s each), the ANCF run is exudyn's (~35 s)
SLOW_RUNS = {"EM1-tape/spinning/dop853", "EM1-tape/rigid_bar/rk45", "EM1-tape/ancf"}


def _params():
    return [pytest.param(r, marks=pytest.mark.slow) if r in SLOW_RUNS else r for r in sorted(runs())]


@pytest.mark.parametrize("run_id", _params())
def test_outputs_bit_identical_to_the_starting_commit(run_id):
    recorded = _recorded()
    assert run_id in recorded, f"{run_id}: no recorded hashes (a new run: regenerate the file in its own commit)"
    case, overrides = runs()[run_id]
    got = column_hashes(case, overrides)
    changed = sorted(k for k in set(got) | set(recorded[run_id]) if got.get(k) != recorded[run_id].get(k))
    assert not changed, f"{run_id}: columns changed: {', '.join(changed)}"


if __name__ == "__main__" and "--write" in sys.argv:
    import subprocess
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    data = {"commit": commit, "machine": platform.machine(),
            "runs": {run_id: column_hashes(*spec) for run_id, spec in runs().items()}}
    HASH_FILE.parent.mkdir(exist_ok=True)
    HASH_FILE.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {HASH_FILE}: {len(data['runs'])} runs at {commit}")
