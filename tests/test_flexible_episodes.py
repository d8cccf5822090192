"""Slack episodes and checkpoints (issue 23 items 3-4, issue 22 item 2): a checkpoint written while the
chain is on the slack solver holds the last generalized-alpha row (here one after a switch back, with the
episodes so far); a run resumed from it meets the same slack step, retakes it on RK44 from the same grid
point and repeats the uninterrupted run's rows (reference: that uninterrupted run, same case, same
process), its summary listing every switch."""
import numpy as np
import pytest

from edt_exudyn.engine.case import load_case
from edt_exudyn.engine.context import build_context
from edt_exudyn.engine.flexible_driver import FlexibleStepper, run_flexible
from edt_exudyn.engine.simulation import initial_state

# tests/test_flexible_slack.py's 4-element chain started at 70 deg, slack from ~220 s, rows every 20 s:
# RK44 from 200 s, back to generalized-alpha at 1840 s, slack again at the step to 1880 s (retaken from
# the row at 1860 s), back at 2060 s (the span ends at 2080 s)
SNAP_20 = {"tether.attitude": "lumped_mass", "tether.elements": 4, "tether.libration_inplane_deg": 70.0,
           "tether.end_mass_kg": 150.0, "perturbations.lorentz": False,
           "simulation.duration_days": 2080.0 / 86400.0, "simulation.output_step_s": 20.0}


def _case():
    return load_case("EM1-tape", [f"{k}={v!r}" if isinstance(v, str) else f"{k}={str(v).lower()}"
                                  for k, v in SNAP_20.items()])


def _streamed(case, resume=None, checkpoint=None):
    rows = []
    traj = run_flexible(build_context(case), initial_state(case), resume=resume, checkpoint=checkpoint,
                        on_rows=lambda t, y, cols: rows.append((np.asarray(t), np.asarray(y), cols)))
    t = np.concatenate([r[0] for r in rows])
    return traj, t, np.concatenate([r[1] for r in rows]), np.concatenate([r[2]["tension_max_N"] for r in rows])


def test_a_checkpoint_taken_during_a_slack_episode_resumes_to_the_same_rows(monkeypatch):
    monkeypatch.setattr(FlexibleStepper, "flush_wall_s", 0.0)       # rows and checkpoints at every chunk
    case = _case()
    saved = []

    def checkpoint(state_fn, now):
        state = state_fn()
        # the checkpoint of the RK44 episode after the first switch back: the generalized-alpha row before it
        if "switches_json" in state and state["switches_json"].item().count('"to"') >= 2 and not saved:
            saved.append(dict(state))
    full, t_full, y_full, tension_full = _streamed(case, checkpoint=checkpoint)
    assert full.status >= 0, full.message
    switches = full.solver_switches
    assert [w["to"] for w in switches[:3]] == ["rk44", "generalized_alpha", "rk44"], switches
    assert saved, "no checkpoint after the first switch back"
    t_checkpoint = float(saved[0]["t"])
    assert switches[1]["time_s"] < t_checkpoint <= switches[2]["time_s"]     # on generalized-alpha, before the episode
    resumed, t_res, y_res, tension_res = _streamed(_case(), resume=saved[0])
    assert resumed.status >= 0, resumed.message
    # the resumed run lists the episodes before the checkpoint and repeats the later ones
    assert [(w["time_s"], w["to"]) for w in resumed.solver_switches] == [(w["time_s"], w["to"]) for w in switches]
    first = int(np.searchsorted(t_full, t_res[0]))
    np.testing.assert_array_equal(t_full[first:], t_res)
    # the same steps from the same state: equal within round-off carried through the slack dynamics
    np.testing.assert_allclose(y_res[:, :3], y_full[first:, :3], rtol=0.0, atol=1e-4)
    np.testing.assert_allclose(tension_res, tension_full[first:], rtol=1e-3, atol=1e-6)
