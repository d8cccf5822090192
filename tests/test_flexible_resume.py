"""A flexible run resumed from a checkpoint written after a slack episode (RK44, then back on
generalized-alpha) equals the uninterrupted run: a long deorbit with many slack episodes keeps
its checkpoints (flexible_driver.FlexibleStepper._sampled). Reference: the uninterrupted run's
own rows, the resumed run being a second, independent integration from the checkpoint's state."""
import numpy as np

from edt_exudyn.engine import flexible_driver
from edt_exudyn.engine.case import load_case
from edt_exudyn.engine.context import build_context
from edt_exudyn.engine.flexible_driver import run_flexible
from edt_exudyn.engine.simulation import initial_state

# tests/test_flexible_slack.py's chain: slack within minutes, a snap near 1208 s, back on
# generalized-alpha near 2400 s at 8 s rows; 3600 s of it
SNAP = ["tether.attitude=lumped_mass", "tether.elements=4", "tether.libration_inplane_deg=70",
        "tether.end_mass_kg=150", "perturbations.lorentz=false", f"simulation.duration_days={3600.0 / 86400.0!r}",
        "simulation.output_step_s=8"]


def _named(y):
    """The centre of mass's state rows (the orbit's y: position, velocity) as columns."""
    y = np.array(y)
    return {"cm_" + "xyz"[i] + "_m": y[:, i] for i in range(3)}


def _rows(chunks):
    t = np.concatenate([t for t, _ in chunks])
    return t, {k: np.concatenate([c[k] for _, c in chunks]) for k in chunks[0][1]}


def test_a_run_resumed_after_its_slack_episode_equals_the_uninterrupted_one(monkeypatch):
    monkeypatch.setattr(flexible_driver.FlexibleStepper, "flush_wall_s", 0.0)
    case = load_case("EM1-tape", SNAP)
    chunks, states = [], []

    def checkpoint(state_of, now):
        states.append(state_of())
    full = run_flexible(build_context(case), initial_state(case),
                        on_rows=lambda t, y, cols: chunks.append((np.array(t), dict(_named(y), **cols))),
                        checkpoint=checkpoint)
    assert full.success
    t_full, ref = _rows(chunks)
    (to_rk44, back), times = full.solver_switches[:2], np.array([s["t"] for s in states])
    assert (to_rk44["to"], back["to"]) == ("rk44", "generalized_alpha") and back["time_s"] < t_full[-1] - 400.0
    # checkpoints before the episode and again after it, none while the chain was on RK44
    assert np.any(times <= to_rk44["time_s"]) and np.any(times > back["time_s"])
    assert not np.any((times > to_rk44["time_s"]) & (times <= back["time_s"]))
    after = [s for s in states if s["t"] > back["time_s"]][0]
    assert after["t"] < t_full[-2]
    more = []
    rest = run_flexible(build_context(case), initial_state(case), resume=after,
                        on_rows=lambda t, y, cols: more.append((np.array(t), dict(_named(y), **cols))))
    assert rest.success
    t_rest, got = _rows(more)
    at = np.searchsorted(t_full, t_rest)
    np.testing.assert_allclose(t_full[at], t_rest, rtol=1e-12)
    for name in ("cm_x_m", "cm_y_m", "cm_z_m", "tension_max_N", "libration_inplane_deg", "slack_fraction"):
        np.testing.assert_allclose(got[name], ref[name][at], rtol=1e-9, atol=1e-12, err_msg=name)
