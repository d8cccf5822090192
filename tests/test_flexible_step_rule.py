"""Issue 23 item 4: generalized-alpha's default step in the centre-of-mass frame comes from the libration the
loads drive (physics/tether/step_rule.py), not a constant. No exudyn run: the rule's parts against
independent references (the chain's own linear eigenproblem, quadrature), and the case's step winning."""
import math

import numpy as np
import pytest
import scipy.linalg

from edt_exudyn import constants as C
from edt_exudyn.engine.case import load_case
from edt_exudyn.engine.flexible_driver import _step_choice, frame_step_choice
from edt_exudyn.physics.orbit import orbit_state
from edt_exudyn.physics.tether import step_rule
from edt_exudyn.physics.tether.model import tether_model
from edt_exudyn.physics.tether.relative_frame import RELATIVE_STEP_S

CHAIN = ["tether.attitude=lumped_mass", "tether.elements=20"]


def _mean_motion(y0):
    r, v = np.linalg.norm(y0[:3]), np.linalg.norm(y0[3:])
    a = 1.0 / (2.0 / r - v * v / C.MU_EARTH_M3_S2)          # vis-viva
    return math.sqrt(C.MU_EARTH_M3_S2 / a ** 3)


def _chain(model, elements):
    """Lumped masses (kg) and their distances from the system's centre of mass along the straight tether (m)."""
    le, rho_a = model.length_m / elements, model.mass_per_length_kg_m
    mass = np.r_[model.mother_mass_kg + rho_a * le / 2, np.full(elements - 1, rho_a * le), model.end_mass_kg + rho_a * le / 2]
    s = np.arange(elements + 1) * le
    return mass, s - mass @ s / mass.sum()


def _in_plane_lateral_rates(model, n, elements):
    """The chain's in-plane lateral frequencies (rad/s) about its straight radial state, tensioned by the
    gravity gradient (T_j = 3 n^2 sum_{i>j} m_i r_i): K y = omega^2 M y with K the strings' tension stiffness."""
    mass, r = _chain(model, elements)
    le = model.length_m / elements
    tension = np.array([3.0 * n * n * (mass[j + 1:] @ r[j + 1:]) for j in range(elements)])
    k = np.zeros((elements + 1, elements + 1))
    for j, t in enumerate(tension):
        k[j:j + 2, j:j + 2] += t / le * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return np.sqrt(np.abs(scipy.linalg.eigvalsh(k, np.diag(mass))))


@pytest.mark.parametrize("end_mass_kg", [1.0, 15.0])
def test_without_the_lorentz_force_the_rate_is_the_chains_libration_mode(end_mass_kg):
    """Reference: the chain's own linear eigenproblem, whose slowest non-zero in-plane mode is the rigid
    libration sqrt(3) n of the gravity-gradient dumbbell; its string modes are slower with the lighter end mass
    (the step does not follow them: docs/exudyn-notes.md). At 600 km the rule's step for it is above the cap."""
    case = load_case("EM1-tape", CHAIN + [f"tether.end_mass_kg={end_mass_kg}", "perturbations.lorentz=false"])
    model, y0 = tether_model(case), orbit_state(case)
    n = _mean_motion(y0)
    step, choice = frame_step_choice(case, model, y0)
    rates = _in_plane_lateral_rates(model, n, 20)
    assert rates[1] == pytest.approx(math.sqrt(3.0) * n, rel=1e-6)
    assert choice["libration_rate_rad_s"] == pytest.approx(rates[1], rel=1e-6)
    assert choice["lorentz_torque_scale_N_m"] == 0.0
    assert step == RELATIVE_STEP_S < math.sqrt(step_rule.PHASE_ERROR * n / rates[1] ** 3)


