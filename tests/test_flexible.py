"""Tests of the flexible tether as a run mode (edt_exudyn/physics/tether/: model.py, driver.py, columns.py, plots.py).

Each test names its independent reference: the interface contract (the interface contract check),
docs/physics.md's passive-mode power law F . v_rel = -E_m integral I ds, the straight-tether ALV kernel
(physics/kernels/forces.alv_tether_state), the accurate segment-wise shell (electrical.solve_segments) fed
with fields evaluated here, the straight-tether law (physics/kernels/oml.oml_accurate), the solver's own step
count, or linear libration theory.
"""
import math
import os
import signal

import numpy as np
import pytest

from edt_exudyn.apps import cli
from edt_exudyn.engine.case import load_case
from edt_exudyn.apps.crosscheck import curved_tether_crosscheck
from edt_exudyn.physics.electrical import solve_segments
from edt_exudyn.physics.environment import electrical_hardware
from edt_exudyn.engine.forces import terms_block
from dataclasses import replace

from edt_exudyn.engine.context import build_context
from edt_exudyn.physics.kernels import layout as L
from edt_exudyn.physics.kernels.env_tables import electron_density_table_m3
from edt_exudyn.physics.kernels.forces import alv_tether_state, geodetic_position, relative_velocity
from edt_exudyn.physics.kernels.magnetic_sh import field_eci_T
from edt_exudyn.engine.outputs import read_timeseries
from edt_exudyn.engine.simulation import initial_state
from edt_exudyn.physics.kernels.tether_loads import D_SIZE, segment_electrics
from edt_exudyn.engine.flexible_driver import run_flexible
from edt_exudyn.physics.tether.model import FlexibleLoads, build_case_system, tether_model
from edt_exudyn.engine.plotting_flexible import plot_flexible
from edt_exudyn.engine.flexible_solver import simulate

FLEX = "libration_inplane_deg libration_outplane_deg tension_max_N tether_length_m".split()
TETHER = "Em_V_m Lstar_m xi_t phi_c i_av I_C_A Fx_N Fy_N Fz_N".split()


@pytest.fixture(scope="module")
def em1():
    """EM1-tape's run context and initial state (the environment tables are built once)."""
    case = load_case("EM1-tape")
    return case, build_context(case), initial_state(case)


def em1_system(em1, attitude="lumped_mass", elements=10, exact_fields=True, extra=()):
    case = load_case("EM1-tape", [f"tether.attitude={attitude}", f"tether.elements={elements}", *extra])
    _, ctx, y0 = em1
    blocks = ctx.blocks
    return case, blocks, y0, build_case_system(case, blocks, y0, exact_fields=exact_fields, tables=ctx.tables)


def initial_points(mbs, handles):
    """Load-point positions and velocities of the built initial state (rigid rotation with the orbit),
    inertial: exudyn's coordinates plus the centre-of-mass frame's origin where they are relative to it
    (the default formulation, relative_frame.py), as the loads take them."""
    lp = handles.load_points
    blocks_v = np.concatenate([np.asarray(mbs.GetNodeParameter(n, "initialVelocities"), float)
                               for n in lp.node_numbers]).reshape(-1, 3)
    x, v = lp.interpolation @ lp.reference_blocks_m, lp.interpolation @ blocks_v
    if handles.frame is not None:
        x, v = handles.frame.absolute(x, v)
    return np.ascontiguousarray(x), np.ascontiguousarray(v)


