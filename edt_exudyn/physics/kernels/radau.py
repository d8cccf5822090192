"""Compiled implicit Radau IIA of order 5 (``simulation.integrator = "radau"``), for stiff cases.

The contract of physics/kernels/integrators.py (see physics/kernels/rk45.py, whose ``step_outputs`` writes the
rows and locates the altitude stop on this method's collocation polynomial).

Method: E. Hairer & G. Wanner, Solving Ordinary Differential Equations II (2nd ed., 1996),
IV.8 (RADAU5): three-stage collocation at c = (4 - sqrt 6)/10, (4 + sqrt 6)/10, 1; the stage
system solved by simplified Newton iterations on the transformed variables (one real and one
complex n x n system, from the eigen-decomposition of the Butcher matrix), at most 6 iterations,
stopped on the convergence-rate test; the Jacobian by forward differences, recomputed only when
Newton converges slowly or fails; the embedded error estimate err = (mu/h - J)^-1 (f(y0) + sum e_i Z_i / h)
(refined once after a rejection), the predictive (Gustafsson) step controller with the safety
factor 0.9 (2 k_max + 1)/(2 k_max + k); dense output from the collocation polynomial. The
constants and the step logic follow scipy.integrate.Radau, which implements the same scheme.
``fixed_step`` accepts every (converged) step at the size given (the order tests).
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.integrators import STATUS_PAUSED, STEPPING, accept_step, start, step_collapsed
from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.rhs import derivative
from edt_exudyn.physics.kernels.rk45 import step_outputs
from edt_exudyn.physics.kernels.status import STATUS_DONE, STATUS_NOT_FINITE

S6 = math.sqrt(6.0)
C = np.array([(4.0 - S6) / 10.0, (4.0 + S6) / 10.0, 1.0])
E = np.array([-13.0 - 7.0 * S6, -13.0 + 7.0 * S6, -1.0]) / 3.0
MU_REAL = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)
MU_COMPLEX = complex(3.0 + 0.5 * (3.0 ** (1.0 / 3.0) - 3.0 ** (2.0 / 3.0)), -0.5 * (3.0 ** (5.0 / 6.0) + 3.0 ** (7.0 / 6.0)))
# the Butcher matrix A = T diag(MU_REAL, MU_COMPLEX, conj) T^-1, in real form
T = np.array([
    [0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
    [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
    [1.0, 1.0, 0.0]])
TI = np.array([
    [4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
    [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
    [0.50287263494578682, -2.57192694985560522, 0.59603920482822492]])
# collocation polynomial: y(t_old + x h) = y_old + sum_j (Z^T P)[:, j] x^(j+1)
P = np.array([
    [13.0 / 3.0 + 7.0 * S6 / 3.0, -23.0 / 3.0 - 22.0 * S6 / 3.0, 10.0 / 3.0 + 5.0 * S6],
    [13.0 / 3.0 - 7.0 * S6 / 3.0, -23.0 / 3.0 + 22.0 * S6 / 3.0, 10.0 / 3.0 - 5.0 * S6],
    [1.0 / 3.0, -8.0 / 3.0, 10.0 / 3.0]])
NEWTON_MAXITER = 6
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
EPS = np.finfo(np.float64).eps


@njit
def _jacobian(t, y, f, blocks, atol, rtol, J):
    n = y.size
    yp = y.copy()
    fp = np.zeros(n)          # zeros: entries the attitude model does not write (the temperature) stay 0
    for j in range(n):
        dj = math.sqrt(EPS) * max(abs(y[j]), atol + rtol * abs(y[j]))
        yp[j] = y[j] + dj
        dj = yp[j] - y[j]
        derivative(t, yp, blocks, fp)
        for i in range(n):
            J[i, j] = (fp[i] - f[i]) / dj
        yp[j] = y[j]
    return n


@njit
def _rms_scaled(x, scale):
    acc = 0.0
    for j in range(x.size):
        acc += (x[j] / scale[j]) ** 2
    return math.sqrt(acc / x.size)


@njit
def _collocation(t, y, h, Z, scale, tol, M_real, M_complex, blocks):
    """Simplified Newton on the stage increments Z (3, n), in place. Returns (converged,
    iterations, rate, evaluations)."""
    n = y.size
    W = np.zeros((3, n))
    for i in range(3):
        for j in range(n):
            W[i, j] = TI[i, 0] * Z[0, j] + TI[i, 1] * Z[1, j] + TI[i, 2] * Z[2, j]
    F = np.zeros((3, n))      # zeros: as fp in _jacobian
    ytmp = np.empty(n)
    f_real = np.empty(n)
    f_complex = np.empty(n, dtype=np.complex128)
    dW = np.empty(3 * n)
    sc3 = np.empty(3 * n)
    for i in range(3):
        for j in range(n):
            sc3[i * n + j] = scale[j]
    m_real = MU_REAL / h
    m_complex = MU_COMPLEX / h
    norm_old = -1.0
    rate = math.nan
    nfev = 0
    for k in range(NEWTON_MAXITER):
        finite = True
        for i in range(3):
            for j in range(n):
                ytmp[j] = y[j] + Z[i, j]
            derivative(t + C[i] * h, ytmp, blocks, F[i])
            for j in range(n):
                if not math.isfinite(F[i, j]):
                    finite = False
        nfev += 3
        if not finite:
            return False, k + 1, rate, nfev
        for j in range(n):
            f_real[j] = TI[0, 0] * F[0, j] + TI[0, 1] * F[1, j] + TI[0, 2] * F[2, j] - m_real * W[0, j]
            f_complex[j] = (complex(TI[1, 0] * F[0, j] + TI[1, 1] * F[1, j] + TI[1, 2] * F[2, j],
                                    TI[2, 0] * F[0, j] + TI[2, 1] * F[1, j] + TI[2, 2] * F[2, j])
                            - m_complex * complex(W[1, j], W[2, j]))
        d_real = np.linalg.solve(M_real, f_real)
        d_complex = np.linalg.solve(M_complex, f_complex)
        for j in range(n):
            dW[j] = d_real[j]
            dW[n + j] = d_complex[j].real
            dW[2 * n + j] = d_complex[j].imag
        norm = _rms_scaled(dW, sc3)
        if norm_old >= 0.0:
            rate = norm / norm_old
        if rate == rate and (rate >= 1.0 or rate ** (NEWTON_MAXITER - k) / (1.0 - rate) * norm > tol):
            return False, k + 1, rate, nfev
        for j in range(n):
            W[0, j] += dW[j]
            W[1, j] += dW[n + j]
            W[2, j] += dW[2 * n + j]
        for i in range(3):
            for j in range(n):
                Z[i, j] = T[i, 0] * W[0, j] + T[i, 1] * W[1, j] + T[i, 2] * W[2, j]
        if norm == 0.0 or (rate == rate and rate / (1.0 - rate) * norm < tol):
            return True, k + 1, rate, nfev
        norm_old = norm
    return False, NEWTON_MAXITER, rate, nfev


@njit
def _initial_guess(t, h, have_prev, t_prev, h_prev, Q_prev, Z):
    """Stage increments Z (3, n) from the previous step's collocation polynomial, extrapolated to
    t + C h (y_prev_old + poly(x) - y, with y = y_prev_old + poly(1)); zero on the first step."""
    n = Z.shape[1]
    for i in range(3):
        if not have_prev:
            for j in range(n):
                Z[i, j] = 0.0
            continue
        xq = (t + C[i] * h - t_prev) / h_prev
        for j in range(n):
            acc = 0.0
            for c in range(2, -1, -1):
                acc = (acc + Q_prev[j, c]) * xq
            Z[i, j] = acc - (Q_prev[j, 0] + Q_prev[j, 1] + Q_prev[j, 2])


@njit
def _predict_factor(h, h_old, err, err_old):
    if err_old < 0.0 or h_old <= 0.0 or err == 0.0:
        multiplier = 1.0
    else:
        multiplier = h / h_old * (err_old / err) ** 0.25
    if err == 0.0:
        return MAX_FACTOR
    return min(1.0, multiplier) * err ** -0.25


@njit
def radau(t, y0, h, t_end, rtol, atol, out_t, out_y, i_out, stop_alt_m, max_steps, blocks, fixed_step):
    """Advance with Radau IIA (order 5) from ``t`` to ``t_end``; see the module docstring.

    Numeric kernel: the step loop (the Jacobian and the real and complex iteration matrices, the
    collocation solve, the error estimate and the step-size control, in scipy.integrate.Radau's
    order) over work arrays allocated once per call and reused by every step."""
    n = y0.size
    y = y0.copy()
    f = np.zeros(n)           # zeros: entries the attitude model does not write (the temperature) stay 0
    f_new = np.zeros(n)
    ytmp = np.empty(n)
    y_new = np.empty(n)
    scale = np.empty(n)
    J = np.empty((n, n))
    Z = np.zeros((3, n))
    Q = np.zeros((n, 3))
    Q_prev = np.zeros((n, 3))
    eye = np.eye(n)
    M_real = np.empty((n, n))
    M_complex = np.empty((n, n), dtype=np.complex128)
    nfev = 1
    status, h = start(t, y, h, blocks, f)
    if status != STEPPING:
        return status, t, y, h, i_out, nfev
    nfev += _jacobian(t, y, f, blocks, atol, rtol, J)
    current_jac = True
    newton_tol = max(10.0 * EPS / rtol, min(0.03, math.sqrt(rtol)))
    h_old = -1.0
    err_old = -1.0
    have_prev = False
    t_prev = t
    h_prev = 1.0
    lu_h = -1.0       # the step size the iteration matrices were built for
    steps = 0
    while t < t_end:
        if steps >= max_steps:
            return STATUS_PAUSED, t, y, h, i_out, nfev
        steps += 1
        h = min(h, t_end - t)
        rejected = False
        accepted = False
        while not accepted:
            status = step_collapsed(t, h, False)
            if status != STEPPING:
                return status, t, y, h, i_out, nfev
            _initial_guess(t, h, have_prev, t_prev, h_prev, Q_prev, Z)
            for j in range(n):
                scale[j] = atol + rtol * abs(y[j])
            converged = False
            n_iter = 0
            rate = math.nan
            while not converged:
                if lu_h != h:
                    for i in range(n):
                        for j in range(n):
                            M_real[i, j] = MU_REAL / h * eye[i, j] - J[i, j]
                            M_complex[i, j] = MU_COMPLEX / h * eye[i, j] - J[i, j]
                    lu_h = h
                converged, n_iter, rate, ne = _collocation(t, y, h, Z, scale, newton_tol, M_real, M_complex, blocks)
                nfev += ne
                if not converged:
                    if current_jac:
                        break
                    nfev += _jacobian(t, y, f, blocks, atol, rtol, J)
                    current_jac = True
                    lu_h = -1.0
                    # restart the iteration from the same guess with the new Jacobian
                    _initial_guess(t, h, have_prev, t_prev, h_prev, Q_prev, Z)
            if not converged:
                h *= 0.5
                continue
            for j in range(n):
                y_new[j] = y[j] + Z[2, j]
            ze = np.empty(n)
            for j in range(n):
                ze[j] = f[j] + (E[0] * Z[0, j] + E[1] * Z[1, j] + E[2] * Z[2, j]) / h
            error = np.linalg.solve(M_real, ze)      # M_real: mu/h - J at this h
            for j in range(n):
                scale[j] = atol + rtol * max(abs(y[j]), abs(y_new[j]))
            err = _rms_scaled(error, scale)
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            if rejected and err > 1.0 and not fixed_step:
                for j in range(n):
                    ytmp[j] = y[j] + error[j]
                derivative(t, ytmp, blocks, f_new)
                nfev += 1
                for j in range(n):
                    ze[j] = f_new[j] + (E[0] * Z[0, j] + E[1] * Z[1, j] + E[2] * Z[2, j]) / h
                error = np.linalg.solve(M_real, ze)
                err = _rms_scaled(error, scale)
            if fixed_step:
                accepted = True
            elif not math.isfinite(err) or err > 1.0:
                factor = _predict_factor(h, h_old, err, err_old) if math.isfinite(err) else MIN_FACTOR
                h *= max(MIN_FACTOR, safety * factor)
                rejected = True
            else:
                accepted = True
        h_used = h
        recompute_jac = n_iter > 2 and rate == rate and rate > 1e-3
        factor = 1.0
        if not fixed_step:
            factor = min(MAX_FACTOR, safety * _predict_factor(h, h_old, err, err_old))
            if not recompute_jac and factor < 1.2:
                factor = 1.0
        t_step = t
        derivative(t + h_used, y_new, blocks, f_new)
        nfev += 1
        for i in range(n):
            for c in range(3):
                Q[i, c] = Z[0, i] * P[0, c] + Z[1, i] * P[1, c] + Z[2, i] * P[2, c]
        status, t_new, i_out = step_outputs(t_step, h_used, y, y_new, Q, out_t, out_y, i_out, stop_alt_m, blocks,
                                             ytmp)
        if status != STEPPING:
            return status, t_new, ytmp.copy(), h, i_out, nfev
        if recompute_jac:
            nfev += _jacobian(t_new, y_new, f_new, blocks, atol, rtol, J)
            current_jac = True
            lu_h = -1.0
        else:
            current_jac = False
        h_old = h_used
        err_old = err
        t_prev = t_step
        h_prev = h_used
        Q_prev[:, :] = Q
        have_prev = True
        t = t_new
        h = h_used * factor
        # take_state, then tether.thermal's step (integrators.accept_step; the temperature's Jacobian
        # column is zero: the right-hand side reads the conductivity from the thermal block, not the state)
        if not accept_step(t, h_used, y, y_new, f, f_new, blocks):
            return STATUS_NOT_FINITE, t, y, h, i_out, nfev
    return STATUS_DONE, t, y, h, i_out, nfev
