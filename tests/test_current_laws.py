"""Current-control laws (current_laws.py, physics/kernels/oml_laws.py; docs/electrical.md).

Each law is checked against an independent reference: the standard solver run with the
resistor or supply the law reports (the emitter condition closes the loop by another code
path), a brute-force scan of the load, the energy balance of the OML equations, and the
work-energy theorem over a station-keeping run.
"""
import math

import numpy as np
import pytest
from scipy.integrate import simpson

from edt_exudyn import constants as C
from edt_exudyn.physics import current_laws as CL
from edt_exudyn.physics import electrical as el
from edt_exudyn.engine.case import load_case
from edt_exudyn.physics.kernels import oml

TAPE = el.TetherGeometry.tape(0.02, 50e-6, 2000.0)
RNG = np.random.default_rng(2026)
# LEO-like inputs: E_m in [40, 250] V/km, N0 in [3e10, 3e12] m^-3
E_PASSIVE = 10 ** RNG.uniform(math.log10(0.04), math.log10(0.25), 60)
N_SAMPLES = 10 ** RNG.uniform(math.log10(3e10), math.log10(3e12), 60)


def law_block(case_name, **electric):
    overrides = {f"electric.{k}": v for k, v in electric.items()}
    return CL.electrical_block(load_case(case_name, overrides))


def law(blk, Em, N0, sunlit=1.0, a_m=math.nan):
    return oml.oml_law_fast(float(Em), float(N0), blk, sunlit, a_m)


def accurate(Em, N0, R=0.0, W=0.0, L_ins=0.0, V_C=0.0, geom=TAPE):
    """The standard accurate solver with a fixed resistor and supply: (I_C A, I_av A)."""
    hw = el.ElectricalHardware(V_C_V=V_C, R_ohm=R, W_e_W=W, L_ins_m=L_ins)
    s = el.solve_straight(Em, N0, hw, geom, n_points=3)
    return s.I_C_A, s.I_av_A


def test_standard_law_is_the_fast_path():
    # the default law is oml_fast itself (reference: the kernel that test_electrical checks)
    blk = law_block("EM1-tape")
    for Em, N0 in zip(E_PASSIVE[:20], N_SAMPLES[:20]):
        assert law(blk, Em, N0)[:5] == oml.oml_fast(Em, N0, blk)


def test_current_limit_never_exceeded():
    # reference: the resistor the law reports, given to the standard accurate solver, carries the
    # limit (the law's closed form and the shooting solver are independent code paths); above
    # the natural current the law returns the standard result exactly
    blk = law_block("EM1-tape", control="current_limit", current_limit_A=1.0)
    std = law_block("EM1-tape")
    sA = blk[oml.H_SIGMA_A]
    limited = 0
    for Em, N0 in zip(E_PASSIVE, N_SAMPLES):
        sol = law(blk, Em, N0)
        I_C = sol[1] * sA * Em
        assert I_C <= 1.0 * (1 + 1e-12)
        nat = law(std, Em, N0)
        if nat[1] * sA * Em <= 1.0:
            assert sol == nat                   # identical, not just close
            continue
        limited += 1
        assert I_C == pytest.approx(1.0, rel=1e-12)
        I_ref, Iav_ref = accurate(Em, N0, R=sol[5])
        assert I_ref == pytest.approx(1.0, rel=1e-6)
        assert sol[0] * sA * Em == pytest.approx(Iav_ref, rel=1e-6)
        assert sol[7] == pytest.approx(sol[5] * I_C ** 2, rel=1e-12)      # the variable resistor's power
    assert limited > 10


