"""Issue 23 item 3: a tension-only chain that goes slack on the default solver (generalized-alpha)
continues on the explicit solver from the first slack output sample (solve.TetherStepper's
switch), said in the log and in summary.json, and runs to its end.

Reference: the same case on the explicit solver (RK44 at its stable step, the chain's
tension-only law evaluated at every stage) from the start: an independent integration of the
whole span. Bounds from the issue: tension peaks within 20 %, slack fraction within 0.05,
centre of mass within 1 m.
"""
import numpy as np
import pytest

from edt_exudyn.engine import flexible_solver
from edt_exudyn.engine.case import load_case
from edt_exudyn.engine.flexible_driver import FlexibleStepper
from edt_exudyn.engine.simulation import run_case
from edt_exudyn.physics.kernels.status import STATUS_BROKEN
from edt_exudyn.physics.tether.model import tether_model
from edt_exudyn.physics.tether.relative_frame import RELATIVE_STEP_S

# a 4-element chain started at 70 deg in-plane libration, turning with the orbit: past
# 54.7 deg (3 cos^2 - 1 < 0) the gravity gradient cannot hold it taut, it goes slack within
# minutes (~215 s), swings down slack and snaps taut near the vertical (~1208 s: ~25 N against
# 0.03 N). A 150 kg end mass makes the snap last seconds (the end mass on the tether's axial
# stiffness: a period of 2 pi sqrt(m L / EA) ~ 20 s), so that 4 s rows sample its peak (with
# 15 kg the sampled peaks of both runs fall 20-30 % apart by where the rows fall). The end mass
# rebounds after the snap; on the reference the chain is taut at every row from 1928 to 2188 s,
# where the switched run goes back to generalized-alpha (5 axial periods of 10.9 s, 3 rows)
SPAN_S = 2300.0
SNAP = {"tether.attitude": "lumped_mass", "tether.elements": 4, "tether.libration_inplane_deg": 70.0,
        "tether.end_mass_kg": 150.0,
        "perturbations.lorentz": False, "simulation.duration_days": SPAN_S / 86400.0,
        "simulation.output_step_s": 4.0}


# the explicit reference in inertial coordinates (exudyn's own gravity, no centre-of-mass frame):
# independent of the default formulation, the frame (relative_frame.py), which the switched run uses
INERTIAL_RK44 = {"simulation.flex_solver": "rk44", "simulation.flex_frame": "inertial"}


@pytest.fixture(scope="module")
def runs():
    default = run_case("EM1-tape", SNAP)
    explicit = run_case("EM1-tape", dict(SNAP, **INERTIAL_RK44))
    return default, explicit


def test_the_slack_chain_switches_to_the_explicit_solver_and_says_so(runs):
    default, explicit = runs
    switch = default.summary["flex_solver_switch"]
    assert default.summary["success"], default.summary["stop_reason"]
    assert switch["from"] == "generalized_alpha" and switch["to"] == "rk44"
    assert 0.0 < switch["time_s"] < 600.0 and "slack" in switch["reason"]
    assert switch["step_s"] < 0.5
    assert explicit.summary["flex_solver_switch"] is None        # an explicit run has nothing to switch


def test_the_switch_is_in_the_log(capfd):
    res = run_case("EM1-tape", dict(SNAP, **{"simulation.duration_days": 400.0 / 86400.0,
                                             "simulation.output_step_s": 20.0}))
    switch = res.summary["flex_solver_switch"]
    err = capfd.readouterr().err
    assert f"at t = {switch['time_s']:.6g} s" in err and "continuing with rk44" in err