@pytest.mark.parametrize("attitude", ["lumped_mass", "ancf"])
def test_cli_run_writes_the_flexible_columns_and_nodes(attitude, tmp_path):
    # Reference: the interface contract (the interface contract check runs exactly this command and
    # checks these column names), plus the nodes.npz layout the plots read.
    code = cli.main(["run", "EM1-tape", "-o", str(tmp_path), "--set", f"tether.attitude={attitude}",
                     "--set", "tether.elements=5", "--set", "simulation.duration_days=0.002"])
    assert code == 0
    d = tmp_path / "EM1-tape"
    ts = read_timeseries(d / "timeseries.csv")
    for name in FLEX + TETHER:
        assert name in ts and np.all(np.isfinite(ts[name])), name
    assert ts["t_s"][-1] == pytest.approx(0.002 * 86400.0)
    assert np.all(ts["tension_max_N"] > 0.05)                     # gravity-gradient tension ~0.1 N
    assert np.all(np.abs(ts["tether_length_m"] - 2000.0) < 0.05)
    assert np.all(ts["i_av"] > 0.0) and np.all(ts["Em_V_m"] > 0.0)   # passive
    with np.load(d / "nodes.npz") as z:
        assert z["node_positions_m"].shape == (ts["t_s"].size, 6, 3)
        assert z["tension_N"].shape == (ts["t_s"].size, 5)
        np.testing.assert_allclose(z["t_s"], ts["t_s"])
    assert (d / "tether_shape.png").exists() and (d / "tether_dynamics.png").exists()


def test_lorentz_power_on_the_tether_is_negative_in_passive_mode(em1):
    # Reference: docs/physics.md, F . v_rel = -E_m integral I ds < 0 in passive mode; per segment,
    # sum_k E_k J0_k. Checked on the built straight tether and on a shape bowed by 100 m, with the
    # power of the point loads the hook returns (what the dynamics receives).
    case, blocks, y0, (model, mbs, handles, loads) = em1_system(em1, elements=10)
    x, v = initial_points(mbs, handles)
    fb = blocks[L.BLK_FORCE]
    side = np.cross(y0[:3], y0[3:])
    side /= np.linalg.norm(side)
    for bow in (0.0, 100.0):
        s = np.linspace(0.0, 1.0, x.shape[0])
        xb = np.ascontiguousarray(x + bow * np.sin(np.pi * s)[:, None] * side)
        forces = loads(0.0, xb, v).copy()
        v_rel = np.array([relative_velocity(xb[i], v[i], fb[L.FORCE_OMEGA]) for i in range(x.shape[0])])
        power = np.sum(forces * v_rel)
        P, V = xb[loads.nodes], v[loads.nodes]
        n = P.shape[0] - 1
        B, N0, vr, J0, J1, ek, diag = (np.empty((n, 3)), np.empty(n), np.empty((n, 3)), np.empty(n), np.empty(n),
                                       np.empty(n), np.zeros(D_SIZE))
        segment_electrics(0.0, P, V, blocks, 1e-9, True, math.nan, B, N0, vr, J0, J1, ek, diag)
        assert np.all(ek > 0.0) and np.all(J0 > 0.0)
        assert power < 0.0
        assert power == pytest.approx(-np.sum(ek * J0), rel=1e-4)


def test_distributed_force_on_a_straight_tether_matches_the_alv_force(em1):
    # References: (1) physics/kernels/forces.alv_tether_state, the point-mass path's straight tether,
    # evaluated at the tether's midpoint: they differ by the gradients of N0, B and v_rel along
    # the 2 km that the ALV law leaves out (measured 1.5e-3 in size, 3e-6 rad in direction);
    # (2) electrical.solve_segments (the accurate shell) with B, N0 and v_rel evaluated here at
    # every segment midpoint: the same physics through another path, to 1e-6.
    for attitude in ("lumped_mass", "ancf"):
        case, blocks, y0, (model, mbs, handles, loads) = em1_system(em1, attitude=attitude, elements=10)
        x, v = initial_points(mbs, handles)
        total = loads(0.0, x, v).sum(axis=0)
        P, V = x[loads.nodes], v[loads.nodes]
        fb = blocks[L.BLK_FORCE]
        theta = fb[L.FORCE_GMST0]
        mid_point = 0.5 * (P[0] + P[-1])
        omega = np.cross(y0[:3], y0[3:]) / np.dot(y0[:3], y0[:3])
        v_mid = y0[3:] + np.cross(omega, mid_point - y0[:3])
        f_alv = alv_tether_state(0.0, mid_point, v_mid, theta, blocks)[4]
        assert np.linalg.norm(total - f_alv) < 3e-3 * np.linalg.norm(f_alv)
        assert math.acos(np.dot(total, f_alv) / np.linalg.norm(total) / np.linalg.norm(f_alv)) < 1e-5
        mids, vmids = 0.5 * (P[1:] + P[:-1]), 0.5 * (V[1:] + V[:-1])
        B = np.array([field_eci_T(0.0, m, theta, blocks[L.BLK_MAGNETIC]) for m in mids])
        N0 = np.array([electron_density_table_m3(0.0, *geodetic_position(m, theta, fb), blocks[L.BLK_IONOSPHERE])
                       for m in mids])
        v_rel = np.array([relative_velocity(m, vm, fb[L.FORCE_OMEGA]) for m, vm in zip(mids, vmids)])
        ref = solve_segments(P, v_rel, B, N0, electrical_hardware(case), case.tether_geometry)
        np.testing.assert_allclose(total, ref.force_N, rtol=1e-6, atol=1e-12)


