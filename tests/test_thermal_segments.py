"""The tether thermal model on the rigid bar and under Radau (physics/kernels/thermal_loop.py, docs/models.md).

References, each independent of the code under test:
- the ALV thermal run (tests/test_thermal.py checks it against its analytic laws): the rigid bar locked at
  zero libration is the ALV tether, so its temperatures and orbit equal the ALV run's;
- the radiative balance alpha S w sin(angle to the Sun) = eps sigma p T^4 of the bar's own direction, with
  the direction written here from the libration angles' definition (physics/kernels/attitude_rigid_bar.py, its docstring:
  d = cos(phi) cos(theta) e_r + cos(phi) sin(theta) e_t + sin(phi) e_n), and the Earth's albedo and
  infrared on that direction from scipy's dblquad over the Earth's disc;
- RK4 at 5 s steps for Radau's end temperature (two integrators of the same split equations).
"""
import math

import numpy as np
import pytest
from scipy.integrate import dblquad

from edt_exudyn import load_case
from edt_exudyn.engine.forces import compose
from edt_exudyn.engine.propagator import propagate
from edt_exudyn.engine.simulation import initial_state
from edt_exudyn.physics.kernels import layout as L
from edt_exudyn.physics.kernels.shadow import EARTH_RADIUS_M, sun_position_m
from edt_exudyn.physics.kernels.thermal_loop import advance_temperature, heat_input, tether_axis
from edt_exudyn.physics.rigid_bar import STATE_SCALE_M

SIGMA_SB = 5.670374419e-8
AU = 149597870700.0


def _em1(attitude, **over):
    sets = {"tether.attitude": attitude, "simulation.duration_days": 0.07, "simulation.output_step_s": 60.0,
            "simulation.integrator": "rk4", "simulation.step_s": 20.0, "tether.thermal": True}
    sets.update(over)
    return load_case("PER1", sets)


def test_rigid_bar_locked_at_zero_libration_equals_the_alv_thermal_run():
    bar, alv = _em1("rigid_bar"), _em1("alv")
    bb = list(compose(bar))
    bb[L.BLK_ATTITUDE] = bb[L.BLK_ATTITUDE].copy()
    bb[L.BLK_ATTITUDE][L.ATT_LOCKED] = 1.0
    t_bar = propagate(initial_state(bar), tuple(bb), bar.simulation)
    t_alv = propagate(initial_state(alv), compose(alv), alv.simulation)
    assert t_bar.success and t_alv.success
    T_bar, T_alv = t_bar.y[:, 10], t_alv.y[:, 6]
    assert np.ptp(T_alv) > 100.0                       # sun and eclipse: the test is not of a constant
    # the bar's Earth view integral is the quadrature for any direction, the vertical's the closed form:
    # they agree to ~1e-13 on the vertical, which is all that separates the two runs
    np.testing.assert_allclose(T_bar, T_alv, rtol=1e-11)
    np.testing.assert_allclose(t_bar.y[:, 0:6], t_alv.y[:, 0:6], rtol=0, atol=1e-6)


def _bar_direction(y, sign):
    """d from the libration angles' definition (attitude_rigid_bar.py's docstring), in numpy."""
    r, v = y[0:3], y[3:6]
    er = r / np.linalg.norm(r)
    en = np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    et = np.cross(en, er)
    theta, phi = y[6] / STATE_SCALE_M, y[7] / STATE_SCALE_M
    return sign * (math.cos(phi) * math.cos(theta) * er + math.cos(phi) * math.sin(theta) * et + math.sin(phi) * en)