def test_slack_and_snap_follow_the_explicit_reference(runs):
    default, explicit = runs
    a, b = default.columns, explicit.columns
    assert a["t_s"].size == b["t_s"].size and a["t_s"][-1] == pytest.approx(SPAN_S)
    com = np.linalg.norm(np.c_[a["x_m"] - b["x_m"], a["y_m"] - b["y_m"], a["z_m"] - b["z_m"]], axis=1)
    assert com.max() < 1.0
    assert np.max(b["tension_max_N"]) > 100 * b["tension_max_N"][0]        # the reference does snap
    assert np.max(a["tension_max_N"]) == pytest.approx(np.max(b["tension_max_N"]), rel=0.2)
    assert abs(np.mean(a["slack_fraction"]) - np.mean(b["slack_fraction"])) < 0.05
    assert abs(np.mean(a["slack_fraction"] > 0) - np.mean(b["slack_fraction"] > 0)) < 0.05
    s, r = default.summary, explicit.summary
    assert s["slack_intervals"] >= 1 and s["snap_load_N"] == pytest.approx(r["snap_load_N"], rel=0.2)
    assert s["slack_time_s"] == pytest.approx(r["slack_time_s"], abs=0.05 * SPAN_S)


def test_the_chain_goes_back_to_generalized_alpha_once_taut_and_stays_on_the_reference(runs):
    """Issue 23: after the snap the chain is taut for a while and the run switches back from RK44
    to generalized-alpha (said in the log and in ``flex_solver_switches``), goes slack again and
    switches again; over the whole span it stays within the issue's bounds of RK44 from the start
    (checked above): here the generalized-alpha stretch itself."""
    default, explicit = runs
    switches = default.summary["flex_solver_switches"]
    assert [(w["from"], w["to"]) for w in switches[:2]] == [("generalized_alpha", "rk44"), ("rk44", "generalized_alpha")]
    back = switches[1]
    # the frame's default step (RELATIVE_STEP_S), shortened to the 4 s rows
    assert back["step_s"] == pytest.approx(min(RELATIVE_STEP_S, 4.0)) and "no slack element" in back["reason"]
    taut = flexible_solver.TAUT_AXIAL_PERIODS * flexible_solver.first_axial_period_s(
        tether_model(load_case("EM1-tape", SNAP)))
    a, b = default.columns, explicit.columns
    last_slack_row = a["t_s"][(a["t_s"] < back["time_s"]) & (a["slack_fraction"] > 0)][-1]
    assert back["time_s"] - last_slack_row >= taut      # the hold runs from the last slack step (later)
    assert 1800.0 < back["time_s"] < 2188.0     # the reference is taut at every row from 1928 to 2188 s
    # up to the reference's next slack (2188 s): the frame's run at 4 s steps goes slack again up to
    # 3 rows after it (measured 2200 s), the inertial 0.5 s run had gone 9 rows before (2152 s)
    end = min(switches[2]["time_s"] if len(switches) > 2 else SPAN_S, 2188.0)
    on_alpha = (a["t_s"] > back["time_s"]) & (a["t_s"] < end)
    assert np.count_nonzero(on_alpha) >= 10
    com = np.linalg.norm(np.c_[a["x_m"] - b["x_m"], a["y_m"] - b["y_m"], a["z_m"] - b["z_m"]], axis=1)
    assert com[on_alpha].max() < 1.0
    assert np.max(np.abs(a["libration_inplane_deg"] - b["libration_inplane_deg"])[on_alpha]) < 0.05
    assert np.all(a["slack_fraction"][on_alpha] == 0.0) and np.all(b["slack_fraction"][on_alpha] == 0.0)
    # the rebound leaves a few mN of axial ringing (its 10.9 s mode), which generalized-alpha
    # damps (measured at 0.5 s inertial: 4.2 against 7.9 mN at most): within 0.01 N, 0.04 % of the snap
    np.testing.assert_allclose(a["tension_max_N"][on_alpha], b["tension_max_N"][on_alpha], atol=0.01)
    assert explicit.summary["flex_solver_switches"] == []


