"""Tests of edt_exudyn/physics/tether (builder.py, loads.py, solve.py): the flexible tether on exudyn.

Each test names its independent reference: a conservation law, a point-mass orbit integrated
here with scipy's DOP853, linear libration theory, the static gravity-gradient tension derived
here, finite differences of the J2 potential, exudyn's own eigenvalues, or the other
discretisation.
"""
import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from edt_exudyn import constants
from edt_exudyn.physics.gravity import gravity_block
from edt_exudyn.physics.tether.builder import FlexibleTetherModel, build
from edt_exudyn.engine.flexible_solver import (TetherDestroyedError, max_axial_frequency_rad_s, simulate,
                                     stable_step_s)

MU = constants.MU_EARTH_M3_S2
A_600 = constants.R_EARTH_M + 600e3
ORBIT_S = 2 * np.pi * np.sqrt(A_600**3 / MU)
N_ORBIT = 2 * np.pi / ORBIT_S

# A short tether with a 10x slower axial wave than aluminium (E = 0.7 GPa), so that an orbit
# takes ~70k explicit steps. Orbit, libration and J2 do not depend on EA as long as the axial
# frequency (0.5 rad/s) stays far above the orbital one (1.1e-3 rad/s).
SOFT = dict(mother_mass_kg=500.0, end_mass_kg=15.0, length_m=200.0, area_m2=1e-6,
            youngs_modulus_Pa=7e8, elements=4)
# The benchmark tape: 2 km x 2 cm x 50 um aluminium, EA = 7e4 N.
TAPE = dict(mother_mass_kg=500.0, end_mass_kg=15.0, length_m=2000.0, area_m2=1e-6, elements=4)


def circular_state(inc_deg=0.0):
    v = np.sqrt(MU / A_600)
    i = np.radians(inc_deg)
    return np.array([A_600, 0.0, 0.0]), v * np.array([0.0, np.cos(i), np.sin(i)])


def point_mass_orbit(r0, v0, times, accel):
    """Reference orbit: DOP853 at tight tolerances, sampled at ``times``."""
    def rhs(t, y):
        return np.r_[y[3:], accel(t, y[:3])]
    sol = solve_ivp(rhs, (times[0], times[-1]), np.r_[r0, v0], method="DOP853",
                    rtol=1e-13, atol=1e-7, t_eval=times)
    assert sol.success
    return sol.y[:3].T


def kepler(t, r):
    return -MU * r / np.linalg.norm(r) ** 3


def zero_crossing_period(t, x):
    """Period from the mean spacing of successive zero crossings (linear interpolation)."""
    i = np.nonzero(np.sign(x[:-1]) != np.sign(x[1:]))[0]
    crossings = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    assert crossings.size >= 3
    return 2.0 * np.mean(np.diff(crossings))


@pytest.fixture(scope="module")
def orbit_run():
    """One orbit of the soft chain, central gravity only, no damping, 10 deg in-plane libration."""
    model = FlexibleTetherModel(**SOFT)
    r0, v0 = circular_state()
    mbs, handles = build(model, r0, v0, libration_deg=(10.0, 0.0))
    return model, r0, v0, simulate(mbs, handles, ORBIT_S, 20.0)


def test_energy_and_angular_momentum_are_conserved(orbit_run):
    # Reference: conservation laws of the undamped system (central gravity, springs), computed
    # here from the sampled state with the model's lumping: interior points rho A Le, bodies
    # m + rho A Le / 2. The bodies' spin is constant (no torque: attachments at the centres of
    # mass) and left out. Measured over the orbit: energy within 9e-4 J of -1.47e10 J
    # (6e-14; the libration's kinetic energy is ~0.03 J, the elastic one 2e-5 J), angular
    # momentum within 2.3e-14.
    model, _, _, run = orbit_run
    le, rho_a = model.element_length_m, model.mass_per_length_kg_m
    inner = np.full(model.elements - 1, rho_a * le)
    bodies = np.array([model.mother_mass_kg, model.end_mass_kg]) + rho_a * le / 2
    r = np.concatenate([run.body_positions_m, run.positions_m[:, 1:-1]], axis=1)
    v = np.concatenate([run.body_velocities_m_s, run.velocities_m_s[:, 1:-1]], axis=1)
    m = np.r_[bodies, inner]
    kinetic = 0.5 * np.einsum("k,tki->t", m, v * v)
    potential = -MU * np.einsum("k,tk->t", m, 1.0 / np.linalg.norm(r, axis=2))
    stretch = np.linalg.norm(np.diff(run.positions_m, axis=1), axis=2) - le
    elastic = 0.5 * model.axial_stiffness_N / le * np.sum(np.clip(stretch, 0.0, None) ** 2, axis=1)
    energy = kinetic + potential + elastic
    momentum = np.einsum("k,tki->ti", m, np.cross(r, v))
    assert np.ptp(energy) / abs(energy[0]) < 1e-12
    assert np.max(np.linalg.norm(momentum - momentum[0], axis=1)) / np.linalg.norm(momentum[0]) < 2e-13
    assert np.ptp(run.libration_inplane_deg) > 15.0   # the tether did librate