def test_field_expansions_match_exact_fields(em1):
    # Reference: the exact per-midpoint evaluation (exact_fields=True) on 40 segments of a tether
    # bowed by 300 m: B linear and ln N0 linear about the centre change the force by < 3e-5.
    forces = {}
    for exact in (True, False):
        case, blocks, y0, (model, mbs, handles, loads) = em1_system(em1, elements=40, exact_fields=exact)
        x, v = initial_points(mbs, handles)
        side = np.cross(y0[:3], y0[3:])
        side /= np.linalg.norm(side)
        xb = np.ascontiguousarray(x + 300.0 * np.sin(np.pi * np.linspace(0, 1, x.shape[0]))[:, None] * side)
        forces[exact] = loads(0.0, xb, v).copy()
    scale = np.abs(forces[True]).max()
    assert np.abs(forces[False] - forces[True]).max() < 3e-5 * scale


def test_loads_are_evaluated_at_every_right_hand_side(em1):
    # Reference: the solver's step count. Velocity Verlet evaluates the forces once per step at
    # the new positions: the hook must see every step's time (nothing held over a step), with
    # forces that change from one evaluation to the next; generalized-alpha evaluates them at
    # least twice per step (predictor residual and Newton).
    for solver, step in (("verlet", None), ("generalized_alpha", 0.5)):
        case, blocks, y0, (model, mbs, handles, loads) = em1_system(em1, elements=5)
        loads.record = True
        seen = []
        inner = loads.generalized

        def spy(*args):
            out = inner(*args)
            seen.append(loads.forces[-1].copy())     # force on the end mass
            return out
        loads.generalized = spy                      # the one compiled call per evaluation
        run = simulate(mbs, handles, 60.0, 30.0, solver=solver, step_s=step)
        steps = run.solver_stats["steps"]
        times = np.array(loads.times)
        assert steps > 0 and loads.calls == len(seen) == run.load_calls
        assert np.unique(times).size >= steps
        assert loads.calls >= (1 if solver == "verlet" else 2) * steps
        changes = np.linalg.norm(np.diff(np.array(seen), axis=0), axis=1)
        assert np.count_nonzero(changes) >= steps - 1


def test_curved_tether_converges_and_meets_the_straight_law(tmp_path):
    # Reference: the straight-tether law (physics/kernels/oml.oml_accurate, accurate shooting) at the same
    # E_ref, N0_ref. On near-straight instants (directional E_m spread < 1e-4): with the centre's
    # environment on every segment the segment-wise solver is the law (directions only, < 1e-5);
    # with each segment's own N0, B, v_rel, i_av converges as N grows (successive differences
    # shrink ~N^-2) to a value within 0.5 % of the law (the gradients along 2 km, ~-0.24 %).
    res = curved_tether_crosscheck(duration_days=0.02, run_elements=20, max_instants=8, outdir=tmp_path)
    assert res.figure == tmp_path / "curved_tether_fig6.png" and res.figure.exists()
    assert res.figure.with_suffix(".svg").exists()
    rows = {r["N"]: r for r in res.table}
    assert all(r["instants"] == 8 for r in res.table)
    assert all(r["uniform_max_abs_dev"] < 1e-5 for r in res.table)
    dev = [rows[n]["mean_abs_dev_vs_finest"] for n in (2, 5, 10, 20)]
    assert all(a > 2.0 * b for a, b in zip(dev, dev[1:]))
    assert rows[40]["max_abs_dev"] < 5e-3
    # as N grows the change from N to 2N falls like N^-2
    assert rows[2]["mean_abs_dev_vs_finest"] > 10 * rows[10]["mean_abs_dev_vs_finest"]