@pytest.mark.parametrize("limit", [0.5, 100.0])
def test_current_limit_run(limit):
    # a run: the emitter current column never exceeds the limit; with a limit above the natural
    # current every column equals the standard run's exactly
    over = {"simulation.duration_days": 0.05, "simulation.output_step_s": 120.0}
    from edt_exudyn import run_case
    res = run_case(load_case("EM1-tape", {**over, "electric.control": "current_limit",
                                          "electric.current_limit_A": limit}))
    assert np.all(res["I_C_A"] <= limit * (1 + 1e-12))
    if limit > 10:
        ref = run_case(load_case("EM1-tape", over))
        for col in ("x_m", "vx_m_s", "I_C_A", "i_av", "Fx_N"):
            assert np.array_equal(res[col], ref[col])
    else:
        assert np.mean(np.isclose(res["I_C_A"], limit, rtol=1e-9)) > 0.3     # limited part of the time
        assert np.all(res["R_ohm"] >= 0.0)


@pytest.mark.parametrize("limit", [0.5, 100.0])
def test_current_limit_flexible(limit):
    # the flexible path (segment-wise law on the exudyn chain): the limit holds to the solver's
    # tolerance; above the natural current the run equals the standard one exactly
    from edt_exudyn import run_case
    over = {"tether.attitude": "lumped_mass", "tether.elements": 4, "simulation.duration_days": 0.002,
            "simulation.output_step_s": 30.0}
    res = run_case(load_case("EM1-tape", {**over, "electric.control": "current_limit",
                                          "electric.current_limit_A": limit}))
    assert np.all(res["I_C_A"] <= limit * (1 + 1e-8))
    if limit < 10:
        assert np.all(np.isclose(res["I_C_A"], limit, rtol=1e-8))
        # the variable resistor that carries the limit dissipates R I_C^2 (EM1: no resistor of its own)
        assert np.all(res["R_ohm"] > 0.0) and np.allclose(res["P_harvest_W"], res["R_ohm"] * limit ** 2, rtol=1e-9)
    else:
        ref = run_case(load_case("EM1-tape", over))
        for col in ("x_m", "I_C_A", "Fx_N", "tension_max_N", "R_ohm", "P_harvest_W", "P_lorentz_W"):
            assert np.array_equal(res[col], ref[col])
        assert np.all(res["R_ohm"] == 0.0) and np.all(res["law_feasible"] == 1.0)


def test_current_limit_under_the_libration_switch():
    # the cap and the flexible libration switch together (cases/PER1-flexible.toml): the switch
    # turns the capped current off and on, and the current never exceeds the cap
    from edt_exudyn import run_case
    res = run_case(load_case("EM1-tape", {
        "tether.attitude": "lumped_mass", "tether.elements": 4, "simulation.duration_days": 0.02,
        "simulation.output_step_s": 60.0, "tether.libration_inplane_deg": 4.0,
        "electric.libration_limit_deg": 3.0, "electric.control": "current_limit",
        "electric.current_limit_A": 0.2}))     # the natural current is ~0.32 A
    off = res["current_on"] == 0.0
    assert off.any() and (~off).any()
    assert np.all(res["I_C_A"][off] == 0.0)
    assert np.all(res["I_C_A"] <= 0.2 * (1 + 1e-8))
    assert np.all(np.isclose(res["I_C_A"][~off], 0.2, rtol=1e-8))