def test_centre_of_mass_follows_kepler_orbit(orbit_run):
    # Reference: a point mass integrated with DOP853 (rtol 1e-13). The gravity-gradient
    # departure of a 200 m system is a few mm; what remains is Velocity Verlet's O(h^2) error
    # (h = 0.085 s, the soft tether's stable step). Measured: 0.12 m after one orbit.
    _, r0, v0, run = orbit_run
    reference = point_mass_orbit(r0, v0, run.time_s, kepler)
    error = np.linalg.norm(run.cm_position_m - reference, axis=1)
    assert error.max() < 0.5


@pytest.mark.parametrize("discretisation, deployment",
                         [("lumped_mass", "up"), ("ancf", "up"), ("lumped_mass", "down")])
def test_small_librations_follow_linear_theory(discretisation, deployment):
    # Reference: linearised libration of a rigid dumbbell in a circular orbit: in-plane
    # omega = sqrt(3) n, out-of-plane omega = 2 n (e.g. Beletsky & Levin 1993). Measured with
    # 3 deg each, both discretisations: in-plane +0.17 %, out-of-plane +0.25 %.
    model = FlexibleTetherModel(**SOFT, discretisation=discretisation, deployment=deployment)
    mbs, handles = build(model, *circular_state(), libration_deg=(3.0, 3.0))
    run = simulate(mbs, handles, 1.5 * ORBIT_S, 10.0)
    radius = np.linalg.norm(run.body_positions_m[0], axis=1)
    assert (radius[1] > radius[0]) == (deployment == "up")
    assert run.libration_inplane_deg[0] == pytest.approx(3.0)
    assert run.libration_outplane_deg[0] == pytest.approx(3.0)
    inplane = zero_crossing_period(run.time_s, run.libration_inplane_deg)
    outplane = zero_crossing_period(run.time_s, run.libration_outplane_deg)
    assert inplane == pytest.approx(ORBIT_S / np.sqrt(3.0), rel=0.01)
    assert outplane == pytest.approx(ORBIT_S / 2.0, rel=0.01)


def static_stretch_m(model):
    """Static gravity-gradient stretch on the local vertical of a circular orbit, derived here.

    A point at distance x from the centre of mass along the vertical feels 3 n^2 x (gravity
    gradient 2 n^2 x plus centrifugal n^2 x). The tension at arc s is that pull summed over
    everything beyond s: T(s) = 3 n^2 [m_end (L - s_c) + rho A int_s^L (s' - s_c) ds'], and the
    stretch is int_0^L T / EA ds.
    """
    big_l, rho_a = model.length_m, model.mass_per_length_kg_m
    s_c = (model.end_mass_kg * big_l + rho_a * big_l**2 / 2) / model.total_mass_kg
    def tension(s):
        return 3 * N_ORBIT**2 * (model.end_mass_kg * (big_l - s_c)
                                 + rho_a * quad(lambda u: u - s_c, s, big_l)[0])
    return quad(tension, 0.0, big_l)[0] / model.axial_stiffness_N


def test_gravity_gradient_stretch_matches_static_estimate():
    # Reference: static_stretch_m above. Started unstretched, the axially damped tether settles
    # on its static length: measured 0.16 % above the 3.26 mm estimate.
    model = FlexibleTetherModel(**TAPE, prestretch=False, axial_damping_ratio=0.3)
    mbs, handles = build(model, *circular_state())
    run = simulate(mbs, handles, 200.0, 5.0)
    expected = static_stretch_m(model)
    assert 3e-3 < expected < 4e-3
    assert run.tether_length_m[0] == pytest.approx(model.length_m, abs=1e-9)
    assert run.tether_length_m[-1] - model.length_m == pytest.approx(expected, rel=0.01)