def test_ctrl_c_ends_the_run_cleanly_with_what_was_computed(em1, monkeypatch):
    # Reference: the propagator's contract (status 2, message "interrupted..."). A real SIGINT is
    # sent to this process from inside the load hook, i.e. while exudyn's solver runs.
    case = load_case("EM1-tape", ["tether.attitude=lumped_mass", "tether.elements=5",
                                  "simulation.duration_days=0.01", "simulation.flex_solver=generalized_alpha"])
    _, ctx, y0 = em1
    ctx = replace(ctx, case=case)
    calls = [0]
    original = FlexibleLoads.generalized

    def call(self, t, q, q_t, theta, same_step=False):
        calls[0] += 1
        if calls[0] == 100:        # mid-run: ~5 load calls a step, 44 steps of 20 s
            os.kill(os.getpid(), signal.SIGINT)
        return original(self, t, q, q_t, theta, same_step)
    monkeypatch.setattr(FlexibleLoads, "generalized", call)
    traj = run_flexible(ctx, y0)
    assert traj.status == 2 and traj.message.startswith("interrupted")
    assert traj.run.status == 2           # the exudyn solve's own status (solve.TetherRun.status)
    assert not traj.success
    assert 0.0 < traj.t_s[-1] < 0.01 * 86400.0
    assert traj.y.shape == (traj.t_s.size, 6) and np.all(np.isfinite(traj.y))
    assert traj.columns["i_av"].size == traj.t_s.size
    # and Ctrl-C from Python code (progress) ends it the same way
    def progress(t):
        raise KeyboardInterrupt
    traj = run_flexible(ctx, y0, progress=progress)
    assert traj.status == 2 and traj.t_s.size == 1      # progress follows the first chunk (one step)


def test_current_law_switches_the_current_off_above_the_libration_limit(em1):
    # Reference: a run without the Lorentz force. A tether started at 4 deg in-plane has a
    # libration amplitude of 4 deg: with a 3 deg limit the switch controls from the start and, over
    # this first quarter of a libration period, the Lorentz torque would pump the libration, so the
    # current stays off and the run must be the Lorentz-free one (to roundoff); with a 6 deg limit
    # the current flows at first (physics/tether/control.py).
    def run(*extra):
        case = load_case("EM1-tape", ["tether.attitude=lumped_mass", "tether.elements=5",
                                      "simulation.duration_days=0.01", "simulation.flex_solver=generalized_alpha",
                                      "tether.libration_inplane_deg=4", "electric.libration_law=energy_switch",
                                      # one step for all three: the frame's default counts the Lorentz torque
                                      # (step_rule.py), so the Lorentz-free reference would step differently
                                      "simulation.flex_step_s=20", *extra])
        # the force terms' switches are the case's (forces.terms_block), the tables EM1's
        blocks = list(em1[1].blocks)
        blocks[L.BLK_TERMS] = terms_block(case)
        return run_flexible(replace(em1[1], case=case, blocks=tuple(blocks)), em1[2])
    off, free, on = run("electric.libration_limit_deg=3"), run("perturbations.lorentz=false"), \
        run("electric.libration_limit_deg=6")
    c = off.columns
    assert c["libration_amplitude_deg"][0] == pytest.approx(4.0, rel=0.02)
    assert np.all(c["libration_amplitude_deg"] > 3.0)
    assert np.all(c["current_on"] == 0.0) and np.all(c["i_av"] == 0.0) and np.all(c["Fx_N"] == 0.0)
    assert np.all(c["Em_V_m"] > 0.0)          # the environment is still reported
    np.testing.assert_allclose(off.y, free.y, rtol=0, atol=1e-6)
    np.testing.assert_allclose(c["libration_inplane_deg"], free.columns["libration_inplane_deg"], atol=1e-9)
    # with 6 deg the current flows until the Lorentz torque (and bowing) drives the amplitude past
    # the limit, then the switch controls; below limit - hysteresis (4 deg) the current is on
    c6 = on.columns
    assert np.all(c6["current_on"][c6["libration_amplitude_deg"] <= 6.0 - 2.0] == 1.0)
    assert c6["current_on"][0] == 1.0 and c6["i_av"][0] > 0.0 and (c6["current_on"] == 0.0).any()
    assert np.all((c6["i_av"] > 0.0) == (c6["current_on"] == 1.0))
    assert np.max(np.abs(c6["libration_inplane_deg"] - c["libration_inplane_deg"])) > 1e-3