def test_at_the_frames_20_s_steps_the_switches_and_the_snap_follow_the_explicit_reference(runs):
    """The default formulation at its own step: rows every 20 s, so generalized-alpha steps 20 s in
    the centre-of-mass frame (relative_frame.RELATIVE_STEP_S). It switches to RK44 at the first slack
    row, back to generalized-alpha at 20 s once taut (the reference is taut at every row from 1928 to
    2188 s), and stays within the issue's bounds of the inertial RK44 run from the start (its 4 s
    rows, read every fifth: the same times)."""
    sets = dict(SNAP, **{"simulation.output_step_s": 20.0})
    default = run_case("EM1-tape", sets)
    assert default.summary["success"], default.summary["stop_reason"]
    switches = default.summary["flex_solver_switches"]
    assert [(w["from"], w["to"]) for w in switches[:2]] == [("generalized_alpha", "rk44"), ("rk44", "generalized_alpha")]
    assert switches[0]["time_s"] < 600.0 and switches[0]["step_s"] < 0.5
    assert switches[1]["step_s"] == pytest.approx(RELATIVE_STEP_S) and 1800.0 < switches[1]["time_s"] < 2188.0
    a, b = default.columns, {k: v[::5] for k, v in runs[1].columns.items()}
    np.testing.assert_allclose(a["t_s"], b["t_s"], rtol=1e-12)
    com = np.linalg.norm(np.c_[a["x_m"] - b["x_m"], a["y_m"] - b["y_m"], a["z_m"] - b["z_m"]], axis=1)
    assert com.max() < 1.0
    # 20 s rows do not sample the snaps (seconds long: the 25 N snap at ~1208 s falls between them) nor the
    # rebound's phase: RK44 from the start in the frame, 1e-8 deg off the reference at 1200 s, has a largest
    # row tension of 5.83 N against the reference's 1.70 N at these rows (its 11.5 N rebound at 1532 s,
    # between them; docs/flexible-convergence.md, "Slack episodes"). So no spurious snap: no row above the
    # reference's largest tension at its 4 s rows (the snap) with the issue's 20 %
    assert np.max(a["tension_max_N"]) < 1.2 * np.max(runs[1].columns["tension_max_N"])
    # the slack fraction: equal to the reference's at every row up to 1500 s, where the rebound's chaos
    # begins. After it the 20 s rows sample the rebound's phase, and a difference of 1e-7 m at the start
    # of the episode (one Jacobian a step against full Newton before 200 s) moves the switch back by a
    # row and whether the 20 s implicit steps see the end mass's next bounce (the reference's slack at
    # 2188 s): over the whole span 0.043 (one Jacobian a step) and 0.071 (full Newton, the default) less
    # than the reference; RK44 from the start in the frame 0.004-0.034 less. So the whole span is asked
    # within 0.1 here; the issue's 0.05 holds on the 4 s rows of the test above (0.709 against 0.708).
    early = a["t_s"] < 1500.0
    np.testing.assert_array_equal(a["slack_fraction"][early], b["slack_fraction"][early])
    assert abs(np.mean(a["slack_fraction"]) - np.mean(b["slack_fraction"])) < 0.1
    # the rows on generalized-alpha after every switch back (the first stretch may be one grid step:
    # the end mass still bouncing, slack again within the hold, which doubles the next one)
    ends = [w["time_s"] for w in switches[2::2]] + [SPAN_S]
    on_alpha = np.zeros(a["t_s"].size, dtype=bool)
    for back, end in zip(switches[1::2], ends):
        on_alpha |= (a["t_s"] > back["time_s"]) & (a["t_s"] < end)
    assert np.count_nonzero(on_alpha) >= 3
    assert np.max(np.abs(a["libration_inplane_deg"] - b["libration_inplane_deg"])[on_alpha]) < 0.1