@pytest.mark.parametrize("discretisation", ["lumped_mass", "ancf"])
def test_prestretch_starts_at_static_length(discretisation):
    # Reference: static_stretch_m. With the builder's pre-stretch and no damping the length
    # stays at the static value: measured within 0.6 % (chain, whose end half-segments are
    # lumped on the bodies) and 0.05 % (ANCF) of the stretch over 100 s.
    model = FlexibleTetherModel(**TAPE, discretisation=discretisation)
    mbs, handles = build(model, *circular_state())
    run = simulate(mbs, handles, 100.0, 1.0)
    stretch = run.tether_length_m - model.length_m
    assert np.max(np.abs(stretch - static_stretch_m(model))) < 0.03 * static_stretch_m(model)


def test_chain_and_ancf_agree_on_tension_and_libration():
    # Reference: the other discretisation (same tether, 4 elements each; ANCF tension recovered
    # from the elements' nodal forces, tension.element_tensions). Measured:
    # libration within 4e-7 deg, mean tensions within 0.025 %.
    runs = {}
    for discretisation in ("lumped_mass", "ancf"):
        model = FlexibleTetherModel(**SOFT, discretisation=discretisation)
        mbs, handles = build(model, *circular_state(), libration_deg=(5.0, 2.0))
        runs[discretisation] = simulate(mbs, handles, 3000.0, 10.0)
    chain, ancf = runs["lumped_mass"], runs["ancf"]
    assert np.max(np.abs(chain.libration_inplane_deg - ancf.libration_inplane_deg)) < 0.02
    assert np.max(np.abs(chain.libration_outplane_deg - ancf.libration_outplane_deg)) < 0.02
    assert np.allclose(chain.tension_N.mean(axis=0), ancf.tension_N.mean(axis=0), rtol=5e-3)
    assert chain.tension_max_N == pytest.approx(ancf.tension_max_N, rel=0.05)


def _elastic_energy_J(positions, slopes, model, order=8):
    """int EA/2 (|r'| - 1)^2 ds over every element of the cubic Hermite cable (Gauss, ``order``)."""
    le, total = model.element_length_m, 0.0
    xg, wg = np.polynomial.legendre.leggauss(order)
    for x, w in zip((xg + 1) / 2, wg / 2):
        r_s = ((6 * x - 6 * x**2) / le * (positions[1:] - positions[:-1]) + (1 - 4 * x + 3 * x**2) * slopes[:-1]
               + (3 * x**2 - 2 * x) * slopes[1:])
        total += w * le * 0.5 * model.axial_stiffness_N * np.sum((np.linalg.norm(r_s, axis=1) - 1.0) ** 2)
    return total


def test_ancf_tension_is_the_force_the_elements_put_on_their_nodes():
    # Reference: central finite differences of the cable's elastic energy. The force element k
    # puts on node k+1 is -dU_k/dr_{k+1}; along the node's tangent it is the element's tension.
    # A bowed 4-element tape (radius 1.5 km) at orbital coordinates, a stretch of 1e-6 and random
    # slope lengths of +-3e-6 (the size of the interpolation's locking error, tension.py): the
    # recovered forces match the derivative to 1e-4 N.
    from edt_exudyn.physics.tether.tension import element_tensions
    model = FlexibleTetherModel(**TAPE)
    rng = np.random.default_rng(7)
    radius, centre = 1500.0, np.array([A_600, 0.0, 0.0])
    angle = np.linspace(0.0, model.length_m / radius, model.elements + 1)
    stretch = 1.0 + 1e-6
    positions = centre + radius * stretch * np.c_[np.sin(angle), 1.0 - np.cos(angle), np.zeros_like(angle)]
    slopes = (stretch + rng.uniform(-3e-6, 3e-6, angle.size))[:, None] * np.c_[np.cos(angle), np.sin(angle),
                                                                                np.zeros_like(angle)]
    still = np.zeros_like(positions)
    recovered = element_tensions(positions, slopes, still, still, model)
    tangent = slopes / np.linalg.norm(slopes, axis=1)[:, None]
    h = 1e-4    # m: the energy's round-off at 7e6 m coordinates stays below 1e-9 of the difference
    for k in range(model.elements):
        ends = []
        for node, sign in ((k, -1.0), (k + 1, 1.0)):
            def element_energy(shift):
                p = positions[k:k + 2].copy()
                p[node - k] += shift * tangent[node]
                return _elastic_energy_J(p, slopes[k:k + 2], model)
            ends.append(sign * (element_energy(h) - element_energy(-h)) / (2 * h))
        assert recovered[k] == pytest.approx(np.mean(ends), abs=1e-4)