def test_lorentz_power_curved_tether():
    # reference: the power integral of I(s) (u_k x B_k) . v(s) ds by Simpson's rule on the solved
    # current profile (oml_segments_profile, 200 points per segment) of a curved tether in
    # non-uniform fields, moving with a translation, a rotation about its middle and a bending
    # wave, under a law (current_limit, held below the natural current); for a pure translation
    # v0 it is F . v0
    blk = law_block("EM1-tape", control="current_limit", current_limit_A=0.3)
    n, nsub = 9, 200
    ang = np.linspace(0.0, 0.5, n + 1)
    nodes = np.array([7e6, 1e5, 0.0]) + 4000.0 * np.stack([1.0 - np.cos(ang), 0.0 * ang, np.sin(ang)], axis=1)
    k = np.arange(n)
    B = np.stack([1e-6 * k, 2.2e-5 * (1.0 + 0.1 * k / n), np.full(n, -3e-6)], axis=1)
    N0 = 8e11 * (1.0 + 0.3 * np.sin(k))
    v0 = np.array([7500.0, 0.0, -500.0])
    omega = np.array([0.0, 1.1e-3, 2e-4])
    V = v0 + np.cross(omega, nodes - nodes.mean(axis=0)) + np.outer(np.sin(3.0 * ang), [0.0, 1.5, 0.3])
    vrel = 0.5 * (V[1:] + V[:-1])
    J0, J1, F, T = np.zeros(n), np.zeros(n), np.zeros(3), np.zeros(3)
    sol = oml.oml_segments_law(nodes, vrel, B, N0, blk, nodes[0], math.nan, 1e-10, J0, J1, F, T, 1.0, math.nan)
    assert sol[1] == pytest.approx(0.3, rel=1e-8)             # the law holds the current
    power = oml.lorentz_power(nodes, V, B, J0, J1)
    prof, Ek, Lstar, Eref, phi0, status = oml.oml_segments_profile(nodes, vrel, B, N0, blk, 1e-10, nsub)
    lens = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
    s_node = np.r_[0.0, np.cumsum(lens)]                     # arc length from the emitter at each node
    I = prof[:, 1] * blk[oml.H_SIGMA_A] * abs(Eref)
    s = s_node[-1] - prof[:, 0] * Lstar
    ref = 0.0
    for j in range(n):                                        # piece j (from the far tip) is segment n-1-j
        seg = n - 1 - j
        rows = slice(j * nsub, (j + 1) * nsub + 1)
        t = (s[rows] - s_node[seg]) / lens[seg]
        f = np.cross((nodes[seg + 1] - nodes[seg]) / lens[seg], B[seg])
        v = np.outer(1.0 - t, V[seg]) + np.outer(t, V[seg + 1])
        ref -= simpson(I[rows] * (v @ f), x=s[rows])           # s falls along the rows
    assert power == pytest.approx(ref, rel=1e-7)
    assert power < 0.0                                        # passive: a drag
    assert oml.lorentz_power(nodes, np.tile(v0, (n + 1, 1)), B, J0, J1) == pytest.approx(F @ v0, rel=1e-12)


# every law on the flexible path (lumped chain or ANCF cable, 4 elements, 100 s): its invariant on the law's
# columns, and the Lorentz power on the moving chain against F . v of the centre of mass
# (reference: rigid-body kinematics; the two differ by the rotation's omega . torque, ~1e-4)
FLEX = {"tether.attitude": "lumped_mass", "tether.elements": 4, "simulation.duration_days": 100.0 / 86400.0,
        "simulation.output_step_s": 20.0}


@pytest.mark.parametrize("case,over", [
    ("EM1-tape", {"electric.control": "constant_current", "electric.current_set_A": 0.4}),
    ("EM1-tape", {"electric.control": "harvest", "electric.load_resistance_ohm": 150.0}),
    ("EM1-tape", {"electric.control": "harvest_optimal"}),
    ("EM5-round", {"electric.control": "constant_power", "electric.power_set_W": 30.0}),
    ("SK-600km", {}),
    ("EM1-tape", {"electric.control": "libration_suppression", "electric.libration_limit_deg": 20.0}),
    ("EM1-tape", {"electric.control": "current_limit", "electric.current_limit_A": 0.5, "tether.attitude": "ancf"})])