def test_a_per_sample_stop_after_slack_steps_is_retaken_explicitly(monkeypatch):
    """Item 2 of the brief: a stop from a per-sample check (here the breaking load, injected at the
    first row after the chain went slack between rows, ~216 s) is not a solver error, but after
    slack steps it is retaken from the last row on RK44 the same way: the run restarts at t = 0 and
    equals the explicit run from the start."""
    # the path after a stop at the row: the step-level stop (the last tests) would switch at the slack step first
    monkeypatch.setattr(flexible_solver.TetherStepper, "slack_step_stop", False)
    check, stopped = FlexibleStepper.check_breaking, []

    def breaking(self, sample):
        if sample.time_s == 300.0 and not stopped:
            stopped.append(sample.time_s)
            return STATUS_BROKEN, "injected break at 300 s"
        return check(self, sample)
    monkeypatch.setattr(FlexibleStepper, "check_breaking", breaking)
    sets = dict(SNAP, **{"simulation.duration_days": 300.0 / 86400.0, "simulation.output_step_s": 300.0})
    res = run_case("EM1-tape", sets)
    switch = res.summary["flex_solver_switch"]
    assert stopped == [300.0] and res.summary["success"], res.summary["stop_reason"]
    assert switch["time_s"] == 0.0 and "injected break at 300 s" in switch["reason"]
    monkeypatch.setattr(FlexibleStepper, "check_breaking", check)
    explicit = run_case("EM1-tape", dict(sets, **{"simulation.flex_solver": "rk44"}))
    for key in ("x_m", "y_m", "z_m", "tension_max_N", "libration_inplane_deg", "current_duty"):
        np.testing.assert_allclose(res.columns[key], explicit.columns[key], rtol=1e-9, atol=1e-9)


def test_a_genuine_break_after_the_switch_still_stops_as_broken():
    """The snap (24 N at ~1008 s over this span) above a breaking load of 5 N: the run has switched to RK44 at the
    first slack row, where the same check has no retake, so it stops as broken, naming the value."""
    res = run_case("EM1-tape", dict(SNAP, **{"tether.breaking_load_N": 5.0,
                                             "simulation.duration_days": 1300.0 / 86400.0}))
    assert res.summary["status_code"] == STATUS_BROKEN, res.summary["stop_reason"]
    assert res.summary["stop_reason"].startswith("broken") and "breaking load 5 N" in res.summary["stop_reason"]
    assert res.summary["flex_solver_switch"]["to"] == "rk44" and res.summary["flex_solver_switch"]["time_s"] < 300.0
    assert 900.0 < res.columns["t_s"][-1] < 1300.0 and res.columns["tension_max_N"][-1] > 5.0


def test_a_failure_after_slack_steps_takes_the_output_step_again_explicitly(monkeypatch):
    """The failure path: a generalized-alpha output step that went slack between two samples and
    then failed (the 1 kg end-mass case tore its tether between samples at an output step of
    420 s) is taken again on the explicit solver from the last sample. Injected here as a
    failure at the first sample after a slack step (at 300 s: the chain goes slack at ~220 s),
    so the run restarts at t = 0 and must equal the explicit run from the start."""
    # the path after a stop at the row: the step-level stop (the last tests) would switch at the slack step first
    monkeypatch.setattr(flexible_solver.TetherStepper, "slack_step_stop", False)
    check, failed = flexible_solver._check_physical, []

    def failing(t_s, positions, tension_N, model):
        if t_s == 300.0 and not failed:
            failed.append(t_s)
            raise flexible_solver.TetherUnphysicalError("injected failure at 300 s")
        check(t_s, positions, tension_N, model)
    monkeypatch.setattr(flexible_solver, "_check_physical", failing)
    sets = dict(SNAP, **{"simulation.duration_days": 300.0 / 86400.0, "simulation.output_step_s": 300.0})
    res = run_case("EM1-tape", sets)
    switch = res.summary["flex_solver_switch"]
    assert res.summary["success"], res.summary["stop_reason"]
    assert switch["time_s"] == 0.0 and "injected failure at 300 s" in switch["reason"]
    monkeypatch.setattr(flexible_solver, "_check_physical", check)
    explicit = run_case("EM1-tape", dict(sets, **{"simulation.flex_solver": "rk44"}))
    for key in ("x_m", "y_m", "z_m", "tension_max_N", "libration_inplane_deg"):
        np.testing.assert_allclose(res.columns[key], explicit.columns[key], rtol=1e-9, atol=1e-9)


ROWS_460 = dict(SNAP, **{"simulation.output_step_s": 460.0})


@pytest.fixture(scope="module")
def rows_460():
    return run_case("EM1-tape", ROWS_460)