def j2_potential(r):
    """Potential (m^2/s^2, U = mu/r [1 - J2 (R/r)^2 P2(z/r)]), Vallado eq. 8-17."""
    rn = np.linalg.norm(r)
    p2 = 1.5 * (r[2] / rn) ** 2 - 0.5
    return MU / rn * (1.0 - constants.J2_EGM96 * (constants.R_EARTH_M / rn) ** 2 * p2)


def j2_accel_fd(t, r):
    """Gradient of j2_potential by central differences (1 m steps)."""
    e = np.eye(3)
    return np.array([(j2_potential(r + e[i]) - j2_potential(r - e[i])) / 2.0 for i in range(3)])


def test_centre_of_mass_follows_point_mass_with_j2():
    # Reference: a point mass under the J2 field, its acceleration by finite differences of the
    # J2 potential, integrated with DOP853. J2 moves the orbit by 10.7 km in 1500 s at 51.6 deg;
    # measured: the tether's centre of mass stays within 0.019 m of the reference (mostly
    # Verlet's O(h^2) error at the soft tether's 0.085 s step).
    model = FlexibleTetherModel(**SOFT)
    r0, v0 = circular_state(inc_deg=51.6)
    mbs, handles = build(model, r0, v0, gravity_block=gravity_block("j2"))
    run = simulate(mbs, handles, 1500.0, 30.0)
    reference = point_mass_orbit(r0, v0, run.time_s, j2_accel_fd)
    assert np.max(np.linalg.norm(run.cm_position_m - reference, axis=1)) < 0.1
    unperturbed = point_mass_orbit(r0, v0, run.time_s, kepler)
    assert np.linalg.norm(run.cm_position_m[-1] - unperturbed[-1]) > 1000.0


def test_extra_loads_hook_acts_on_the_right_hand_side():
    # Reference: a point mass with the hook's total force F added, F / M along +z. The force
    # per length acts on the ANCF Gauss points, so this also checks that the consistent
    # (Hermite) load vector sums to the applied force, and the sign of the GenericODE2 force
    # (it is added to the right-hand side). ~67 m of displacement in 600 s; measured: 0.5 mm.
    model = FlexibleTetherModel(**SOFT, discretisation="ancf")
    force_per_length = np.array([0.0, 0.0, 1e-3])
    seen = []

    def hook(t, positions, velocities):
        seen.append((positions.shape, velocities.shape))
        return handles.load_points.tether_length_m[:, None] * force_per_length

    r0, v0 = circular_state()
    mbs, handles = build(model, r0, v0, extra_loads=hook)
    run = simulate(mbs, handles, 600.0, 30.0)
    accel = force_per_length * model.length_m / model.total_mass_kg
    reference = point_mass_orbit(r0, v0, run.time_s, lambda t, r: kepler(t, r) + accel)
    assert np.max(np.linalg.norm(run.cm_position_m - reference, axis=1)) < 0.02
    assert run.cm_position_m[-1, 2] > 60.0
    n_points = 3 * model.elements + 1    # each node, then its element's two Gauss points
    assert set(seen) == {((n_points, 3), (n_points, 3))}


@pytest.mark.parametrize("discretisation", ["lumped_mass", "ancf"])
def test_step_follows_the_highest_axial_frequency(discretisation):
    # Reference: exudyn's eigenvalues of the assembled system in orbit (ComputeODE2Eigenvalues).
    # The tension-only user function is off here: exudyn's numerical Jacobian of it gives a
    # maximum 3.5 % low.
    model = FlexibleTetherModel(**TAPE, discretisation=discretisation, tension_only=False)
    mbs, _ = build(model, *circular_state())
    exudyn_max = np.sqrt(np.max(mbs.ComputeODE2Eigenvalues()[0]))
    assert max_axial_frequency_rad_s(model) == pytest.approx(exudyn_max, rel=1e-6)
    assert stable_step_s(model, "verlet") == pytest.approx(0.8 * 2.0 / exudyn_max, rel=1e-6)