def test_laws_flexible(case, over):
    from edt_exudyn import run_case
    c = load_case(case, {**FLEX, **over})
    res = run_case(c)
    law = c.electric.control
    I_C, R, W, P_h = res["I_C_A"], res["R_ohm"], res["W_e_W"], res["P_harvest_W"]
    for col in ("R_ohm", "W_e_W", "P_harvest_W", "P_lorentz_W", "law_feasible"):
        assert np.all(np.isfinite(res[col])), col
    R_hw = c.electric.resistance_ohm
    assert np.allclose(P_h, (R - R_hw) * I_C ** 2, rtol=1e-9, atol=1e-12)
    F = np.stack([res["Fx_N"], res["Fy_N"], res["Fz_N"]], axis=1)
    v = np.stack([res["vx_m_s"], res["vy_m_s"], res["vz_m_s"]], axis=1)
    on = np.abs(res["P_lorentz_W"]) > 0.0
    assert np.any(on)
    assert np.allclose(res["P_lorentz_W"][on], np.einsum("ij,ij->i", F, v)[on], rtol=1e-3)
    if law == "constant_current":
        ok = res["law_feasible"] == 1.0
        assert np.any(ok) and np.allclose(I_C[ok], 0.4, rtol=1e-8)
    elif law == "harvest":
        assert np.all(R == R_hw + 150.0) and np.allclose(P_h, 150.0 * I_C ** 2, rtol=1e-12)
    elif law == "harvest_optimal":
        assert np.all(P_h > 0.0) and np.all(R > R_hw)
    elif law == "constant_power":
        assert np.allclose(W[I_C > 0.0], 30.0)
    elif law == "current_limit":
        assert np.all(I_C <= 0.5 * (1 + 1e-8)) and np.any(np.isclose(I_C, 0.5, rtol=1e-8))
    elif law == "station_keeping":
        assert np.all((W >= 0.0) & (W <= c.electric.supply_power_W + 1e-9))
        assert np.all(res["P_lorentz_W"] >= 0.0)                # thrust or switch open
    else:
        assert np.all(res["law_feasible"] == 1.0) and np.all(I_C > 0.0)


def test_harvest_is_series_load():
    # reference: the standard accurate solver with R = R_hw + R_L; P_harvest = R_L I_C^2
    blk = law_block("EM3-tape", control="harvest", load_resistance_ohm=150.0)
    sA = blk[oml.H_SIGMA_A]
    for Em, N0 in zip(E_PASSIVE[:12], N_SAMPLES[:12]):
        sol = law(blk, Em, N0)
        I_C = sol[1] * sA * Em
        I_ref, _ = accurate(Em, N0, R=200.0)
        assert I_C == pytest.approx(I_ref, rel=2e-3)            # the fast path's contract
        assert sol[5] == 200.0 and sol[7] == pytest.approx(150.0 * I_C ** 2, rel=1e-12)


def test_harvest_optimal_against_scan():
    # reference: a brute-force scan of the load R_L with the standard accurate solver, refined
    # around its best point; the law's harvested power is the scan's maximum
    blk = law_block("EM1-tape", control="harvest_optimal")
    sA = blk[oml.H_SIGMA_A]
    for Em, N0 in ((0.12, 8e11), (0.2, 2e12), (0.06, 1e11)):
        sol = law(blk, Em, N0)
        P_law, R_law = sol[7], sol[5]
        grid = np.geomspace(1.0, 1e5, 61)
        P = np.array([accurate(Em, N0, R=R)[0] ** 2 * R for R in grid])
        k = int(np.argmax(P))
        fine = np.geomspace(grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)], 41)
        Pf = np.array([accurate(Em, N0, R=R)[0] ** 2 * R for R in fine])
        assert P_law >= Pf.max() * (1 - 1e-6)
        assert P_law == pytest.approx(Pf.max(), rel=1e-3)
        assert R_law == pytest.approx(fine[np.argmax(Pf)], rel=0.1)
        # the reported load, given to the accurate solver, harvests the reported power
        I_ref = accurate(Em, N0, R=R_law)[0]
        assert I_ref == pytest.approx(sol[1] * sA * Em, rel=1e-6)
        assert I_ref ** 2 * R_law == pytest.approx(P_law, rel=1e-6)
    capped = law_block("EM1-tape", control="harvest_optimal", harvest_max_W=5.0)
    sol = law(capped, 0.2, 2e12)
    assert sol[7] == pytest.approx(5.0, rel=1e-6)
    assert sol[1] > law(blk, 0.2, 2e12)[1]          # the cap takes the larger-current side