def test_plot_flexible_writes_the_figures_and_the_gif(tmp_path):
    # Reference: the files' contract (plots.py): shape and dynamics PNGs, and a GIF with animate.
    code = cli.main(["run", "EM1-tape", "-o", str(tmp_path), "--set", "tether.attitude=ancf", "--set",
                     "tether.elements=4", "--set", "simulation.duration_days=0.003", "--set",
                     "simulation.flex_solver=generalized_alpha", "--set", "simulation.output_step_s=30"])
    assert code == 0
    files = plot_flexible(tmp_path / "EM1-tape", instants=[0.0, 120.0], animate=True)
    names = {f.name for f in files}
    assert {"tether_shape.png", "tether_dynamics.png", "tether_shape.gif"} <= names
    assert all(f.stat().st_size > 1000 for f in files)
    # every file the run and its figures wrote is one a new run clears (checkpoint.run_files)
    from edt_exudyn.engine.checkpoint import prepare_run_dir, run_files
    d = tmp_path / "EM1-tape"
    assert {f.name for f in d.iterdir()} == {f.name for f in run_files(d)}
    prepare_run_dir(tmp_path, "EM1-tape", force=True)
    assert not any(d.iterdir())


def test_model_from_the_case_keeps_the_total_mass():
    # Reference: docs/physics.md, M_s = 500 kg is the whole system; tether mass rho A L by hand.
    case = load_case("EM1-tape", ["tether.attitude=ancf"])
    model = tether_model(case)
    tether = 2700.0 * 0.02 * 50e-6 * 2000.0
    assert model.tether_mass_kg == pytest.approx(tether)
    assert model.total_mass_kg == pytest.approx(500.0)
    assert model.end_mass_kg == 15.0 and model.elements == 10
    assert model.bending_stiffness_N_m2 == pytest.approx(7e10 * 0.02 * 50e-6 ** 3 / 12)
    with pytest.raises(Exception, match="tether.end_mass_kg"):
        tether_model(load_case("EM1-tape", ["tether.attitude=ancf", "tether.end_mass_kg=496"]))


def test_chain_and_ancf_agree_under_the_lorentz_force(em1):
    # Reference: the other discretisation. 10 chain elements and 10 ANCF elements under the full
    # EM1 loads for 0.02 days (the Lorentz force bows the tether by ~250 m and drives the
    # libration): measured libration within 0.02 deg, bow within 1 %, centre of mass within 0.1 m.
    from edt_exudyn.engine.plotting_flexible import chord_deviation_m, orbital_frame_coordinates
    runs = {}
    for attitude in ("lumped_mass", "ancf"):
        case = load_case("EM1-tape", [f"tether.attitude={attitude}", "tether.elements=10",
                                      "simulation.duration_days=0.02", "simulation.flex_solver=generalized_alpha"])
        runs[attitude] = run_flexible(replace(em1[1], case=case), em1[2])
    a, b = runs["lumped_mass"], runs["ancf"]
    for name in ("libration_inplane_deg", "libration_outplane_deg"):
        assert np.max(np.abs(a.columns[name] - b.columns[name])) < 0.1
    bow = [chord_deviation_m(orbital_frame_coordinates(r.run.positions_m, r.run.cm_position_m,
                                                       r.run.cm_velocity_m_s)).max(axis=1) for r in (a, b)]
    assert bow[0].max() > 100.0
    assert np.max(np.abs(bow[0] - bow[1])) < 0.05 * bow[0].max()
    assert np.max(np.linalg.norm(a.y[:, :3] - b.y[:, :3], axis=1)) < 0.5
    np.testing.assert_allclose(a.columns["i_av"], b.columns["i_av"], rtol=0.01)


