"""Compiled integrators (dop853, rk4, rk45, radau): the order of each, from error ratios at
halved fixed steps against an independent reference (scipy's DOP853 at rtol 1e-13 on the
same right-hand side), and the adaptive ones against the reference at their tolerance.

The test system is the rigid bar (10 states: the orbit and a nonlinear libration of 20 and
10 deg) in a Keplerian orbit of e = 0.05, one orbit long.
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from edt_exudyn import load_case
from edt_exudyn.engine.forces import compose
from edt_exudyn.physics.kernels import integrators as KI
from edt_exudyn.physics.kernels.loops import loops_for
from edt_exudyn.physics.kernels.rhs import derivative
from edt_exudyn.engine.propagator import INTEGRATORS, propagate
from edt_exudyn.physics.kernels.dop853_arc import dop853_tableau
from edt_exudyn.engine.simulation import initial_state

ORBIT_S = 5800.0
NO_OUTPUT = np.zeros(1)
LOOPS = loops_for("rigid_bar")      # the loops a rigid-bar run integrates with (physics/kernels/loops.py)


@pytest.fixture(scope="module")
def system():
    case = load_case("PER1", {"tether.attitude": "rigid_bar", "perturbations.gravity": "kepler",
                              "perturbations.lorentz": False, "perturbations.drag": False,
                              "environment.enabled": False, "orbit.eccentricity": 0.05,
                              "tether.libration_inplane_deg": 20.0, "tether.libration_outplane_deg": 10.0})
    blocks = compose(case)
    y0 = initial_state(case)

    def f(t, y):
        dy = np.empty(y.size)
        derivative(t, np.ascontiguousarray(y), blocks, dy)
        return dy

    ref = solve_ivp(f, (0.0, ORBIT_S), y0, method="DOP853", rtol=1e-13, atol=1e-9).y[:, -1]
    return blocks, y0, ref


def _fixed(method, blocks, y0, h):
    """Integrate over ORBIT_S with steps of exactly h (h divides ORBIT_S)."""
    out_y = np.empty((1, y0.size))
    if method == "rk4":
        res = LOOPS.integrators.rk4(0.0, y0, h, ORBIT_S, NO_OUTPUT, out_y, 1, -math.inf, 10**7, blocks)
        return res[2]
    if method == "dop853":
        # every step accepted (huge tolerances), each call one step of h
        tab = dop853_tableau()
        t, y = 0.0, y0.copy()
        for k in range(int(round(ORBIT_S / h))):
            res = LOOPS.integrators.dop853(t, y, h, (k + 1) * h, 1e300, 1e300, NO_OUTPUT, out_y, 1, -math.inf, 10**7, blocks, tab)
            t, y = res[1], res[2]
        return y
    kernel = LOOPS.rk45.rk45 if method == "rk45" else LOOPS.radau.radau
    res = kernel(0.0, y0, h, ORBIT_S, 1e-13, 1e-10, NO_OUTPUT, out_y, 1, -math.inf, 10**7, blocks, True)
    assert res[0] == KI.STATUS_DONE
    return res[2]


def _error(y, ref):
    # position (m) and the libration angles times STATE_SCALE_M: the state's own units
    return float(np.linalg.norm(np.r_[y[0:3] - ref[0:3], y[6:8] - ref[6:8]]))


# RK45's order slow-marked (the 15-minute budget: ~20 s of compile for it alone; its error control is
# checked below in the default suite)
@pytest.mark.parametrize("method, order, h", [("rk4", 4, 58.0), pytest.param("rk45", 5, 29.0, marks=pytest.mark.slow),
                                              ("radau", 5, 29.0), ("dop853", 8, 290.0)])
def test_order_from_error_ratios_at_halved_steps(system, method, order, h):
    """Steps h, h/2, h/4, h/8: the differences of successive solutions shrink by 2^order (they are
    the errors' differences, free of any reference's own error)."""
    blocks, y0, _ = system
    ys = [_fixed(method, blocks, y0, h / 2 ** k) for k in range(4)]
    diffs = [_error(ys[k], ys[k + 1]) for k in range(3)]
    observed = [math.log2(diffs[k] / diffs[k + 1]) for k in range(2)]
    assert all(abs(p - order) < 0.4 for p in observed), (method, diffs, observed)


@pytest.mark.parametrize("method", ["rk45", "radau", "dop853"])
def test_adaptive_methods_meet_their_tolerance(system, method):
    blocks, y0, ref = system
    sim = replace(load_case("OPE1").simulation, integrator=method, rtol=1e-10, atol=1e-6, step_s=10.0,
                  duration_s=ORBIT_S, output_step_s=ORBIT_S / 4, stop_altitude_m=0.0)
    traj = propagate(y0, blocks, sim)
    assert traj.success, traj.message
    assert np.isclose(traj.t_s[-1], ORBIT_S)
    # global error over one orbit: within a few hundred tolerances of the 7,000 km radius
    assert _error(traj.y[-1], ref) < 300 * 1e-10 * 7e6, (method, _error(traj.y[-1], ref))


@pytest.mark.parametrize("method", ["rk45", "radau"])
def test_altitude_stop_on_the_dense_output(method):
    """Drag-only decay from 250 km: the stop at 240 km is located to within a second of where a
    tightly tolerated DOP853 run puts it, on the method's own interpolant."""
    case = load_case("PER1", {"perturbations.lorentz": False, "orbit.altitude_km": 250.0, "orbit.eccentricity": 0.0,
                              "simulation.stop_altitude_km": 240.0, "simulation.duration_days": 3.0})
    blocks = compose(case)
    y0 = initial_state(case)
    base = replace(case.simulation, rtol=1e-11, atol=1e-6)
    ref = propagate(y0, blocks, replace(base, integrator="dop853"))
    got = propagate(y0, blocks, replace(base, integrator=method))
    assert ref.status == got.status == KI.STATUS_ALTITUDE
    assert abs(got.t_s[-1] - ref.t_s[-1]) < 1.0, (got.t_s[-1], ref.t_s[-1])


def test_registry_and_case_choices():
    assert {"dop853", "rk4", "rk45", "radau"} <= set(INTEGRATORS)
    from edt_exudyn.errors import CaseError
    with pytest.raises(CaseError, match="simulation.integrator"):
        load_case("PER1", {"simulation.integrator": "euler"})