def test_too_large_a_step_is_reported_as_destroyed():
    # Reference: the stability limit h omega_max = 2 of central differences; at 3x the
    # default step Verlet blows up, which simulate must not return as a result.
    model = FlexibleTetherModel(**TAPE)
    mbs, handles = build(model, *circular_state())
    with pytest.raises(TetherDestroyedError, match="tether destroyed at t ="):
        simulate(mbs, handles, 100.0, 5.0, step_s=3.0 * stable_step_s(model, "verlet"))


def test_solvers_agree_and_runs_are_repeatable():
    # Reference: the Velocity Verlet run of the same system. RK44 and generalized-alpha
    # (0.5 s, linear springs) agree on the libration and the centre of mass; a Verlet run after
    # them reproduces the first one, so simulate restored the initial state and the
    # tension-only springs. Measured over 1000 s: RK44 1e-8 deg and 9 mm, generalized-alpha
    # 0.003 deg and 0.19 m (its O(h^2) orbit error, docs/exudyn-notes.md).
    model = FlexibleTetherModel(**SOFT)
    mbs, handles = build(model, *circular_state(), libration_deg=(5.0, 2.0))
    verlet = simulate(mbs, handles, 1000.0, 20.0)
    for solver in ("rk44", "generalized_alpha"):
        run = simulate(mbs, handles, 1000.0, 20.0, solver=solver)
        assert run.solver == solver
        assert np.max(np.abs(run.libration_inplane_deg - verlet.libration_inplane_deg)) < 0.01
        assert np.max(np.linalg.norm(run.cm_position_m - verlet.cm_position_m, axis=1)) < 0.5
    again = simulate(mbs, handles, 1000.0, 20.0)
    np.testing.assert_array_equal(again.positions_m, verlet.positions_m)


def test_attachment_offsets_hang_the_tether_off_the_bodies():
    # Reference: geometry of the rigid bodies (attachment 0.5 m and 0.3 m from the centres of
    # mass along the tether) and linear in-plane libration theory.
    model = FlexibleTetherModel(**SOFT, mother_attachment_m=(0.5, 0.0, 0.0),
                                end_attachment_m=(-0.3, 0.0, 0.0))
    mbs, handles = build(model, *circular_state(), libration_deg=(3.0, 0.0))
    run = simulate(mbs, handles, 1.5 * ORBIT_S, 10.0)
    span = np.linalg.norm(run.body_positions_m[:, 1] - run.body_positions_m[:, 0], axis=1)
    assert np.max(np.abs(span - run.tether_length_m - 0.8)) < 0.01
    arm = np.linalg.norm(run.positions_m[:, 0] - run.body_positions_m[:, 0], axis=1)
    assert np.allclose(arm, 0.5, atol=1e-9)
    period = zero_crossing_period(run.time_s, run.libration_inplane_deg)
    assert period == pytest.approx(ORBIT_S / np.sqrt(3.0), rel=0.01)


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="`length_m` must be a positive number"):
        FlexibleTetherModel(**{**SOFT, "length_m": -1.0})
    with pytest.raises(ValueError, match="`discretisation` must be one of"):
        FlexibleTetherModel(**SOFT, discretisation="beam")
    with pytest.raises(ValueError, match="`elements` must be an integer >= 1"):
        FlexibleTetherModel(**{**SOFT, "elements": 0})
    offset = FlexibleTetherModel(**SOFT, discretisation="ancf", end_attachment_m=(0.0, 0.0, 0.1))
    with pytest.raises(ValueError, match="cannot take the ANCF tether's attachment offsets"):
        simulate(*build(offset, *circular_state()), 10.0, 1.0, solver="verlet")
    model = FlexibleTetherModel(**SOFT)
    with pytest.raises(ValueError, match="must have shape \\(3,\\)"):
        build(model, [A_600, 0.0], [0.0, 7.5e3, 0.0])
    mbs, handles = build(model, *circular_state())
    with pytest.raises(ValueError, match="`solver` must be one of"):
        simulate(mbs, handles, 10.0, 1.0, solver="dopri5")
    with pytest.raises(ValueError, match="`output_step_s` must be positive"):
        simulate(mbs, handles, 10.0, 0.0)