def test_a_steps_later_newton_iterations_reuse_its_oml_solution(em1):
    # Reference: a fresh evaluation (the full segment-wise OML solve) at the same state. A second
    # call at the same time with ``same_step`` keeps the first call's J0, J1 and B: for a Newton-
    # sized correction (1 mm) it agrees with the fresh one to 1e-7 of the Lorentz load; for a 50 m
    # bow it must not (the reuse is real), and a new time always solves afresh. Inertial formulation
    # (pinned): the test calls the inertial loads with exudyn's coordinates as displacements from the
    # built (absolute) reference; the centre-of-mass frame wraps the same call (relative_frame.py).
    case, blocks, y0, (model, mbs, handles, loads) = em1_system(em1, exact_fields=False,
                                                                extra=("simulation.flex_frame=inertial",))
    tables = loads.tables
    if tables is not None:
        loads.blocks = tables.update(0.0, loads.blocks, 60.0)[0]
    n = handles.load_points.reference_blocks_m.size
    index = handles.ode2_index
    q_t = np.asarray(mbs.systemData.GetODE2Coordinates_t(), float)[index]
    theta = 0.0
    rng = np.random.default_rng(3)
    base = loads.generalized(10.0, np.zeros(n), q_t, theta).copy()
    scale = np.abs(base).max()
    for size, close in ((1e-3, True), (50.0, False)):
        dq = np.zeros(n)
        dq[3:-3] = size * rng.normal(size=n - 6)          # the free points only
        loads.generalized(10.0, np.zeros(n), q_t, theta)
        reused = loads.generalized(10.0, dq, q_t, theta, True).copy()
        fresh = loads.generalized(10.0, dq, q_t, theta).copy()
        loads.generalized(11.0, dq, q_t, theta, True)                    # a new time: solved afresh
        np.testing.assert_array_equal(loads.generalized(11.0, dq, q_t, theta), loads.generalized(11.0, dq, q_t, theta, True))
        deviation = np.abs(reused - fresh).max() / scale
        assert (deviation < 1e-7) if close else (deviation > 1e-5)


def test_a_tension_above_the_breaking_load_breaks_the_tether(em1):
    # Reference: the same run without a breaking load. Its largest element tension passes a
    # breaking load set between its first and its largest sampled peak at some row k: the run with
    # that load stops there as broken (STATUS_BROKEN, a failure naming the load), its rows up to and
    # including row k those of the unbroken run; the summary reports the snap load and slack events.
    from edt_exudyn.physics.kernels.status import STATUS_BROKEN

    def run(*extra):
        case = load_case("EM1-tape", ["tether.attitude=lumped_mass", "tether.elements=4",
                                      "simulation.duration_days=0.004", "simulation.output_step_s=20",
                                      "tether.breaking_load_N=0", *extra])
        blocks = list(em1[1].blocks)
        blocks[L.BLK_TERMS] = terms_block(case)
        return run_flexible(replace(em1[1], case=case, blocks=tuple(blocks)), em1[2])
    whole = run()
    peak = whole.columns["tension_max_N"]
    load = float(0.5 * (peak[0] + peak.max()))
    k = int(np.argmax(peak > load))
    assert k > 0
    broken = run(f"tether.breaking_load_N={load!r}")
    assert broken.status == STATUS_BROKEN and not broken.success
    assert "breaking_load_N" in broken.message and f"{load:g}" in broken.message
    assert broken.t_s.size == k + 1
    np.testing.assert_array_equal(broken.columns["tension_max_N"], peak[:k + 1])
    from edt_exudyn.physics.tether.columns import flexible_summary
    s = flexible_summary({"t_s": whole.t_s, **whole.columns})
    assert s["snap_load_N"] == peak.max() and s["tension_min_N"] == np.min(whole.columns["tension_min_N"])
    assert s["slack_intervals"] == 0 and s["slack_time_s"] == 0.0