def test_constant_current():
    # passive: where the natural current allows it the set point holds (to 1 %: in fact to
    # round-off), and the resistor reported closes the loop through the accurate solver;
    # elsewhere the row is flagged infeasible and carries the natural current
    blk = law_block("EM1-tape", control="constant_current", current_set_A=2.5)
    std = law_block("EM1-tape")
    sA = blk[oml.H_SIGMA_A]
    n_ok = n_bad = 0
    for Em, N0 in zip(E_PASSIVE, N_SAMPLES):
        sol = law(blk, Em, N0)
        I_nat = law(std, Em, N0)[1] * sA * Em
        if I_nat >= 2.5:
            n_ok += 1
            assert sol[8] == 1.0 and sol[1] * sA * Em == pytest.approx(2.5, rel=1e-2)
            assert accurate(Em, N0, R=sol[5])[0] == pytest.approx(2.5, rel=1e-6)
        else:
            n_bad += 1
            assert sol[8] == 0.0 and sol[1] * sA * Em == pytest.approx(I_nat, rel=1e-12)
    assert n_ok > 5 and n_bad > 5
    # active: the supply power is adjusted up to the hardware's 50 W
    act = law_block("EM4-round", control="constant_current", current_set_A=0.1)
    geom4 = el.TetherGeometry.round(2e-3, 6000.0)
    sA = act[oml.H_SIGMA_A]
    n_ok = 0
    for Em, N0 in zip(-E_PASSIVE[:25], N_SAMPLES[:25]):
        sol = law(act, Em, N0)
        I_C = sol[1] * sA * abs(Em)
        if sol[8] == 1.0:
            n_ok += 1
            assert I_C == pytest.approx(0.1, rel=1e-2) and 0.0 < sol[6] <= 50.0
            assert accurate(Em, N0, W=sol[6], L_ins=4000.0, geom=geom4)[0] == pytest.approx(0.1, rel=1e-5)
        else:
            assert sol[6] == pytest.approx(50.0) and I_C < 0.1
    assert n_ok > 5 and n_ok < 25


def test_constant_current_run():
    # a run of the active case: the rows the law could serve hold the set point within 1 %, the
    # others are reported (law_feasible = 0) with the full supply in use
    from edt_exudyn import run_case
    case = load_case("EM4-constant-current", {"simulation.duration_days": 0.07, "simulation.output_step_s": 60.0})
    res = run_case(case)
    ok = res["law_feasible"] == 1.0
    active = res["Em_V_m"] < 0
    assert np.any(ok & active) and np.any(~ok)
    assert np.allclose(res["I_C_A"][ok & active], 0.1, rtol=1e-2)
    assert np.all(res["W_e_W"][ok] <= 50.0 + 1e-9)
    assert np.allclose(res["W_e_W"][~ok & active], 50.0)


def test_constant_power_energy_balance():
    # the supply delivers power_set_W; the balance of the OML equations,
    # W_e = Joule + collection + emitter (|V_C| I_C + R I_C^2) + F . v_rel, closes to 1e-6 on the
    # accurate profile (the law's hardware: W_e = power_set_W)
    blk = law_block("EM5-round", control="constant_power", power_set_W=30.0)
    sol = law(blk, -0.15, 6e11)
    assert sol[6] == pytest.approx(30.0, rel=1e-2)
    g = el.TetherGeometry.round(2e-3, 1500.0)
    hw = el.ElectricalHardware(V_C_V=-50.0, W_e_W=30.0, L_ins_m=500.0)
    for Em, N0 in ((-0.15, 6e11), (0.12, 2e11)):
        s = el.solve_straight(Em, N0, hw, g, n_points=200001)
        sA = g.sigma_S_m * g.area_m2
        bare = s.s_m >= hw.L_ins_m - 1e-7 * g.L_b_m      # the junction is a profile node
        k = C.ELEMENTARY_CHARGE_C * N0 * g.perimeter_m / math.pi
        dV = s.DeltaV_V
        j = np.where(dV > 0, k * np.sqrt(2 * C.ELEMENTARY_CHARGE_C * np.abs(dV) / C.ELECTRON_MASS_KG), 0.0)
        p_coll = simpson((dV * j)[bare], x=s.s_m[bare])
        p_joule = simpson(s.I_A ** 2 / sA, x=s.s_m)
        mech = -Em * s.I_av_A * (g.L_b_m + hw.L_ins_m)
        total = p_joule + p_coll - hw.V_C_V * s.I_C_A + mech
        assert total == pytest.approx(30.0, rel=1e-6)
        if Em < 0:
            assert mech > 0                      # a thrust
            assert s.I_C_A == pytest.approx(sol[1] * blk[oml.H_SIGMA_A] * 0.15, rel=2e-3)


