"""Deorbit physics of the point-mass path: the drag-only decay against King-Hele's law, the
work of the Lorentz force against the loss of orbital energy, and the inclination trend
of the tape tether's deorbit (physics: E_m and the useful force drop as the orbit tilts
away from the magnetic equator)."""
import math

import numpy as np
import pytest

import edt_exudyn as edt
from edt_exudyn import constants as C

MU = C.MU_EARTH_M3_S2


def orbit_means(res, col, n_orbits=1):
    """Means of ``col`` over the first and last whole orbits, and the times of their centres."""
    t = res["t_s"]
    period = 2 * math.pi * math.sqrt(res["a_m"][0] ** 3 / MU)
    first = t < n_orbits * period
    last = t > t[-1] - n_orbits * period
    return res[col][first].mean(), res[col][last].mean(), t[first].mean(), t[last].mean()


def test_drag_only_decay_matches_king_hele():
    # Reference: King-Hele, Theory of satellite orbits in an atmosphere: for a circular orbit
    # da/dt = -rho (C_D A/m) sqrt(mu a) F, with F = (1 - omega_E r cos i / v)^2 the factor of
    # the co-rotating air; rho is the run's own density along the orbit (an input here)
    sets = {"perturbations.lorentz": False, "perturbations.drag": True, "orbit.altitude_km": 350.0,
            "orbit.eccentricity": 0.0, "simulation.duration_days": 1.0, "simulation.output_step_s": 30.0,
            "simulation.stop_altitude_km": 0.0}
    res = edt.run_case("PER1", sets)
    a0, a1, t0, t1 = orbit_means(res, "a_m")
    rate = (a1 - a0) / (t1 - t0)
    a = 0.5 * (a0 + a1)
    inc = math.radians(60.0)
    v = math.sqrt(MU / a)
    wind = (1 - C.OMEGA_EARTH_RAD_S * a * math.cos(inc) / v) ** 2
    b = res.case["satellite.drag_coefficient"] / res.case["satellite.ballistic_coefficient_kg_m2"]
    king_hele = -np.mean(res["rho_kg_m3"]) * b * math.sqrt(MU * a) * wind
    assert rate == pytest.approx(king_hele, rel=0.2)


def test_lorentz_work_equals_energy_loss():
    # Reference: the work-energy theorem. With a zonal (J2) field the specific energy
    # v^2/2 - U is conserved by gravity, so its change equals the integral of F.v/m
    sets = {"perturbations.gravity": "j2", "perturbations.drag": False, "simulation.duration_days": 0.25,
            "simulation.output_step_s": 10.0, "simulation.stop_altitude_km": 0.0}
    res = edt.run_case("PER1", sets)
    r = np.column_stack([res["x_m"], res["y_m"], res["z_m"]])
    v = np.column_stack([res["vx_m_s"], res["vy_m_s"], res["vz_m_s"]])
    F = np.column_stack([res["Fx_N"], res["Fy_N"], res["Fz_N"]])
    rn = np.linalg.norm(r, axis=1)
    U = MU / rn * (1 - C.J2_EGM96 * (C.R_EARTH_M / rn) ** 2 * 0.5 * (3 * (r[:, 2] / rn) ** 2 - 1))
    energy = 0.5 * np.sum(v * v, axis=1) - U
    power = np.sum(F * v, axis=1) / res.case["satellite.mass_kg"]
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(res["t_s"]))])
    assert np.all(power <= 1e-12)            # passive mode: the force always drags
    assert work[-1] < 0
    np.testing.assert_allclose(energy - energy[0], work, atol=2e-3 * abs(work[-1]))


def test_tape_deorbit_time_grows_with_inclination():
    # shortened: the time to lose 60 km of perigee altitude (565 -> 505 km)
    days = {}
    for inc in (0.0, 45.0, 80.0):
        res = edt.run_case("PER1", {"orbit.inclination_deg": inc, "simulation.stop_altitude_km": 505.0,
                                    "simulation.duration_days": 60.0, "simulation.output_step_s": 3600.0})
        assert res.summary["stop_reason"].startswith("altitude")
        days[inc] = res.summary["deorbit_days"]
    assert days[0.0] < days[45.0] < days[80.0]
