"""Issue 23 item 4: the flexible tether relative to a non-rotating frame on its centre of mass
(``simulation.flex_frame = "com_relative"``, physics/tether/relative_frame.py).

References: the package's compiled point-mass propagator (the ALV run, DOP853 at rtol 1e-10) for the
centre of mass of a short, stiff tether; Newton's third law (the relative loads sum to zero, so
sum m_i x_i stays at the frame's origin); Newton's gravity summed point by point for the relative
loads; the inertial formulation (exudyn's own coordinates, generalized-alpha at 0.5 s) for the
relative one on a short span; the conservation of energy without dissipative loads; and that a run is a
function of its case (not of the wall-time chunks it was cut into).
"""
import math

import numpy as np
import pytest

from edt_exudyn.engine.case import load_case
from edt_exudyn.engine.context import build_context
from edt_exudyn.engine.flexible_driver import frame_step_choice, run_flexible
from edt_exudyn.engine.flexible_solver import simulate
from edt_exudyn.engine.simulation import initial_state, run_case
from edt_exudyn.errors import CaseError
from edt_exudyn.physics.kernels.status import STATUS_INCONSISTENT
from edt_exudyn.physics.tether.model import build_case_system, tether_model
from edt_exudyn.physics.tether.relative_frame import (FRAME_COM_TOLERANCE_M, RELATIVE_STEP_S, check_frame,
                                                      relative_generalized)

RELATIVE = "simulation.flex_frame=com_relative"


def _case(*sets):
    return load_case("EM1-tape", ["tether.attitude=lumped_mass", *sets])


def test_a_short_stiff_tether_in_the_frame_follows_the_point_mass_run():
    """A 100 m, 2-element chain (its gravity gradient moves its centre of mass by ~1e-4 m here) with the
    gravity only (harmonics 4 x 4) against the ALV run over 0.05 days: the issue asks for 1 m."""
    sets = ["perturbations.lorentz=false", "simulation.duration_days=0.05", "simulation.output_step_s=480"]
    alv = run_case("EM1-tape", sets)
    assert alv.summary["success"]
    case = _case(*sets, RELATIVE, "tether.length_m=100", "tether.elements=2")
    traj = run_flexible(build_context(case), initial_state(case))
    assert traj.success, traj.message
    assert traj.run.step_s == pytest.approx(RELATIVE_STEP_S)
    alv_r = np.c_[alv.columns["x_m"], alv.columns["y_m"], alv.columns["z_m"]]
    assert alv_r.shape == traj.run.cm_position_m.shape
    assert np.max(np.linalg.norm(traj.run.cm_position_m - alv_r, axis=1)) < 0.05


def test_the_tethers_centre_of_mass_stays_at_the_frames_origin():
    """Full loads (Lorentz force, harmonics), 10-element chain, 1800 s: at every sample the centre of
    mass from exudyn's nodes equals the separately integrated frame origin (sum m_i x_i = 0)."""
    case = _case(RELATIVE)
    ctx = build_context(case)
    model, mbs, handles, loads = build_case_system(case, ctx.blocks, initial_state(case))
    offsets = []

    def record(sample):
        offsets.append(float(np.linalg.norm(sample.cm_position_m - handles.frame.position)))
    run = simulate(mbs, handles, 1800.0, 300.0, callback=record, solver="generalized_alpha")
    assert run.stop_reason == "duration"
    assert len(offsets) == 7
    assert max(offsets) < 1e-6


def test_relative_and_inertial_formulations_agree_on_a_short_span():
    """The same case (10-element chain, full loads, the current ramped over 300 s and the string modes
    damped as in PER1-flexible) over 1080 s: the relative frame at its default step against the
    inertial one at 0.5 s (whose own orbit error, ~0.25 m here, is most of the difference)."""
    runs = []
    for frame in ("inertial", "com_relative"):
        case = _case(f"simulation.flex_frame={frame}", "simulation.duration_days=0.0125",
                     "simulation.output_step_s=60", "electric.current_ramp_s=300", "tether.lateral_damping_ratio=0.2")
        runs.append(run_flexible(build_context(case), initial_state(case)))
    inertial, relative = (t.run for t in runs)
    assert all(t.success for t in runs), [t.message for t in runs]
    case = _case("simulation.flex_frame=com_relative", "electric.current_ramp_s=300")
    rule_s = frame_step_choice(case, tether_model(case), initial_state(case))[0]     # step_rule.py
    assert inertial.step_s == pytest.approx(0.5) and relative.step_s == pytest.approx(60.0 / math.ceil(60.0 / rule_s))
    assert np.max(np.linalg.norm(relative.cm_position_m - inertial.cm_position_m, axis=1)) < 0.5
    assert runs[1].consistency.max_deviation_m < runs[0].consistency.max_deviation_m     # vs the point-mass orbit
    assert np.max(np.abs(relative.libration_inplane_deg - inertial.libration_inplane_deg)) < 0.01
    assert np.max(np.abs(relative.tension_N - inertial.tension_N)) < 0.1 * np.max(inertial.tension_N)