def test_the_lorentz_torques_rate_is_the_ohmic_current_on_the_tethers_inertia():
    """Reference: the torque of a current sigma A E_m along the tether, sum over a 4000-point chain of
    I B |r_i| ds, on the chain's sum m_i r_i^2 (not the closed forms), with E_m, B at perigee as the module says."""
    case = load_case("EM1-tape", CHAIN + ["tether.end_mass_kg=1"])
    model, y0 = tether_model(case), orbit_state(case)
    n = _mean_motion(y0)
    step, choice = frame_step_choice(case, model, y0)
    r, v = y0[:3], y0[3:]
    a = 1.0 / (2.0 / np.linalg.norm(r) - v @ v / C.MU_EARTH_M3_S2)
    h = np.linalg.norm(np.cross(r, v))
    perigee = a * (1.0 - math.sqrt(1.0 - h * h / (C.MU_EARTH_M3_S2 * a)))
    field = 2.0 * step_rule.DIPOLE_FIELD_T * (step_rule.DIPOLE_RADIUS_M / perigee) ** 3
    current = case.tether.conductivity_S_m * model.area_m2 * (h / perigee + C.OMEGA_EARTH_RAD_S * perigee) * field
    mass, dist = _chain(model, 4000)
    ds = model.length_m / 4000
    torque = current * field * ds * (np.sum(np.abs(dist)) - 0.5 * (abs(dist[0]) + abs(dist[-1])))   # trapezoid
    inertia = mass @ dist ** 2
    assert choice["lorentz_torque_scale_N_m"] == pytest.approx(torque, rel=1e-5)
    assert choice["libration_rate_rad_s"] == pytest.approx(math.sqrt(3.0 * n * n + torque / inertia), rel=1e-5)
    # the second-order phase error per orbit, (Omega h)^2 Omega / n, at the rule's level
    rate = choice["libration_rate_rad_s"]
    assert (rate * step) ** 2 * rate / n == pytest.approx(step_rule.PHASE_ERROR)
    capped = load_case("EM1-tape", CHAIN + ["tether.end_mass_kg=1", "electric.control=current_limit",
                                            "electric.current_limit_A=0.5"])
    assert frame_step_choice(capped, model, y0)[1]["lorentz_torque_scale_N_m"] == pytest.approx(
        torque * 0.5 / current, rel=1e-5)


def test_a_step_the_case_sets_wins_and_other_solvers_keep_theirs():
    case = load_case("EM1-tape", CHAIN + ["tether.end_mass_kg=1"])
    model, y0 = tether_model(case), orbit_state(case)
    assert _step_choice(case, model, object(), y0, {"step_s": 7.0, "solver": "generalized_alpha"}) == (
        7.0, {"source": "simulation.flex_step_s"})
    assert _step_choice(case, model, object(), y0, {"step_s": None, "solver": "rk44"})[0] is None
    assert _step_choice(case, model, None, y0, {"step_s": None, "solver": "generalized_alpha"})[0] is None
    assert _step_choice(case, model, object(), y0, {"step_s": None, "solver": "generalized_alpha"})[0] < RELATIVE_STEP_S


def test_a_run_takes_the_rules_step_and_says_so(capfd):
    """The default run (4-element chain, 1 kg end mass, 120 s) steps at the rule's step shortened to divide the
    60 s rows, names it in summary.json's flex_step and on the console; a case's step is taken as set."""
    from edt_exudyn.engine.simulation import run_case
    sets = {"tether.attitude": "lumped_mass", "tether.elements": 4, "tether.end_mass_kg": 1.0,
            "simulation.duration_days": 120.0 / 86400.0}
    case = load_case("EM1-tape", [f"{k}={v}" for k, v in sets.items()])
    rule_s = frame_step_choice(case, tether_model(case), orbit_state(case))[0]
    step = run_case("EM1-tape", sets).summary["flex_step"]
    assert step["source"].startswith("centre-of-mass frame rule") and step["rule_step_s"] == pytest.approx(rule_s)
    assert step["step_s"] == pytest.approx(60.0 / math.ceil(60.0 / rule_s)) and step["step_s"] < RELATIVE_STEP_S
    assert f"generalized-alpha at {step['step_s']:.3g} s in the centre-of-mass frame" in capfd.readouterr().err
    set_step = run_case("EM1-tape", dict(sets, **{"simulation.flex_step_s": 6.0})).summary["flex_step"]
    assert set_step == {"source": "simulation.flex_step_s", "step_s": 6.0}