def _view_integral(r, u):
    """(1/pi) int over the Earth's disc of sin(angle to u) dOmega, by scipy's dblquad."""
    nad = -r / np.linalg.norm(r)
    e1 = np.cross(nad, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(nad, e1)
    rho = math.asin(EARTH_RADIUS_M / np.linalg.norm(r))

    def integrand(beta, psi):
        d = math.cos(psi) * nad + math.sin(psi) * (math.cos(beta) * e1 + math.sin(beta) * e2)
        return math.sqrt(max(0.0, 1.0 - float(d @ u) ** 2)) * math.sin(psi)
    return dblquad(integrand, 0.0, rho, 0.0, 2.0 * math.pi, epsabs=1e-10)[0] / math.pi


@pytest.mark.parametrize("angles_deg", [(0.0, 0.0), (35.0, 0.0), (0.0, -50.0), (70.0, 25.0)])
def test_each_orientation_reaches_its_own_radiative_balance(angles_deg):
    case = _em1("rigid_bar", **{"tether.shadow": "none"})
    blocks = list(compose(case))
    th = blocks[L.BLK_THERMAL].copy()
    th[L.TH_RESISTANCE_REF] = 0.0                      # no Joule heat: the radiative balance alone
    blocks[L.BLK_THERMAL] = th
    blocks = tuple(blocks)
    y = initial_state(case)
    y[6], y[7] = (math.radians(a) * STATE_SCALE_M for a in angles_deg)
    t_s = 4321.0
    r = y[0:3]
    u = _bar_direction(y, case_sign(case))
    np.testing.assert_allclose(tether_axis(y, blocks)[0], u, rtol=0, atol=1e-14)
    sun = np.array(sun_position_m(th[L.TH_JD0] + t_s / 86400.0))
    to_sun = (sun - r) / np.linalg.norm(sun - r)
    S = 1360.8 * (AU / np.linalg.norm(sun - r)) ** 2
    w, p = case.tether.width_m, 2.0 * (case.tether.width_m + case.tether.thickness_m)
    alpha, eps = case.tether.absorptivity, case.tether.emissivity
    G = _view_integral(r, u)
    cos_zenith = max(0.0, float(r @ sun) / (np.linalg.norm(r) * np.linalg.norm(sun)))
    Q = alpha * S * w * math.sqrt(1.0 - float(u @ to_sun) ** 2) + (alpha * 0.30 * S * cos_zenith + eps * 237.0) * w * G
    assert heat_input(t_s, y, 300.0, blocks) == pytest.approx(Q, rel=1e-4)
    # the loop's update at this state, from cold, in steps far above the tape's ~100 s time constant
    i = int(th[L.TH_INDEX])
    y[i], y[i + 1] = 150.0, -1.0
    y[i + 1] = heat_input(t_s, y, y[i], blocks)
    for _ in range(40):
        assert advance_temperature(t_s, 1800.0, y, blocks)
    assert y[i] == pytest.approx((Q / (eps * SIGMA_SB * p)) ** 0.25, rel=3e-5)


def test_orientations_differ_by_their_sun_angle():
    # the same state with the bar along the Sun's rays (no direct sunlight) is colder than broadside
    case = _em1("rigid_bar", **{"tether.shadow": "none"})
    blocks = compose(case)
    y = initial_state(case)
    q = []
    for theta in np.radians(np.arange(-90.0, 91.0, 15.0)):
        y[6] = theta * STATE_SCALE_M
        q.append(heat_input(0.0, y, 300.0, blocks))
    assert max(q) / min(q) > 1.5


def case_sign(case):
    return 1.0 if case.tether.deployment == "up" else -1.0


@pytest.mark.parametrize("days", [0.03, 0.07])        # ends in eclipse (cooling) and in sunlight
def test_radau_steps_the_temperature_as_fine_rk4_does(days):
    # the state after the last step (rows inside a step carry the step's start temperature); the rigid
    # bar, whose Radau and RK4 loops the suite compiles anyway (tests/test_bit_identical.py, test_rigid_bar.py)
    from edt_exudyn.engine.attitude import integrated_state
    from edt_exudyn.engine.context import build_context
    from edt_exudyn.engine.propagator import PointMassStepper

    end = {}
    for method, extra in (("rk4", {"simulation.step_s": 5.0}), ("radau", {})):
        case = load_case("EM1-tape", dict({"simulation.duration_days": days, "tether.thermal": True,
                                           "tether.shadow": "cylindrical", "tether.attitude": "rigid_bar",
                                           "simulation.integrator": method}, **extra))
        stepper = PointMassStepper(integrated_state(case), build_context(case).blocks, case.simulation, -np.inf)
        while stepper.t_s < case.simulation.duration_s:
            stepper.advance(case.simulation.duration_s, 10 ** 9)
        end[method] = stepper.method.y.copy()
    assert end["rk4"].size == 12
    # the split's error at RK4's 5 s steps and Radau's adaptive ones: well below the 0.7 K DOP853 shows
    assert end["radau"][10] == pytest.approx(end["rk4"][10], abs=0.2)


def test_rigid_bar_run_columns_follow_the_bar_temperature():
    # a whole run (recorder included): the rows' current is the accurate shooting solver's at the
    # conductivity of the row's temperature, along the bar's own E_m
    from edt_exudyn.engine.simulation import run_case
    from edt_exudyn.physics.electrical import TetherGeometry, hardware_of, solve_straight

    over = {"tether.attitude": "rigid_bar", "tether.thermal": True, "tether.libration_inplane_deg": 20.0,
            "simulation.duration_days": 0.05, "simulation.output_step_s": 120.0, "simulation.integrator": "rk4",
            "simulation.step_s": 20.0}
    result = run_case("EM1-tape", over)
    c = result.columns
    assert result.summary["status_code"] >= 0
    T = c["T_tether_mean_K"]
    assert np.all(np.isfinite(T)) and np.ptp(T) > 100.0
    assert np.array_equal(c["T_tether_min_K"], T) and np.array_equal(c["T_tether_max_K"], T)
    case = load_case("EM1-tape", over)
    t = case.tether
    hw = hardware_of(case)
    for k in range(0, T.size, 7):
        sigma = t.conductivity_S_m / (1.0 + t.resistivity_coefficient_K * (T[k] - t.conductivity_reference_K))
        ref = solve_straight(c["Em_V_m"][k], c["ne_m3"][k], hw,
                             TetherGeometry.tape(t.width_m, t.thickness_m, t.length_m, sigma))
        assert c["I_C_A"][k] == pytest.approx(ref.I_C_A * c["current_on"][k], rel=2e-3, abs=1e-6)
        assert c["R_tether_ohm"][k] == pytest.approx(t.length_m / (sigma * t.width_m * t.thickness_m), rel=1e-12)