def test_the_relative_loads_are_the_tidal_gravity_about_the_mean():
    """Three points on one block each: the relative loads are m_i (g(x_i) - sum_j m_j g(x_j) / M)
    (Newton's gravity point by point), and they sum to zero."""
    mu = 3.986004418e14
    x = np.array([[6.978e6, 0.0, 0.0], [6.979e6, 300.0, -20.0], [6.9795e6, 700.0, 10.0]])
    mass = np.array([500.0, 2.0, 15.0])
    g = -mu * x / np.linalg.norm(x, axis=1, keepdims=True) ** 3
    expected = mass[:, None] * (g - mass @ g / mass.sum())
    out, a_cm = relative_generalized(np.zeros(9), x.reshape(-1), np.zeros((3, 3)), np.eye(3), mass, mass,
                                     np.arange(3), mu)
    np.testing.assert_allclose(a_cm, mass @ g / mass.sum(), rtol=1e-14)
    np.testing.assert_allclose(out.reshape(3, 3), expected, rtol=1e-9, atol=1e-12)
    assert np.linalg.norm(out.reshape(3, 3).sum(axis=0)) < 1e-9


def test_a_centre_of_mass_off_the_frame_origin_is_stopped_and_named():
    class Frame:
        position = np.array([7e6, 0.0, 0.0])
    assert check_frame(Frame, Frame.position + [0.0, 0.5 * FRAME_COM_TOLERANCE_M, 0.0], 60.0) is None
    status, message = check_frame(Frame, Frame.position + [0.0, 0.01, 0.0], 60.0)
    assert status == STATUS_INCONSISTENT
    assert "centre-of-mass frame" in message and "t = 60 s" in message


def test_the_frame_key_is_checked():
    with pytest.raises(CaseError, match="flex_frame"):
        load_case("EM1-tape", ["simulation.flex_frame=rotating"])


@pytest.mark.parametrize("attitude", ["ancf", "lumped_mass"])
def test_the_energy_of_a_librating_tether_without_dissipation_is_conserved_in_the_frame(monkeypatch, attitude):
    """Central gravity only, no Lorentz force, no drag, no material or lateral damping, a circular orbit and
    10 deg of in-plane libration, one orbit in the frame at its 20 s step: the whole system's energy
    (kinetic + Newton's potential -mu m / r at the load points + elastic) is a constant of the motion. The
    libration trades ~0.6 I n^2 between the internal and the orbital energy; the total stays within
    0.01 I n^2 (measured 2.3e-4 for ANCF, 1e-5 inertially at 0.5 s). The frame's inertial load on ANCF's
    slope coordinates must be the consistent one (interpolation^T m): lumped on the positions alone, the
    run rang up to 11,000 I n^2 within 600 s and stopped on the energy guard."""
    import edt_exudyn.engine.flexible_driver as D
    rows = []
    original = D.internal_energy_ratio

    def spy(x, v, mass, tension_N, element_length_m, axial_stiffness_N, mean_motion):
        mu = 3.986004418e14
        energy = (0.5 * float(mass @ np.einsum("ij,ij->i", v, v)) - mu * float(np.sum(mass / np.linalg.norm(x, axis=1)))
                  + 0.5 * element_length_m / axial_stiffness_N * float(np.sum(np.square(tension_N))))
        offset = x - (mass / mass.sum()) @ x
        i_n2 = float(mass @ np.einsum("ij,ij->i", offset, offset)) * mean_motion ** 2
        rows.append((original(x, v, mass, tension_N, element_length_m, axial_stiffness_N, mean_motion), energy, i_n2))
        return rows[-1][0]
    monkeypatch.setattr(D, "internal_energy_ratio", spy)
    res = run_case("EM1-tape", {"tether.attitude": attitude, "simulation.flex_frame": "com_relative",
                                "simulation.duration_days": 6000.0 / 86400, "simulation.output_step_s": 600.0,
                                "perturbations.gravity": "kepler", "perturbations.lorentz": False,
                                "environment.enabled": False, "orbit.eccentricity": 0.0,
                                "tether.libration_inplane_deg": 10.0, "tether.damping_ratio": 0.0})
    assert res.summary["success"], res.summary["stop_reason"]
    ratio, energy, i_n2 = (np.array([r[k] for r in rows]) for k in range(3))
    assert ratio.size == 11 and np.ptp(ratio) > 0.4              # the libration really trades energy
    assert np.max(np.abs(energy - energy[0])) < 0.01 * i_n2[0]


def test_an_ancf_run_in_the_frame_does_not_depend_on_its_wall_time_chunks(monkeypatch):
    """A run is a function of its case: EM1-tape's 10 ANCF elements in the frame (current on at once, where
    ~1 generalized-alpha step in 10 fails and is taken again shorter), 1200 s, once with the run driver's
    chunks as fast as it likes and once with one step per chunk: the same rows, bit for bit (the chunks
    had moved exudyn's time grid: 1.7 mm and 12 mm of centre of mass apart after 1200 s)."""
    import edt_exudyn.engine.run_driver as RD
    case = load_case("EM1-tape", ["tether.attitude=ancf", RELATIVE, "simulation.duration_days=0.0138889",
                                  "simulation.output_step_s=600"])
    runs = []
    for chunk_wall_s in (RD.CHUNK_WALL_S, 0.0):
        monkeypatch.setattr(RD, "CHUNK_WALL_S", chunk_wall_s)
        traj = run_flexible(build_context(case), initial_state(case))
        assert traj.success, traj.message
        runs.append(traj.run)
    np.testing.assert_array_equal(runs[0].positions_m, runs[1].positions_m)
    np.testing.assert_array_equal(runs[0].cm_position_m, runs[1].cm_position_m)