def test_libration_law():
    # the law of physics/kernels/oml_laws.libration_current_fraction: full current while the torque damps
    # (negative energy rate) or the amplitude is small; falling to zero at the limit while it pumps
    f = oml.libration_current_fraction
    n, lim = 1.1e-3, math.radians(20.0)
    assert f(0.3, -1e-4, 0.0, 0.0, n, 1.0, 0.0, lim) == 1.0           # damping
    assert f(0.05, 1e-5, 0.0, 0.0, n, 1.0, 0.0, lim) == 1.0           # small amplitude
    amps = [f(a, 1e-6, 0.0, 0.0, n, 1.0, 0.0, lim) for a in np.radians([11.0, 14.0, 17.0, 19.9, 25.0])]
    assert np.all(np.diff(amps) < 0) and amps[-1] == 0.0
    # the current law realises the fraction exactly through the resistor (reference: accurate solver)
    blk = CL.electrical_block(load_case("EM1-tape", {"electric.control": "libration_suppression",
                                                     "electric.libration_limit_deg": 20.0,
                                                     "tether.attitude": "lumped_mass"}))
    std = law_block("EM1-tape")
    blk[oml.H_CTRL_FRACTION] = 0.4
    sA = blk[oml.H_SIGMA_A]
    for Em, N0 in zip(E_PASSIVE[:8], N_SAMPLES[:8]):
        sol = law(blk, Em, N0)
        nat = law(std, Em, N0)
        assert sol[1] == pytest.approx(0.4 * nat[1], rel=1e-12)
        assert accurate(Em, N0, R=sol[5])[0] == pytest.approx(0.4 * nat[1] * sA * Em, rel=2e-3)
    blk[oml.H_CTRL_FRACTION] = 1.0
    assert law(blk, 0.1, 1e12) == law(std, 0.1, 1e12)


@pytest.mark.parametrize("control,extra", [
    ("current_limit", {"current_limit_A": 0.4}), ("constant_current", {"current_set_A": 0.3}),
    ("harvest_optimal", {}), ("libration_suppression", {"libration_limit_deg": 20.0})])
def test_laws_segment_wise_equal_straight(control, extra):
    # reference: the straight law on the same uniform tether, cut into 9 segments
    over = {"electric.control": control, **{f"electric.{k}": v for k, v in extra.items()}}
    if control == "libration_suppression":
        over["tether.attitude"] = "lumped_mass"
    blk = CL.electrical_block(load_case("EM2-tape", over))
    blk[oml.H_CTRL_FRACTION] = 0.6
    u = np.array([0.6, 0.0, 0.8])
    nodes = np.array([7e6, 1e5, 0.0]) + np.outer(np.linspace(0.0, 2000.0, 10), u)
    B = np.array([0.0, 2.2e-5, 0.0])
    v = np.array([7500.0, 0.0, -500.0])
    Em = float(np.dot(np.cross(v, B), u))
    assert Em > 0
    for N0 in (2e11, 1.5e12):
        st = law(blk, Em, N0)
        J0, J1, F, T = np.zeros(9), np.zeros(9), np.zeros(3), np.zeros(3)
        seg = oml.oml_segments_law(nodes, np.tile(v, (9, 1)), np.tile(B, (9, 1)), np.full(9, N0), blk, nodes[0],
                                   math.nan, 1e-10, J0, J1, F, T, 1.0, math.nan)
        sA = blk[oml.H_SIGMA_A]
        assert seg[1] == pytest.approx(st[1] * sA * Em, rel=2e-3)
        assert seg[0] == pytest.approx(st[0], rel=2e-3)
        assert seg[5] == pytest.approx(st[5], rel=5e-3, abs=1e-9)


def _sk_case(days):
    return load_case("SK-600km", {"simulation.duration_days": days})