def test_slack_between_the_rows_is_caught_at_its_first_step_and_retaken_on_rk44(runs, rows_460):
    """The frame at its 20 s steps with rows every 460 s: the chain goes slack at ~215 s, between the
    rows at 0 and 460 s. The output step is stopped at its first slack step and taken again on RK44
    from the grid point (the 20 s step) before it, where the reference is still taut and from which it goes
    slack within that step (its own 4 s rows: independent of the active set); the run ends normally, its centre of mass
    within 1 m of the inertial RK44 run from the start (its 4 s rows, read every 115th) and its row
    tensions to 1380 s within 20 % of that run's largest row tension (after it: below comment). Switched
    only at the first slack row (460 s), as before the step-level stop, the 245 s of slack on
    generalized-alpha gave 0.248 N at 1840 s."""
    res = rows_460
    assert res.summary["success"], res.summary["stop_reason"]
    switch = res.summary["flex_solver_switch"]
    assert switch["to"] == "rk44" and "between the rows" in switch["reason"]
    slack_s = float(switch["reason"].split("a slack element at t = ")[1].split(" s")[0])
    assert 180.0 < slack_s < 260.0
    assert switch["time_s"] == pytest.approx(slack_s - RELATIVE_STEP_S)        # the grid point before the slack step
    ref = runs[1].columns
    first_slack_s = ref["t_s"][ref["slack_fraction"] > 0][0]
    assert switch["time_s"] < first_slack_s <= slack_s
    a, b = res.columns, {k: v[::115] for k, v in runs[1].columns.items()}
    np.testing.assert_allclose(a["t_s"], b["t_s"], rtol=1e-12)
    com = np.linalg.norm(np.c_[a["x_m"] - b["x_m"], a["y_m"] - b["y_m"], a["z_m"] - b["z_m"]], axis=1)
    assert com.max() < 1.0
    # up to 1380 s (slack, swinging down, the snap at ~1208 s) row by row; at 1840 s the end mass bounces
    # slack and taut, 0 to 1.7 N within the reference's 4 s rows, and a row samples that phase: RK44 from
    # the start in the frame has 0.584 N there at its stable step and 0.036 N at 0.05 s, against the
    # reference's 0.026 N. So there, no spurious snap: below the reference's largest tension (its 4 s rows)
    before = a["t_s"] <= 1380.0
    assert np.max(np.abs(a["tension_max_N"] - b["tension_max_N"])[before]) < 0.2 * np.max(b["tension_max_N"])
    assert np.max(a["tension_max_N"]) < 1.2 * np.max(runs[1].columns["tension_max_N"])
    np.testing.assert_array_equal(a["slack_fraction"][1:4], b["slack_fraction"][1:4])      # slack at 460-1380 s


@pytest.mark.parametrize("rows_s", [4.0, 460.0])
def test_a_slack_episode_ends_within_its_hold_once_the_reference_is_taut_again(runs, rows_460, rows_s):
    """The switch back from RK44 is made at the first grid point (the implicit step: 4 s with 4 s rows,
    20 s with 460 s rows) once no RK44 step has started slack for the hold (5 axial periods, 54.5 s here,
    doubled for an episode that began within the last hold), not after 3 rows: independent of the run's
    own tensions, the reference's 4 s rows say when the chain is taut again (1928 s, to 2188 s). The run
    goes back to generalized-alpha while the reference is taut, within the hold, one grid step and 12 s
    of the reference's taut start (the rebound's phase: the switched runs are taut from 1936 s, 8 s late,
    plus one 4 s row of the reference). Before, with 460 s rows, the hold of 3 rows (1380 s) kept RK44 to
    the end of the span. Measured: back at 1996 s (4 s rows, hold 54.5 s) and 2060 s (460 s rows, 109 s)."""
    res = runs[0] if rows_s == 4.0 else rows_460
    grid_s = min(RELATIVE_STEP_S, rows_s)
    ref = runs[1].columns
    taut_from = ref["t_s"][(ref["t_s"] < 2188.0) & (ref["slack_fraction"] > 0)][-1] + 4.0
    assert taut_from == pytest.approx(1928.0)
    period = flexible_solver.first_axial_period_s(tether_model(load_case("EM1-tape", SNAP)))
    backs = [w for w in res.summary["flex_solver_switches"] if w["to"] == "generalized_alpha"
             and taut_from <= w["time_s"] < 2188.0]
    assert len(backs) == 1, res.summary["flex_solver_switches"]
    back = backs[0]
    assert back["hold_s"] >= flexible_solver.TAUT_AXIAL_PERIODS * period - 1e-9
    assert back["time_s"] <= taut_from + back["hold_s"] + grid_s + 12.0
    assert back["time_s"] / grid_s == pytest.approx(round(back["time_s"] / grid_s))       # at a grid point


@pytest.mark.slow
def test_the_issue_case_runs_to_its_end_against_the_explicit_reference():
    """Issue 23's case: EM1-tape, a 20-element chain, a 1 kg end mass, 0.05 days (main stopped at
    3660 s on a spurious 4e4 N). Measured inertially (generalized-alpha at 0.5 s): switched at 3600 s, COM
    within 0.36 m of RK44 from the start, snap 0.1545 against 0.1539 N, mean slack fraction 0.027 both
    (~4 min of wall). The reference is RK44 in inertial coordinates, independent of the formulation under
    test (RK44 in the frame follows it within 1 mm and 0.001 deg here). The default in the frame is the
    step rule's 3 s (physics/tether/step_rule.py: the light system's Lorentz torque turns it over): 0.066 m,
    0.156 against 0.154 N, slack 0.022 against 0.024; the old constant 20 s was 2.79 m off, its second-order
    error on that fast rotation (docs/exudyn-notes.md, "The frame's default step")."""
    sets = {"tether.attitude": "lumped_mass", "tether.elements": 20, "tether.end_mass_kg": 1.0,
            "simulation.duration_days": 0.05}
    default = run_case("EM1-tape", sets)
    assert default.summary["flex_step"]["source"].startswith("centre-of-mass frame rule")
    explicit = run_case("EM1-tape", dict(sets, **{"simulation.flex_solver": "rk44", "simulation.flex_frame": "inertial"}))
    assert default.summary["success"], default.summary["stop_reason"]
    assert default.summary["flex_solver_switch"]["to"] == "rk44"
    a, b = default.columns, explicit.columns
    com = np.linalg.norm(np.c_[a["x_m"] - b["x_m"], a["y_m"] - b["y_m"], a["z_m"] - b["z_m"]], axis=1)
    assert com.max() < 1.0
    assert np.max(a["tension_max_N"]) == pytest.approx(np.max(b["tension_max_N"]), rel=0.2)
    assert abs(np.mean(a["slack_fraction"]) - np.mean(b["slack_fraction"])) < 0.05


def test_a_shorter_step_asked_for_in_the_frame_still_switches_to_rk44_on_slack(runs):
    """A frame step below its 20 s cap (here 4 s, near what the 1 kg end-mass case needs for its fast
    rotation) keeps the slack solver: before, only steps up to the inertial 0.5 s did, so the run
    went on through the slack on generalized-alpha. Reference: inertial RK44 from the start (runs)."""
    _, explicit = runs
    shorter = run_case("EM1-tape", dict(SNAP, **{"simulation.flex_step_s": 4.0}))
    assert shorter.summary["success"], shorter.summary["stop_reason"]
    switch = shorter.summary["flex_solver_switch"]
    assert switch is not None and switch["from"] == "generalized_alpha" and switch["to"] == "rk44"
    a, b = shorter.columns, explicit.columns
    com = np.linalg.norm(np.c_[a["x_m"] - b["x_m"], a["y_m"] - b["y_m"], a["z_m"] - b["z_m"]], axis=1)
    assert com.max() < 1.0
    assert abs(np.mean(a["slack_fraction"]) - np.mean(b["slack_fraction"])) < 0.05