@pytest.mark.parametrize("days", [10.0])     # ~5 s: the active fast path
def test_station_keeping(days):
    # the energy semi-major axis stays inside the band; reference: the work-energy theorem
    # (thrust work + drag work = change of orbital energy, integrated from the columns), and
    # once the throttle has settled the thrust work equals the work done against drag
    from edt_exudyn import run_case
    case = _sk_case(days)
    res = run_case(case)
    y = np.stack([res[c] for c in ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s")], axis=1)
    aE = np.array([oml.energy_semi_major_axis(r[:3], r[3:], C.MU_EARTH_M3_S2, C.J2_EGM96) for r in y])
    target, band = case.electric.sk_target_m, case.electric.sk_band_m
    assert np.all(np.abs(aE - target) <= band)
    t = res["t_s"]
    M = case.satellite.mass_kg
    vrel = y[:, 3:] + C.OMEGA_EARTH_RAD_S * np.stack([y[:, 1], -y[:, 0], np.zeros(len(t))], axis=1)
    speed = np.linalg.norm(vrel, axis=1)
    cda = case.satellite.drag_coefficient * M / case.satellite.ballistic_coefficient_kg_m2
    p_drag = -0.5 * res["rho_kg_m3"] * cda * speed * np.einsum("ij,ij->i", vrel, y[:, 3:])
    p_thrust = res["P_lorentz_W"]
    energy = -C.MU_EARTH_M3_S2 * M / (2 * aE)
    w_thrust = simpson(p_thrust, x=t)
    w_drag = simpson(p_drag, x=t)
    assert w_thrust + w_drag == pytest.approx(energy[-1] - energy[0], abs=0.02 * abs(w_drag))
    if days >= 5.0:
        # the throttle settles within ~3 days (the supply lifts the orbit to the balance point)
        settled = t >= 3.0 * C.SECONDS_PER_DAY
        w_t = simpson(p_thrust[settled], x=t[settled])
        w_d = simpson(p_drag[settled], x=t[settled])
        assert w_t == pytest.approx(-w_d, rel=0.05)
    assert np.all(res["W_e_W"] <= case.electric.supply_power_W + 1e-9)


@pytest.mark.parametrize("over,key", [
    ({"electric.control": "current_limit"}, "electric.current_limit_A"),
    ({"electric.control": "constant_current"}, "electric.current_set_A"),
    ({"electric.control": "station_keeping", "electric.supply_power_W": 50.0}, "electric.sk_target_km"),
    ({"electric.control": "libration_suppression", "electric.libration_limit_deg": 20.0}, "electric.control"),
    ({"electric.control": "pid"}, "electric.control"),
    ({"tether.type": "bpt"}, "tether.pv_power_W"),
    ({"tether.type": "lwt", "electric.control": "harvest", "electric.load_resistance_ohm": 10.0}, "electric.control"),
    ({"tether.type": "lwt", "tether.attitude": "lumped_mass"}, "tether.type")])
def test_law_case_errors(over, key):
    # bad input names the file, the key and the reason (CaseError, exit code 2 from the CLI)
    from edt_exudyn.errors import CaseError
    with pytest.raises(CaseError) as err:
        load_case("EM1-tape", over)
    assert key in str(err.value)


def test_the_case_checks_what_each_law_declares():
    """A law's registry entry declares the electric keys that must be positive or set; the case
    check reads that declaration (a new law is one entry, not an entry and a list in case.py)."""
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.physics.current_laws import LAWS
    from edt_exudyn.errors import CaseError
    base = {"tether.attitude": "rigid_bar", "electric.mode": "active", "electric.supply_power_W": 50.0,
            "electric.sk_target_km": 6978.0}      # a semi-major axis: 600 km up
    checked = 0
    for name, law in LAWS.items():
        for key in law.positive:
            with pytest.raises(CaseError, match=rf"electric\.{key}: must be > 0"):
                load_case("EM1-tape", dict(base, **{"electric.control": name, f"electric.{key}": 0.0}))
            checked += 1
    assert checked >= 6
